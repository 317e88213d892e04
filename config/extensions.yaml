# Beyond the paper, on top of config/paper.yaml: the paper's method with eq. 4 and Table 2 exactly as
# written, the CQL(H) term, the remedies of policy reuse's extrapolation error (docs/policy_reuse.md), and what
# the Snakefile runs. config/README.md lists every key.
base: paper.yaml

experiments:
  # Eq. 4 and Table 2 exactly, with the paper's single frame and the 5 Hz control of ROBOTIS' DQN.
  single_none_paper_as_written:
    inherit: single_none
    <<: &paper_as_written
      gamma: 0.999
      advantage_alpha: 0.0
      n_step: 1
      dueling: false
      control_period: 0.2
      loss: mse
      double_dqn: false
      grad_clip: null
      lr: 0.001
      select_best: false
      state: paper           # eq. 5
      wall_penalty: replace  # eq. 7 as printed
    frames: 1
    episodes: 2000           # Table 2's M (single)
    eval_max_steps: 750      # the same 150 s as 300 steps at 0.5 s
  single_region_paper_as_written:
    inherit: single_none_paper_as_written
    curriculum: region
  # Beyond the paper: the calibrated default with eq. 5's state as written (Table 3's state row).
  single_region_paper_state:
    inherit: single_region
    state: paper

  # Beyond the paper: the CQL(H) term, which lets Q_multi learn from Q_single's episodes (docs/archive/old_scene.md).
  multi_region_reuse_conservative:
    inherit: multi_region_reuse
    conservative_alpha: 1.0
  multi_reuse_conservative:
    inherit: multi_reuse
    conservative_alpha: 1.0
  multi_region_conservative:
    inherit: multi_region
    conservative_alpha: 1.0
  # Beyond the paper: remedies that treat Q_single's transitions as demonstrations (docs/policy_reuse.md).
  multi_region_reuse_conservative_demonstrations:
    inherit: multi_region_reuse_conservative
    conservative_data: demonstrations
  multi_region_reuse_margin:
    inherit: multi_region_reuse
    demo_margin_weight: 1.0
  multi_region_reuse_bcq:
    inherit: multi_region_reuse
    bcq_threshold: 0.3
  multi_region_reuse_init:
    inherit: multi_region_reuse
    q_single_init_steps: 2000  # batches of 512 from the states stored by the first finished episode
  # Beyond the paper: a residual Q_multi = P + R on the frozen Q_single pair P, R starting at zero, so that
  # the greedy policy starts as the pair's and leaves it only where the data says so (docs/residual_q_multi.md).
  multi_region_reuse_residual:
    inherit: multi_region_reuse
    residual_prior: advantages  # each robot's own advantages; R learns the pair's value from zero
  multi_region_reuse_residual_l2:
    inherit: multi_region_reuse_residual
    residual_l2: 1.0
  multi_region_reuse_residual_centred_l2:
    inherit: multi_region_reuse_residual_l2
    residual_l2_centred: true  # the pull on R's ranking of the actions only, its state value free
  # Beyond the paper: the remedy trained under eq. 8's noise (action-robust RL, Tessler et al. 2019),
  # where the pair breaks the deadlocks it meets greedy (docs/cooperation.md).
  multi_region_reuse_residual_centred_l2_train_noise_levels:
    inherit: multi_region_reuse_residual_centred_l2
    action_noise: [0.0, 0.5, 1.0]  # each training episode draws its sigma from these
  # Beyond the paper: what cooperation needs in R's state, the pallet's yaw relative to each robot and
  # where its partner is and faces; P keeps each robot's Q_single on its own part of each frame.
  multi_region_reuse_residual_centred_l2_pallet_yaw_partner:
    inherit: multi_region_reuse_residual_centred_l2
    state: last_action_pallet_yaw_partner
  # Beyond the paper: the remedy rewarded for the robots pushing side by side towards the goal (eq. 7 plus
  # the weight times the rise of rules.together), against the adjacent-faces deadlock its failures end in.
  multi_region_reuse_residual_centred_l2_together:
    inherit: multi_region_reuse_residual_centred_l2
    together_weight: 0.2     # a fifth of the success reward for getting side by side behind the pallet
  # Beyond the paper: the remedy's centred pull at a quarter and at four times its weight, the remedy
  # with jump-start reuse (the pair drives the first psi T steps of each episode instead of the coin), and
  # both jump-start and the pull at four times its weight.
  multi_region_reuse_residual_centred_l2_weak:
    inherit: multi_region_reuse_residual_centred_l2
    residual_l2: 0.25        # R freer to leave the pair's ranking of the actions
  multi_region_reuse_residual_centred_l2_strong:
    inherit: multi_region_reuse_residual_centred_l2
    residual_l2: 4.0         # R held closer to the pair's ranking, which breaks its deadlocks under noise
  multi_region_reuse_residual_centred_l2_jump_start:
    inherit: multi_region_reuse_residual_centred_l2
    reuse_choice: jump_start
  multi_region_reuse_residual_centred_l2_jump_start_strong:
    inherit: multi_region_reuse_residual_centred_l2_jump_start
    residual_l2: 4.0         # jump-start's greedy gain with the strong pull's robustness to noise
  # Beyond the paper: kickstarting (Schmitt et al. 2018), a KL term towards the pair's joint softmax on
  # every replayed state, annealed by psi; and jump-start reuse (JSRL, Uchendu et al. 2022), the pair
  # driving the first psi T steps of each episode instead of the coin of every step.
  multi_region_reuse_kickstart:
    inherit: multi_region_reuse
    kickstart_weight: 0.01
  multi_region_reuse_jump_start:
    inherit: multi_region_reuse
    reuse_choice: jump_start
  # The same on the state screen's best Q_single (the previous action in each frame, eq. 7's wall
  # penalty added, 256 wide, the isotropic floor), where the pair alone reaches 0.560-0.625 (seeds 0-2).
  multi_region_reuse_last_action_add_isotropic:
    inherit: multi_region_reuse
    state: last_action
    wall_penalty: add
    floor_friction: isotropic
    q_single_source: single_region_last_action_add_wide_isotropic
  multi_region_reuse_residual_last_action_add_isotropic:
    inherit: multi_region_reuse_last_action_add_isotropic
    residual_prior: advantages
  multi_region_reuse_residual_mean_advantages_last_action_add_isotropic:
    inherit: multi_region_reuse_residual_last_action_add_isotropic
    residual_prior: mean_advantages  # the robots' mean value plus each robot's own advantages
  multi_region_reuse_residual_l2_last_action_add_isotropic:
    inherit: multi_region_reuse_residual_last_action_add_isotropic
    residual_l2: 1.0
  # The same on the state screen's three layers of 256 (0.885 greedy alone, the pair 0.617 in the mean, seeds 0-2).
  multi_region_reuse_last_action_add_deep_isotropic:
    inherit: multi_region_reuse_last_action_add_isotropic
    q_single_source: single_region_last_action_add_deep_isotropic
  multi_region_reuse_residual_l2_last_action_add_deep_isotropic:
    inherit: multi_region_reuse_last_action_add_deep_isotropic
    residual_prior: advantages
    residual_l2: 1.0
  multi_region_reuse_residual_centred_l2_last_action_add_deep_isotropic:
    inherit: multi_region_reuse_residual_l2_last_action_add_deep_isotropic
    residual_l2_centred: true  # the pull on R's ranking of the actions only, its state value free
  multi_region_reuse_kickstart_last_action_add_deep_isotropic:
    inherit: multi_region_reuse_last_action_add_deep_isotropic
    kickstart_weight: 0.01
  multi_region_reuse_jump_start_last_action_add_deep_isotropic:
    inherit: multi_region_reuse_last_action_add_deep_isotropic
    reuse_choice: jump_start
  multi_region_reuse_margin_last_action_add_deep_isotropic:
    inherit: multi_region_reuse_last_action_add_deep_isotropic
    demo_margin_weight: 1.0
  # Beyond the paper's N <= 2 (docs/many_robots.md): three and four robots on the isotropic floor, each on
  # the pallet built for it, which one robot fewer cannot move. The method: the chosen two-robot remedy's
  # residual on the team of frozen Q_singles with jump-start reuse, R one network shared by every pair of
  # robots (a coordination graph); VDN: the same with R shared by every robot, no pair terms; IQL from
  # scratch; for three robots the paper's joint Q_multi (216 outputs) under Algorithm 2.
  three_robots_residual_pairs:
    inherit: multi_region_reuse_residual_centred_l2
    <<: &three_robots
      num_robots: 3
      pallet_mass: 0.6         # scene.pallet.PALLETS["0.6"]: 240 kg, resting on its corners
    residual_over: pairs
  three_robots_residual_pairs_jump_start:
    inherit: three_robots_residual_pairs
    reuse_choice: jump_start   # the team drives the first psi T steps of each episode (the two robots' best)
  three_robots_residual_pairs_low_epsilon:
    inherit: three_robots_residual_pairs
    epsilon_initial: 0.2       # each stage explores from 0.2, not 1.0: a random joint action moves three
                               # robots at random, and R starts at the team (whose epsilon 0.05 beats greedy)
  three_robots_residual_pairs_jump_start_m2000_l50:
    inherit: three_robots_residual_pairs_jump_start
    <<: &m2000_l50
      episodes: 2000           # M: Table 2's single-robot M (500 a stage), half its multi-robot 4000
      iterations: 50           # L: a quarter of the updates after each episode (the mean Q rises while the
                               # training return falls at 200): an eighth of the updates of a run
  three_robots_residual_pairs_jump_start_strong_m2000_l50:
    inherit: three_robots_residual_pairs_jump_start_m2000_l50
    residual_l2: 4.0         # R held 4x closer to the team's ranking: its max over 216 joint actions sits
                             # above its own n-step targets twice as far as the two robots' remedy's
  three_robots_vdn:
    inherit: three_robots_residual_pairs_jump_start
    residual_over: robots
  three_robots_iql:
    inherit: multi_iql
    <<: *three_robots
  three_robots_joint:
    inherit: multi_region_reuse
    <<: *three_robots
  four_robots_residual_pairs:
    inherit: three_robots_residual_pairs
    <<: &four_robots
      num_robots: 4
      pallet_mass: 1.0         # scene.pallet.PALLETS["1.0"]: 360 kg, resting on its corners
  four_robots_residual_pairs_jump_start:
    inherit: four_robots_residual_pairs
    reuse_choice: jump_start
  four_robots_residual_pairs_jump_start_m2000_l50:
    inherit: four_robots_residual_pairs_jump_start
    <<: *m2000_l50
  four_robots_vdn:
    inherit: three_robots_vdn
    <<: *four_robots
  four_robots_iql:
    inherit: three_robots_iql
    <<: *four_robots
  # The baselines with the method's eighth of the updates (M = 2000, L = 50), beside which it is measured.
  three_robots_vdn_m2000_l50:
    inherit: three_robots_vdn
    <<: *m2000_l50
  three_robots_iql_m2000_l50:
    inherit: three_robots_iql
    <<: *m2000_l50
  three_robots_joint_m2000_l50:
    inherit: three_robots_joint
    <<: *m2000_l50
  four_robots_vdn_m2000_l50:
    inherit: four_robots_vdn
    <<: *m2000_l50
  four_robots_iql_m2000_l50:
    inherit: four_robots_iql
    <<: *m2000_l50
