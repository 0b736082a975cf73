# DDPG from 4x128x128 pixels: tanh steer, sigmoid accel and brake, the throttle released by the
# brake; the td3 preset's start and Gaussian noise (the seeds' OU noise with the old start left
# the actor standing still).
algorithm: ddpg
env:
  source: sim
  # tracks: pixeldrive.track_sets (training 0-49,m0-49: half mirrored, so right-hand
  # corners too; evaluations, which choose `best`, on validation 2000-2009,m2010-2019)
  difficulty: normal
  camera: chase
  size: 128
  stack: 4
  action_repeat: 5
  reward: torcs
  start: random
  # training env only (evaluation keeps 20 / 20), as in td3.yaml
  offroad_penalty: 5.0
  stuck_penalty: 60.0
network:                 # the actor (and the shared encoder)
  width: 1.0
  features: 512
  hidden: 600
  batch_norm: false
  share_encoder: true    # one CNN; the critic loss trains it
  # more brake is less throttle (1 - brake scales it): with two free pedals the laps braked
  # against the throttle and stayed under 0.8x the expert's speed
  brake_releases_throttle: true
critic:
  hidden: 600
  batch_norm: false
num_episodes: 100000
num_max_steps: 3000
total_steps: 300000
discount_factor: 0.99
training_interval: 4
start_training_at: 5000
evaluation_samples: 20     # one per validation track
eval_interval: 25000
soft_target_update_rate: 0.005   # TD3's (the seeds' 0.001 with 1e-4 / 1e-3 laps no track by 50k)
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
  # wide on steer, so the critic sees every angle the actor may try; wide on the brake, so it
  # sees braking for a hairpin (at 0.05 one seed in three never braked and lapped 10 %)
  sigma: [0.6, 0.3, 0.3]
  random_start: true        # uniform controls until the first update...
  random_brake: 0.1         # ...with the brake pressed one time in ten
actor_optimizer: {optimizer: adam, learning_rate: 0.0003}
critic_optimizer: {optimizer: adam, learning_rate: 0.0003}
loss: mse
clip_grad_norm: 10.0
saturation_penalty: 1.0     # keeps the actor out of tanh/sigmoid saturation (full lock)
