# Smoke configuration (CI): the whole workflow in a few minutes on 2 cores. It starts from paper.yaml and
# shrinks every experiment and the evaluations; nothing it produces is a result.
base: extensions.yaml
overrides:
  episodes: 8
  max_steps: 30
  iterations: 10
  num_envs: 2
  batch_size: 32
  eval_every: 4
  eval_episodes: 2
  checkpoint_every: 4
workflow:
  config_file: config/smoke.yaml
  seeds: [0]
  eval_episodes: 10
  tables:
    table4_as_written: [multi_region_reuse_paper_as_written]  # one: the as-written Q_single path
  noise_sigmas: [0, 2]
  record_episodes: [0]
  fig7_episodes: [0, 1]
screening:                   # one run of each screen, the residual's Q_single from the state screen
  screens:
    state:
      experiments: [{name: single_region_last_action_add_deep_isotropic, seeds: [0]}]
    remedies:
      experiments: [{name: multi_region_reuse_margin, seeds: [0]}]
    residual:
      experiments: [{name: multi_region_reuse_residual_centred_l2_last_action_add_deep_isotropic, seeds: [0]}]
    cooperation:               # its Q_single: the workflow's single_region; its noise: noise_sigmas'
      noise: [2]
      experiments: [{name: multi_region_reuse_residual_centred_l2_pallet_yaw_partner, seeds: [0]}]
