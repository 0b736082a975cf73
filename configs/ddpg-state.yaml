# DDPG on the TORCS-like low-dimensional state (angle, track_pos, speeds, 19 range finders): the baseline.
# The pixel presets' start and Gaussian noise: with the seeds' OU noise and no random start it stands still
# on normal tracks (docs/benchmarks.md).
algorithm: ddpg
env:
  source: sim
  # tracks: pixeldrive.track_sets (training 0-49,m0-49: half mirrored, so right-hand
  # corners too; evaluations, which choose `best`, on validation 2000-2009,m2010-2019)
  difficulty: normal
  obs_type: state
  action_repeat: 5
  reward: torcs
  start: random
  # training env only (evaluation keeps 20 / 20), as in td3.yaml
  offroad_penalty: 5.0
  stuck_penalty: 60.0
network:                 # the actor; the critic has its own trunk
  state_hidden: [300, 600]
  hidden: 600
  batch_norm: false
  share_encoder: false
critic:
  hidden: 600
  batch_norm: false
num_episodes: 100000
num_max_steps: 3000
total_steps: 300000
discount_factor: 0.99
training_interval: 1
start_training_at: 1000
evaluation_samples: 20     # one per validation track
eval_interval: 25000
soft_target_update_rate: 0.001
snapshot_interval: 50
replay_memory:
  mode: buffer
  memory_size: 100000
  sample_size: 32
strategy:
  method: gaussian
  epsilon: 1.0
  epsilon_decay_method: linear
  epsilon_decay: 0.000005       # per step: noise scale 1.0 -> 0.5 over 100k steps
  epsilon_decay_per_step: true
  min_epsilon: 0.1
  sigma: [0.6, 0.3, 0.05]   # wide on steer, as the pixel presets
  random_start: true        # uniform controls until the first update...
  random_brake: 0.1         # ...with the brake pressed one time in ten
actor_optimizer: {optimizer: adam, learning_rate: 0.0001}
critic_optimizer: {optimizer: adam, learning_rate: 0.001}
loss: mse
clip_grad_norm: 10.0
saturation_penalty: 1.0     # keeps the actor out of tanh/sigmoid saturation (full lock)
