# The search the seed paper ran with NNI for its DDPG row, on Optuna:
#   pixeldrive tune configs/seeds/lunar-ddpg.tune.yaml --run-dir runs/tune-lunar-ddpg --plot
# Objective: episodes until the mean of the last 100 returns reaches 200; a trial behind the
# others' median after the same number of episodes is pruned.
preset: lunar-ddpg.yaml
objective: episodes
trials: 30
overrides:
  num_episodes: 400        # a trial's budget: past it, it scores 400 × (1 + shortfall/200)
params:
  discount_factor: {float: [0.97, 0.995]}
  soft_target_update_rate: {float: [0.001, 0.02], log: true}
  actor_optimizer.learning_rate: {float: [0.0001, 0.003], log: true}
  critic_optimizer.learning_rate: {float: [0.0003, 0.005], log: true}
  replay_memory.sample_size: {choice: [64, 128, 256]}
  replay_memory.memory_size: {choice: [10000, 100000]}
  strategy.sigma: {float: [0.05, 0.4]}
  strategy.epsilon_decay: {float: [0.0005, 0.005], log: true}
report_every: 20
pruner: {kind: median, startup_trials: 4, warmup_reports: 3}
