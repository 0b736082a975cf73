# TD3 agent trained by behaviour cloning of the expert from pixels (no env steps): the
# encoder and actor learn from `pixeldrive record --disturb` demonstrations, with DAgger
# corrections appended by `pixeldrive record --controller agent --label expert`
# (benchmarks/imitation.py runs the whole recipe). Set demonstrations.dataset to yours.
algorithm: td3
env:
  source: sim
  # tracks: pixeldrive.track_sets (training 0-49,m0-49: half mirrored, so right-hand
  # corners too; evaluations, which choose `best`, on validation 2000-2009,m2010-2019)
  difficulty: normal
  camera: chase
  size: 128
  stack: 4
  action_repeat: 5
  reward: torcs
  start: random
network:                 # the actor (and the shared encoder)
  width: 1.0
  features: 512
  hidden: 600
  batch_norm: false
  share_encoder: true    # one CNN; the critic loss trains it
critic:
  hidden: 600
  batch_norm: false
num_episodes: 100000
num_max_steps: 3000
total_steps: 0            # cloning only; raise it to fine-tune with TD3 afterwards
discount_factor: 0.99
training_interval: 4
start_training_at: 5000
evaluation_samples: 20
eval_interval: 25000
soft_target_update_rate: 0.005
snapshot_interval: 50
replay_memory:
  mode: buffer
  memory_size: 100000
  sample_size: 32
strategy:
  method: gaussian
  epsilon: 1.0
  epsilon_decay_method: linear
  epsilon_decay: 0.000005
  epsilon_decay_per_step: true
  min_epsilon: 0.1
  sigma: [0.2, 0.2, 0.1]
actor_optimizer: {optimizer: adam, learning_rate: 0.001}
critic_optimizer: {optimizer: adam, learning_rate: 0.0003}
loss: mse
clip_grad_norm: 10.0
td3: {policy_noise: 0.2, noise_clip: 0.5, policy_delay: 2}
demonstrations:
  dataset: data/expert          # pixeldrive record --disturb 0.2 --episodes 40 --track-seed 0-49 --out data/expert
  pretrain_updates: 4000
  pretrain_td: false            # clone only: the critic waits for the fine-tuning
  batch_size: 64
  bc_weight: 2.5                # with total_steps > 0: keep cloning during TD3 (TD3+BC); see docs/training.md
