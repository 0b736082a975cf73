# Table 1 of the seed paper, DQN on Lunar Lander Continuous (NNI-searched; 158 episodes to convergence).
algorithm: dqn
env:
  source: gym:LunarLanderContinuous-v3   # the seed's env; its 2 engines split into 5 levels each
  discrete: {bins: 5}                    # 25 actions
network:
  state_hidden: [256, 64]
  hidden: null
  dueling: false
num_episodes: 800          # the seed's fixed episode limit
total_steps: 1000000
target_score: 200          # solved: the mean of the last 100 returns reaches 200
target_window: 100
evaluation_samples: 0      # the stopping rule is the measure; no held-out evaluation
eval_interval: 0
snapshot_interval: 100
replay_memory: {mode: buffer, memory_size: 10000, sample_size: 256}   # the seed's fixed 10,000
strategy:
  method: epsilon_greedy
  epsilon: 1.0               # the seed's fixed maximum...
  min_epsilon: 0.01          # ...and minimum
  epsilon_decay_method: exponential
  epsilon_decay_per_step: false   # a factor per episode
  epsilon_decay: 0.9590
loss: mse
clip_grad_norm: null
num_max_steps: 900
discount_factor: 0.9791
training_interval: 3       # "learn freq"
start_training_at: 256
target_update_interval: 400   # "target update", counted in updates
optimizer: {optimizer: adam, learning_rate: 0.0015}
# one torch thread: MLPs this small run slower on two threads that fight for the cores
num_threads: 1
