# Table 1 of the seed paper, DDPG-FORK (here TD3-FORK, the form the FORK authors give) on
# Bipedal Walker Hardcore (4109 episodes to convergence, goal 300). Actor 24 -> 400 -> 300 -> 4
# (tanh); critics: state -> 400, with the action -> 300 -> 1; "learn freq 2": the actor and
# the targets step every second critic update. The replay size is not in Table 1 (the seed's
# fixed 10,000 is for its Lunar Lander agents): FORK's own 1,000,000.
algorithm: fork
env:
  source: gym:BipedalWalkerHardcore-v3
network:
  state_hidden: [400, 300]
  hidden: null
  share_encoder: false
critic:
  state_hidden: [400]
  hidden: 300
num_episodes: 5000
num_max_steps: 3000
total_steps: 10000000
target_score: 300
target_window: 100
discount_factor: 0.99
training_interval: 1
start_training_at: 10000
evaluation_samples: 0
eval_interval: 0
snapshot_interval: 100
soft_target_update_rate: 0.02
replay_memory: {mode: buffer, memory_size: 1000000, sample_size: 100}
strategy:
  method: gaussian
  sigma: 0.1
  epsilon: 1.0
  epsilon_decay_method: none
  min_epsilon: 1.0
  random_start: true        # uniform actions until the first update (FORK's warm-up)
td3: {policy_noise: 0.2, noise_clip: 0.5, policy_delay: 2}
fork: {weight: 0.5, horizon: 2, threshold: 0.02, system_hidden: [400, 300], reward_hidden: [256, 256], learning_rate: 0.0003}
actor_optimizer: {optimizer: adam, learning_rate: 0.0003}
critic_optimizer: {optimizer: adam, learning_rate: 0.0003}
loss: mse
clip_grad_norm: null
# one torch thread: MLPs this small run slower on two threads that fight for the cores
num_threads: 1
