# Table 1 of the seed paper, DDPG on Lunar Lander Continuous (124 episodes to convergence).
# Actor 8 -> 256 -> 128 -> 2 (tanh); critic: state -> 128, with the action -> 128 -> 1.
# Its "epsilon decay 0.0008" is read as the OU noise scale falling by 0.0008 per episode.
algorithm: ddpg
env:
  source: gym:LunarLanderContinuous-v3
network:
  state_hidden: [256, 128]
  hidden: null
  share_encoder: false
critic:
  state_hidden: [128]
  hidden: 128
num_episodes: 800
num_max_steps: 800
total_steps: 1000000
target_score: 200
target_window: 100
discount_factor: 0.9849
training_interval: 1
start_training_at: 256
evaluation_samples: 0
eval_interval: 0
snapshot_interval: 100
soft_target_update_rate: 0.0087
replay_memory: {mode: buffer, memory_size: 10000, sample_size: 256}
strategy:
  method: ornstein_uhlenbeck
  theta: 0.15
  mu: 0.0
  sigma: 0.2
  epsilon: 1.0
  min_epsilon: 0.01
  epsilon_decay_method: linear
  epsilon_decay: 0.0008
  epsilon_decay_per_step: false
actor_optimizer: {optimizer: adam, learning_rate: 0.0021}
critic_optimizer: {optimizer: adam, learning_rate: 0.0032}
loss: mse
clip_grad_norm: null
# one torch thread: MLPs this small run slower on two threads that fight for the cores
num_threads: 1
