# The paper's seven experiments at paper scale: Table 2 plus the modelling defaults (docs/modelling.md, "Modelling
# decisions"); every deviation from Table 2 says why. config/extensions.yaml adds what goes beyond the paper
# (eq. 4 as written, the remedies of policy reuse) and what the workflow runs; config/README.md lists every
# key. Validated against config/schema.yaml. An experiment lists what it changes; `inherit` starts from
# another.

defaults:
  # Table 2, except gamma (0.999 in Table 2: the action gap vanishes and every run collapses, docs/findings.md)
  gamma: 0.97
  epsilon_initial: 1.0
  epsilon_final: 0.1
  batch_size: 512
  replay_capacity: 10000000
  target_update: 20          # K, episodes
  num_stages: 4              # H
  max_steps: 1000            # T
  # Calibrated where the paper is silent or eq. 4 as written collapses (docs/results.md, docs/findings.md);
  # the *_paper_as_written experiments below restore eq. 4 and Table 2 exactly.
  loss: huber                # the DQN of the paper's ref. 22
  double_dqn: true           # ref. 25
  grad_clip: 10
  conservative_alpha: 0.0    # beyond the paper: the CQL(H) term of the *_conservative experiments
  advantage_alpha: 0.0       # beyond the paper: the advantage-learning target (Bellemare et al. 2016)
  n_step: 5                  # beyond the paper: n-step returns in the replay (1: eq. 4's one-step target)
  dueling: false             # beyond the paper: a value and an advantage output (Wang et al. 2016)
  # beyond the paper, against policy reuse's extrapolation error (docs/findings.md); off by default
  conservative_data: all     # the CQL(H) term on every transition, or only on Q_single's (demonstrations)
  demo_margin_weight: 0.0    # DQfD's large-margin loss on Q_single's transitions (Hester et al. 2018)
  demo_margin: 0.05          # its margin: about 5 action gaps of Q_single, a sixth of mean Q (eq. 7's scale)
  bcq_threshold: 0.0         # discrete BCQ's tau (Fujimoto et al. 2019: 0.3)
  q_single_init_steps: 0     # regression steps fitting Q_multi to Q_single(s1, a1) + Q_single(s2, a2)
  lr: 0.0001                 # Table 2: 0.001
  update: fast               # the hand-written gradient step; reference: autograd (tested equal)
  replay_warmup: 0
  learner: dqn
  policy_reuse: false
  q_single_source: single_region  # policy reuse: the same seed's run of this experiment gives Q_single
  reuse_choice: step         # Algorithm 2 as printed: the psi coin at every control step
  reuse_epsilon: 0.0         # Algorithm 2 as printed: Q_single acts greedily
  # open in the paper (docs/modelling.md, "Modelling decisions")
  hidden: [64, 64]
  control_period: 0.5        # s; 0.2 s (the ROBOTIS 5 Hz) learned nothing in T = 1000 steps
  action_noise: 0.0
  wall_penalty: replace
  num_envs: 16
  # instrumentation
  eval_every: 200            # 10 validation points over M; with eval_max_steps, under 5% of a run
  eval_episodes: 20
  eval_max_steps: 300        # a validation episode not done in 300 steps (150 s) counts as failed
  eval_epsilon: 0.0
  checkpoint_every: 100
  select_best: false         # model.pt: the final network (model_best.pt: the best on validation)

experiments:
  # Table 3: one robot, 0.1 kg pallet
  single_none:
    num_robots: 1
    pallet_mass: 0.1
    curriculum: none
    episodes: 2000           # M
    iterations: 100          # L
    frames: 3                # eq. 5 of the last 3 steps, as Q_multi (Fig. 3): a stuck robot sees it is stuck
  single_region:
    inherit: single_none
    curriculum: region
  # Table 4: two robots, 0.3 kg pallet, Q_multi on 3 frames of each robot and 36 joint actions (Fig. 3)
  multi_dqn:
    num_robots: 2
    pallet_mass: 0.3
    curriculum: none
    episodes: 4000           # M
    iterations: 200          # L
    frames: 3
    eval_every: 400          # 10 validation points over M: every 200 took 6-15% of a run (docs/results.md)
    eval_max_steps: null     # T: two robots take longer (a success takes 200-800 steps)
    checkpoint_every: 200
  multi_region:
    inherit: multi_dqn
    curriculum: region
  multi_reuse:               # reuses Q_single of the same seed's single_region run (train --reuse-from)
    inherit: multi_dqn
    policy_reuse: true
  multi_region_reuse:
    inherit: multi_region
    policy_reuse: true
  multi_iql:                 # one DQN per robot on its own 3 frames and 6 actions (ref. 41)
    inherit: multi_dqn
    learner: iql