# Eq. 4 and Table 2 exactly (Q_multi keeps the 3 frames of Fig. 3); the reuse variants reuse the
  # same seed's single_region_paper_as_written run (same 0.2 s control period).
  multi_dqn_paper_as_written:
    inherit: multi_dqn
    <<: *paper_as_written
    q_single_source: single_region_paper_as_written
  multi_region_paper_as_written:
    inherit: multi_dqn_paper_as_written
    curriculum: region
  multi_reuse_paper_as_written:
    inherit: multi_dqn_paper_as_written
    policy_reuse: true
  multi_region_reuse_paper_as_written:
    inherit: multi_region_paper_as_written
    policy_reuse: true
  multi_iql_paper_as_written:
    inherit: multi_dqn_paper_as_written
    learner: iql
  # Beyond the paper, the state screen (not in the workflow's tables): what each robot's frame holds
  # (docs/stuck_robots.md).
  single_region_last_action:
    inherit: single_region
    state: last_action       # eq. 5 and the robot's previous action one-hot (R2D2)
  single_region_last_action_zeros:
    inherit: single_region_last_action
    start_frames: zeros      # a new episode's older frames are zeros: "just started" is not "stuck"
  single_region_walls:
    inherit: single_region
    state: walls             # eq. 5 and the distances to the four walls along the robot's axes
  single_region_last_action_walls:
    inherit: single_region
    state: last_action_walls
  # Beyond the paper: eq. 7's wall penalty added to the distance terms instead of replacing them, which
  # removes the reward loop of eq. 7 as printed (retreat along a wall for -0.005 a step, approach in free
  # space for +0.1 a metre) that makes walls good places to be.
  single_region_add:
    inherit: single_region
    wall_penalty: add
  single_region_last_action_add:
    inherit: single_region_last_action
    wall_penalty: add
  # Beyond Table 2: training ends each stage at epsilon 0.01 (Dopamine's Rainbow) instead of 0.1, so that
  # the greedy policy's own loops (a robot pushing into a wall) reach the replay memory: at 0.1 a random
  # action breaks them within a few steps, and the greedy test never meets what training corrected.
  single_region_last_action_add_low_epsilon:
    inherit: single_region_last_action_add
    epsilon_final: 0.01
  # Beyond the paper: the network, on the previous action with eq. 7's penalty added.
  single_region_last_action_add_dueling:
    inherit: single_region_last_action_add
    dueling: true            # a value and an advantage output (Wang et al. 2016)
  single_region_last_action_add_wide:
    inherit: single_region_last_action_add
    hidden: [256, 256]
  single_region_last_action_add_deep:
    inherit: single_region_last_action_add_wide
    hidden: [256, 256, 256]
  # Beyond the paper: 10-step returns instead of 5, so that a pinned robot's escape (Table 1's 3.3 m turning
  # radius asks for several steps backwards before it can turn) reaches the value of the state it starts in.
  single_region_last_action_add_wide_n10:
    inherit: single_region_last_action_add_wide
    n_step: 10
  # Beyond the stored runs: Coulomb's isotropic floor friction for the pallet instead of MuJoCo's friction on
  # each planar joint, which is a square and holds the heavy pallet against two robots pushing along a world
  # diagonal (docs/heavy_pallet.md).
  single_region_isotropic:
    inherit: single_region
    floor_friction: isotropic
  single_region_last_action_add_wide_isotropic:
    inherit: single_region_last_action_add_wide
    floor_friction: isotropic
  # Capacity on the isotropic floor (of the learner changes screened, only a wider network helped).
  single_region_last_action_add_deep_isotropic:
    inherit: single_region_last_action_add_wide_isotropic
    hidden: [256, 256, 256]
  single_region_last_action_add_wide512_isotropic:
    inherit: single_region_last_action_add_wide_isotropic
    hidden: [512, 512]
  # More data (docs/stuck_robots.md's lead: stage 4, the whole arena, is 500 of the 2000 episodes): Algorithm 1's
  # M doubled, so each of the four stages runs 1000 episodes at the same gradient steps per episode.
  single_region_last_action_add_deep_isotropic_m4000:
    inherit: single_region_last_action_add_deep_isotropic
    episodes: 4000
  # A larger gap where a robot is pinned (docs/stuck_robots.md, "What the 3 x 256 network believes where it is
  # stuck"): eq. 7's wall penalties ten times as large, -0.1 (pallet) and -0.05 (robot).
  single_region_last_action_add_deep_isotropic_wall10:
    inherit: single_region_last_action_add_deep_isotropic
    wall_penalty_scale: 10.0

