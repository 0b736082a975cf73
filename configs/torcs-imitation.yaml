# TD3 agent cloned from TORCS's own robot and DAgger against its line (no env steps); the
# frames carry the profile's speed bar. docs/torcs.md has the whole recipe:
#   pixeldrive record --source screen --game torcs --headless --track g-track-1 \
#       --controller game --seconds 150 --out data/torcs-robot        # each training track
#   pixeldrive dataset relabel data/torcs-robot --reference data/torcs-robot --out data/torcs-train
#   pixeldrive train --config torcs-imitation --run-dir runs/torcs-bc   # dataset: data/torcs-train
#   pixeldrive record --source screen --game torcs --headless --track g-track-1 \
#       --controller agent --checkpoint runs/torcs-bc --seconds 120 --out data/torcs-student
#   pixeldrive dataset relabel data/torcs-student --reference data/torcs-robot --out data/torcs-train
# and train again: one DAgger round. Training reads only the dataset: the game need not run.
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
  dataset: data/torcs-train
  pretrain_updates: 6000
  pretrain_td: false            # clone only: the critic is not trained
  seed_replay: false            # no env steps follow, so no replay to seed
  batch_size: 64
  # the cloning loss weighs steer, throttle and brake alike, whatever their spread in the data
  control_weights: balanced
  # recoveries synthesized from every frame, with the line teacher's gains (configs/games/torcs.yaml)
  view_shift: {horizon_row: 0.5, max_offset: 0.1, max_yaw: 0.05, steer_per_offset: 0.6,
               steer_per_yaw: 3.8}
