# Table 1 of the seed paper, Dueling Double DQN on Lunar Lander Continuous (107 episodes to convergence).
# hidden 256, 32, 128: the shared trunk 256 -> 32, then 128 units in each of the value and advantage streams.
algorithm: d3qn
env:
  source: gym:LunarLanderContinuous-v3   # the seed's env; its 2 engines split into 5 levels each
  discrete: {bins: 5}                    # 25 actions
network:
  state_hidden: [256, 32]
  hidden: 128
  dueling: true
num_episodes: 800          # the seed's fixed episode limit
total_steps: 1000000
target_score: 200          # solved: the mean of the last 100 returns reaches 200
target_window: 100
evaluation_samples: 0      # the stopping rule is the measure; no held-out evaluation
eval_interval: 0
snapshot_interval: 100
replay_memory: {mode: buffer, memory_size: 10000, sample_size: 64}   # the seed's fixed 10,000
strategy:
  method: epsilon_greedy
  epsilon: 1.0               # the seed's fixed maximum...
  min_epsilon: 0.01          # ...and minimum
  epsilon_decay_method: exponential
  epsilon_decay_per_step: false   # a factor per episode
  epsilon_decay: 0.9519
loss: mse
clip_grad_norm: null
num_max_steps: 1000
discount_factor: 0.9828
training_interval: 4
start_training_at: 64
target_update_interval: 100
optimizer: {optimizer: adam, learning_rate: 0.0019}
# one torch thread: MLPs this small run slower on two threads that fight for the cores
num_threads: 1
