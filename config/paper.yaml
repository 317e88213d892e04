# The paper's seven experiments at paper scale: Table 2 plus the modelling defaults (docs/modelling.md, "Modelling
# decisions"); every deviation from Table 2 says why. config/extensions.yaml adds what goes beyond the paper
# (eq. 4 as written, the remedies of policy reuse) and what the workflow runs; config/README.md lists every
# key. Validated against config/schema.yaml. An experiment lists what it changes; `inherit` starts from
# another.

defaults:
  # The learner keys (gamma, lr, loss, double_dqn, grad_clip, n_step, the remedies of policy reuse) are not
  # here: their defaults, calibrated where eq. 4 as written collapses, are those of
  # paper_repro/learn/settings.py (LearnerSettings, each field saying what Table 2 / eq. 4 has and why);
  # the *_paper_as_written experiments of extensions.yaml restore Table 2 and eq. 4 exactly.
  epsilon_initial: 1.0
  epsilon_final: 0.1
  batch_size: 512
  replay_capacity: 10000000
  target_update: 20          # K, episodes
  num_stages: 4              # H
  max_steps: 1000            # T
  # Beyond the paper
  dueling: false             # a value and an advantage output (Wang et al. 2016)
  q_single_init_steps: 0     # regression steps fitting Q_multi to Q_single(s1, a1) + Q_single(s2, a2)
  residual_prior: none       # Q_multi is one network (Fig. 3); sum | mean | (mean_)advantages: P + R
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
  wall_penalty: add          # eq. 7's distance terms plus the wall penalty (replace: as printed, which
                             # makes walls good places to be; docs/modelling.md)
  wall_penalty_scale: 1.0    # eq. 7's -0.01 (pallet) and -0.005 (robot) as printed
  together_weight: 0.0       # eq. 7 as printed; beyond it, a term for the robots pushing side by side
  state: last_action         # eq. 5 and the robot's previous action one-hot in each frame (R2D2): with
                             # eq. 5 alone a pinned robot cannot tell "stuck" from "just started"
                             # (paper: eq. 5 as written; walls, last_action_walls: screened)
  start_frames: repeat       # a new episode's frame stack repeats its first frame
  floor_friction: isotropic  # Coulomb's circle on the pallet's floor contact (axes: MuJoCo's per-joint
                             # friction on its world-axis slides, a square, in the runs of the earlier default)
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
    episodes: 4000           # M (Table 2: 2000, where 3 x 256 stays at 0.865-0.915 greedy; docs/stuck_robots.md)
    iterations: 100          # L
    frames: 3                # eq. 5 of the last 3 steps, as Q_multi (Fig. 3): a stuck robot sees it is stuck
    hidden: [256, 256, 256]  # Q_single (64 x 64 with this state: 0.760-0.860 greedy; docs/stuck_robots.md)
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
    eval_every: 400          # 10 validation points over M: every 200 took 6-15% of a run (docs/speed.md)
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