# The screens: the screening runs committed in data/reference/screening*/, each a workflow target
# (workflow/rules/screening.smk): `snakemake --cores 2 screening` trains, evaluates and tables every screen
# (data/screens/, figures/screens/), `snakemake --cores 2 screen_state` one of them, and `--config
# source=reference` tables the committed runs without training. A screen's experiments resolve on the
# calibrated default they were screened on, `default` (it preceded today's: docs/archive/eq5_state_axes_floor.md),
# or, `on_current_default`, on today's; a policy-reuse run's Q_single is the same seed's run of its
# q_single_source, in the screen on the same default that lists it, else (on today's default) the
# workflow's own run, else in its own screen. `noise`: eq. 8 sigmas a screen's runs are also evaluated at.
screening:
  default:                   # eq. 5's state, eq. 7 as printed, the per-axis floor, a 64 x 64 Q_single, M = 2000
    defaults: {state: paper, wall_penalty: replace, floor_friction: axes}
    experiments:
      single_none: {episodes: 2000, hidden: [64, 64]}
  screens:
    state:                   # one robot: what each frame holds, eq. 7's wall penalty, exploration, the network
      dir: screening_state
      experiments:
        - {name: single_region_add, seeds: [0, 1]}
        - {name: single_region_last_action, seeds: [0, 1]}
        - {name: single_region_last_action_add, seeds: [0, 1, 2]}
        - {name: single_region_last_action_add_deep_isotropic, seeds: [0, 1, 2]}
        - {name: single_region_last_action_add_deep_isotropic_m4000, seeds: [0, 1, 2]}
        - {name: single_region_last_action_add_dueling, seeds: [0, 1]}
        - {name: single_region_last_action_add_low_epsilon, seeds: [0, 1]}
        - {name: single_region_last_action_add_wide, seeds: [0, 1, 2]}
        - {name: single_region_last_action_add_wide_isotropic, seeds: [0, 1, 2]}
        - {name: single_region_last_action_add_wide_n10, seeds: [1]}
        - {name: single_region_last_action_zeros, seeds: [0, 1]}
        - {name: single_region_walls, seeds: [0, 1]}
    remedies:                # two robots: remedies of policy reuse's extrapolation error (docs/policy_reuse.md)
      dir: screening
      experiments:
        - {name: multi_region, seeds: [0]}
        - {name: multi_region_reuse, seeds: [0, 1]}
        - {name: multi_region_reuse_bcq, seeds: [0, 1]}
        - {name: multi_region_reuse_conservative_demonstrations, seeds: [0, 1]}
        - {name: multi_region_reuse_init, seeds: [0, 1]}
        - {name: multi_region_reuse_margin, seeds: [0, 1]}
    residual:                # two robots: Q_multi on the frozen pair of the state screen's 3 x 256 Q_single
      dir: screening_reuse
      experiments:
        - {name: multi_region_reuse_jump_start_last_action_add_deep_isotropic, seeds: [0, 1]}
        - {name: multi_region_reuse_kickstart_last_action_add_deep_isotropic, seeds: [0, 1]}
        - {name: multi_region_reuse_last_action_add_deep_isotropic, seeds: [0, 1]}
        - {name: multi_region_reuse_margin_last_action_add_deep_isotropic, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_centred_l2_last_action_add_deep_isotropic, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_l2_last_action_add_deep_isotropic, seeds: [0, 1]}
    cooperation:             # two robots on today's default: what makes them push together (docs/cooperation.md)
      dir: screening_cooperation
      on_current_default: true
      noise: [0.5, 1]
      experiments:
        - {name: multi_region_reuse_residual_centred_l2_jump_start, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_centred_l2_jump_start_strong, seeds: [0]}
        - {name: multi_region_reuse_residual_centred_l2_pallet_yaw_partner, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_centred_l2_train_noise_levels, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_centred_l2_strong, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_centred_l2_together, seeds: [0, 1]}
        - {name: multi_region_reuse_residual_centred_l2_weak, seeds: [0]}

