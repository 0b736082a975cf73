# The seed paper's NNI search for its DQN-family rows, on Optuna (Lunar Lander, 25 actions):
#   pixeldrive tune configs/seeds/lunar-dqn.tune.yaml --run-dir runs/tune-lunar-dqn --plot
preset: lunar-d3qn.yaml
objective: episodes
trials: 30
overrides:
  num_episodes: 400
params:
  discount_factor: {float: [0.97, 0.995]}
  optimizer.learning_rate: {float: [0.0002, 0.003], log: true}
  target_update_interval: {int: [50, 500], log: true}
  training_interval: {int: [1, 8]}
  strategy.epsilon_decay: {float: [0.9, 0.99]}
  replay_memory.sample_size: {choice: [64, 128, 256]}
  replay_memory.memory_size: {choice: [10000, 100000]}
report_every: 20
pruner: {kind: median, startup_trials: 4, warmup_reports: 3}
