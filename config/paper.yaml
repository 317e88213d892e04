# Paper-scale configuration: Table 2 of the paper plus the modelling defaults of ARCHITECTURE.md.
# Validated against config/schema.yaml. An experiment lists what it changes; `inherit` starts from another.

defaults:
  # Table 2
  gamma: 0.999
  lr: 0.001
  epsilon_initial: 1.0
  epsilon_final: 0.1
  batch_size: 512
  replay_capacity: 10000000
  target_update: 20          # K, episodes
  num_stages: 4              # H
  max_steps: 1000            # T
  # eq. 4 as written; the learning issue calibrates these
  loss: mse
  double_dqn: false
  grad_clip: null
  replay_warmup: 0
  # open in the paper (ARCHITECTURE.md)
  hidden: [64, 64]
  control_period: 0.2
  action_noise: 0.0
  num_envs: 16
  # instrumentation
  eval_every: 100
  eval_episodes: 20
  eval_epsilon: 0.0
  checkpoint_every: 100
  select_best: false

experiments:
  # Table 3: one robot, 0.1 kg pallet
  single_none:
    num_robots: 1
    pallet_mass: 0.1
    curriculum: none
    episodes: 2000           # M
    iterations: 100          # L
    frames: 1
  single_region:
    inherit: single_none
    curriculum: region