# Beyond the paper: three and four robots (docs/many_robots.md), `snakemake --cores 2 many_robots`.
many_robots:
  robots: [3, 4]             # each on the pallet built for it, which one robot fewer cannot move
  experiments:               # the runs of three and four robots, each with its seeds
    # The runs the issue asks for, with an eighth of the two-robot defaults' updates (M = 2000, L = 50): a
    # run with all of them (the 4 h of three_robots_residual_pairs_jump_start on 2 cores) fits no session,
    # and on seed 0 the method ends within its interval with either
    three_robots_residual_pairs_jump_start_m2000_l50: [0, 1, 2]   # the method: the residual over pairs
    three_robots_residual_pairs_jump_start_strong_m2000_l50: [0]   # screened: its pull 4x stronger
    three_robots_vdn_m2000_l50: [0, 1, 2]
    three_robots_iql_m2000_l50: [0, 1, 2]
    three_robots_joint_m2000_l50: [0]        # the paper's joint Q_multi (216 outputs), Algorithm 2
    four_robots_residual_pairs_jump_start_m2000_l50: [0, 1, 2]
    four_robots_vdn_m2000_l50: [0]
    four_robots_iql_m2000_l50: [0]
    # Seed 0 with the two-robot defaults (M = 4000, L = 200): the method, two screens of it (without
    # jump-start reuse; each stage exploring from epsilon 0.2) and IQL
    three_robots_residual_pairs_jump_start: [0]
    three_robots_residual_pairs: [0]
    three_robots_residual_pairs_low_epsilon: [0]
    three_robots_iql: [0]
  record: four_robots_residual_pairs_jump_start_m2000_l50   # rerun recordings of its seed 0's test episodes
