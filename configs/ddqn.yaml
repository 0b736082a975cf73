# Double DQN over the 1053 discrete controls (13 steer x 9 accel x 9 brake) from 4x128x128 pixels.
algorithm: ddqn
env:
  source: sim
  # tracks: pixeldrive.track_sets (training 0-49,m0-49: half mirrored, so right-hand
  # corners too; evaluations, which choose `best`, on validation 2000-2009,m2010-2019)
  difficulty: normal
  camera: chase
  size: 128
  stack: 4
  action_repeat: 5           # 5 physics steps of 20 ms: the agent acts at 10 Hz
  reward: torcs
  start: random
  discrete: {steer: 13, accel: 9, brake: 9}
network:
  width: 1.0
  features: 512
  dueling: false
num_episodes: 100000
num_max_steps: 3000
total_steps: 300000
discount_factor: 0.99
training_interval: 4
start_training_at: 5000
evaluation_samples: 20     # one per validation track
eval_interval: 25000
target_update_interval: 1000   # updates between hard target copies
snapshot_interval: 50
replay_memory:
  mode: buffer
  memory_size: 100000
  sample_size: 32
strategy:
  method: epsilon_greedy
  epsilon: 1.0
  epsilon_decay_method: linear
  epsilon_decay: 0.0000095     # per step: 1.0 -> 0.05 over 100k steps
  epsilon_decay_per_step: true
  epsilon_decay_start: 0
  min_epsilon: 0.05
  random_brake: 0.1             # a random action brakes 1 time in 10, not 8 in 9: random driving moves
optimizer: {optimizer: adam, learning_rate: 0.0001}
loss: huber
clip_grad_norm: 10.0
