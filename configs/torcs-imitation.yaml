# TD3 agent cloned from a scripted pixel teacher driving TORCS on the screen (no env steps):
#   pixeldrive record --source screen --game torcs --headless --track g-track-1 \
#       --controller road-follower --disturb 0.3 --seconds 300 --out data/torcs-teacher
# DAgger corrections come from `record --source screen --controller agent --label
# road-follower`, and TORCS's own robot drives from `record --source screen --controller
# game`, appended to the same dataset; docs/torcs.md has the whole recipe.
# Set demonstrations.dataset to yours. Training reads only the dataset: the game need not run.
algorithm: td3
# The frames match Screen-v0's observation (128x128 gray, stack 4). The sim env named here
# only gives the spaces for cloning (total_steps 0: it takes no step) and is never evaluated
# on: a TORCS agent is judged in TORCS, with `pixeldrive play --source screen --game torcs`.
# Raising total_steps would fine-tune in the sim, not in the game.
env:
  source: sim
  track_seeds: oval
  eval_track_seeds: oval
  size: 128
  stack: 4
network:                 # the actor (and the shared encoder)
  width: 1.0
  features: 512
  hidden: 600
  batch_norm: false
  share_encoder: true
critic:
  hidden: 600
  batch_norm: false
num_max_steps: 3000
total_steps: 0            # cloning only
evaluation_samples: 0     # no sim evaluation of a game's agent
eval_interval: 0
replay_memory:
  mode: buffer
  memory_size: 100000
  sample_size: 32
  random_shift: 4         # frames shifted by up to 4 px per sample: a clone of a few drives must not
                          # learn the exact pixels of where the road was
  random_flip: true       # half of each batch mirrored: most training tracks turn one way
strategy:
  method: gaussian
  sigma: [0.2, 0.2, 0.1]
  min_epsilon: 0.1
actor_optimizer: {optimizer: adam, learning_rate: 0.0003}
critic_optimizer: {optimizer: adam, learning_rate: 0.0003}
loss: mse
soft_target_update_rate: 0.005
td3: {policy_noise: 0.2, noise_clip: 0.5, policy_delay: 2}
clip_grad_norm: 10.0
demonstrations:
  dataset: data/torcs-teacher
  pretrain_updates: 4000
  pretrain_td: false            # clone only: the critic is not trained
  seed_replay: false            # no env steps follow, so no replay to seed
  batch_size: 64