# What the Snakefile runs: every experiment for every seed, evaluations, the noise sweep, recordings.
source: train                # `snakemake --config source=reference` rebuilds from data/reference instead
workflow:
  config_file: config/extensions.yaml
  reference_dir: data/reference  # the committed runs of this config (source=reference)
  seeds: [0, 1, 2]
  eval_episodes: 200         # the fixed test starts of Tables 3-5
  eval_epsilons: [0.05]      # Tables 3 and 4 beside greedy: the evaluation epsilon of the paper's ref. 22
  tables:                    # what each table holds (paper_repro.workflow_tables): the workflow, the
                             # report, the figures and the docs read it
    table3: [single_none, single_region]                  # the paper's two columns (Fig. 5)
    table3_beyond: [single_region_paper_state]           # the state's own effect: eq. 5 in the calibrated default
    table3_as_written: [single_none_paper_as_written, single_region_paper_as_written]
    table4: [multi_iql, multi_dqn, multi_region, multi_reuse, multi_region_reuse]  # the paper's order
    remedies:                # beyond the paper, Tables 4 and 5: chosen by the residual screen
                             # (docs/residual_q_multi.md), and with jump-start reuse by the cooperation
                             # screen (docs/cooperation.md)
      [multi_region_reuse_residual_centred_l2, multi_region_reuse_residual_centred_l2_jump_start]
    table4_as_written: [multi_iql_paper_as_written, multi_dqn_paper_as_written, multi_region_paper_as_written,
                        multi_reuse_paper_as_written, multi_region_reuse_paper_as_written]
    table5: multi_region_reuse  # the paper's noise sweep, its remedies and the baseline beside it
  as_written_seeds: [0]      # beside Table 4: one seed of each as-written two-robot experiment
  noise_sigmas: [0, 0.5, 1, 2, 3, 4, 5]   # Table 5, eq. 8 (0.5: between the paper's 0 and 1)
  record_episodes: [0, 1]    # evaluation episodes recorded (rerun) for every method and seed 0
  fig7_episodes: [0, 1, 2, 3]        # the evaluation episodes drawn in Figure 7 (and recorded)
  fig7_experiments:                  # Figure 7's rows: the paper's method and the chosen remedy
    [multi_region_reuse, multi_region_reuse_residual_centred_l2_jump_start]
  threads_per_run: 1
