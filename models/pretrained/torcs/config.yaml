algorithm: td3
env:
  source: sim
  track_seeds: oval
  eval_track_seeds: oval
  difficulty: normal
  camera: chase
  obs_type: pixels
  size: 128
  stack: 4
  action_repeat: 5
  reward: torcs
  start: random
  start_speed: 0.0
  grid_share: 0.0
  offroad_grace: 0
  stuck_steps: 50
  offroad_penalty: 20.0
  stuck_penalty: 20.0
  discrete:
    steer: 13
    accel: 9
    brake: 9
    bins: 5
network:
  width: 1.0
  features: 512
  hidden: 600
  dueling: false
  batch_norm: false
  share_encoder: true
  brake_releases_throttle: false
  state_hidden:
  - 300
  - 600
  precision: auto
critic:
  width: 1.0
  features: 512
  hidden: 600
  dueling: false
  batch_norm: false
  share_encoder: true
  brake_releases_throttle: false
  state_hidden:
  - 300
  - 600
  precision: auto
num_episodes: 100000
num_max_steps: 3000
total_steps: 0
discount_factor: 0.99
training_interval: 4
start_training_at: 5000
evaluation_samples: 0
eval_interval: 0
soft_target_update_rate: 0.005
target_update_interval: null
snapshot_interval: 50
keep_checkpoints: 5
replay_memory:
  mode: buffer
  memory_size: 100000
  sample_size: 32
  n_step: 1
  random_shift: 4
  random_flip: true
strategy:
  method: gaussian
  epsilon: 1.0
  epsilon_decay_method: linear
  epsilon_decay: 1.0e-05
  epsilon_decay_start: 0
  epsilon_decay_per_step: true
  min_epsilon: 0.1
  theta:
  - 0.6
  - 1.0
  - 1.0
  mu:
  - 0.0
  - 0.5
  - -0.1
  sigma:
  - 0.2
  - 0.2
  - 0.1
  dt: 1.0
  random_brake: null
  random_hold: null
  random_hold_max: 100
  random_start: false
  brake_pulse: null
  brake_pulse_steps: 20
optimizer: null
actor_optimizer:
  optimizer: adam
  learning_rate: 0.0003
  weight_decay: 0.0
  final_learning_rate: null
  decay_steps: null
critic_optimizer:
  optimizer: adam
  learning_rate: 0.0003
  weight_decay: 0.0
  final_learning_rate: null
  decay_steps: null
loss: mse
clip_grad_norm: 10.0
target_score: null
target_window: 100
td3:
  policy_noise: 0.2
  noise_clip: 0.5
  policy_delay: 2
fork:
  weight: 0.5
  horizon: 2
  threshold: 0.02
  system_hidden:
  - 400
  - 300
  reward_hidden:
  - 256
  - 256
  learning_rate: 0.0003
saturation_penalty: 0.0
demonstrations:
  dataset: runs/data/traincut
  pretrain_updates: 6000
  seed_replay: false
  margin: 0.8
  max_episodes: null
  pretrain_td: false
  batch_size: 64
  bc_weight: 0.0
  view_shift:
    horizon_row: 0.5
    max_offset: 0.1
    max_yaw: 0.05
    steer_per_offset: 0.6
    steer_per_yaw: 3.8
  control_weights: balanced
  steer_only_from: []
seed: 0
device: cpu
num_threads: null
tensorboard: true
wandb: null
distributed:
  workers: 0
  publish_interval: 50
  segment_steps: 64
