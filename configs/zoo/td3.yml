# rl-baselines3-zoo hyperparameters: SB3's TD3 on pixeldrive's sim, from 4 stacked 128x128 gray
# frames (NatureCNN), in the spirit of configs/td3.yaml (lr 3e-4, gamma 0.99, tau 0.005,
# 5000 random steps before learning, a 100k replay memory).
#
#   pip install rl_zoo3
#   python -m rl_zoo3.train --algo td3 --env pixeldrive/Race-v0 --gym-packages pixeldrive \
#       --conf-file configs/zoo/td3.yml
#
# The replay memory keeps each observation once (optimize_memory_usage): 100k x 64 KiB = 6.5 GB.
pixeldrive/Race-v0:
  # controls on [-1, 1]^3 (accel and brake rescaled from [0, 1]): no asymmetric-box warning
  env_wrapper:
    - pixeldrive.envs.wrappers.SymmetricActions
  policy: 'CnnPolicy'
  n_timesteps: !!float 3e5
  learning_rate: !!float 3e-4
  buffer_size: 100000
  learning_starts: 5000
  batch_size: 64
  gamma: 0.99
  tau: 0.005
  train_freq: 4
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  noise_type: 'normal'
  noise_std: 0.3
  optimize_memory_usage: True
  replay_buffer_kwargs: "dict(handle_timeout_termination=False)"
