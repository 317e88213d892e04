$schema: "https://json-schema.org/draft/2020-12/schema"
title: paper_repro configuration
description: >
  Validates config/paper.yaml, config/extensions.yaml, config/smoke.yaml and any user config. `defaults` holds Table 2 and the
  modelling defaults; each entry of `experiments` changes a few keys, optionally starting from another
  experiment (`inherit`). After resolution every experiment must define every key of `experiment` but the
  learner keys (gamma, lr, loss, ...), whose defaults are those of paper_repro.learn.settings.LearnerSettings.
type: object
required: [defaults, experiments]
additionalProperties: false
properties:
  base: {type: string, description: a config file (relative to this one) whose keys this file changes}
  defaults: {$ref: "#/$defs/partial_experiment"}
  experiments:
    type: object
    minProperties: 1
    additionalProperties: {$ref: "#/$defs/partial_experiment"}
  overrides:
    allOf: [{$ref: "#/$defs/partial_experiment"}]
    description: keys applied to every experiment after inheritance (the smoke config's reductions)
  many_robots:
    type: object
    additionalProperties: false
    required: [robots]
    description: "three and four robots (docs/many_robots.md): the target many_robots, beside the tables"
    properties:
      robots: {type: array, items: {enum: [3, 4]}, minItems: 1, uniqueItems: true, description: "N: the pallet built for N robots (scene.pallet.pallet_for), probed by N - 1 robots and driven by teams of N - 1 and N Q_singles"}
      experiments:
        type: object
        additionalProperties: {type: array, items: {type: integer, minimum: 0}, minItems: 1, uniqueItems: true}
        description: "the trained runs of three and four robots: experiment -> its seeds (each reusing that seed's Q_single where it reuses one)"
      record: {type: string, description: "the run of many_robots.experiments whose first seed's test episodes (workflow.record_episodes) are recorded (rerun)"}
  source:
    enum: [train, reference]
    description: train every run from scratch, or rebuild tables and figures from data/reference
  screening:
    type: object
    additionalProperties: false
    required: [default, screens]
    description: the screens (paper_repro.workflow_tables.Screen), workflow targets beside the tables
    properties:
      default:
        type: object
        additionalProperties: false
        description: the default the screens ran on, as a config file changes the one it is based on
        properties:
          defaults: {type: object}
          experiments: {type: object, additionalProperties: {type: object}}
      screens:
        type: object
        additionalProperties:
          type: object
          additionalProperties: false
          required: [dir, experiments]
          properties:
            dir: {type: string, pattern: "^[A-Za-z0-9_]+$", description: "the screen's directory under data/reference/ (committed) and data/screens/ (trained)"}
            on_current_default: {type: boolean, description: "its experiments resolve on the config's own default (else on screening.default); its policy-reuse runs start from the workflow's Q_single and face the workflow's pair"}
            noise: {type: array, items: {type: number, exclusiveMinimum: 0}, uniqueItems: true, description: "eq. 8 sigmas its runs are also evaluated at, greedy"}
            experiments:
              type: array
              items:
                type: object
                additionalProperties: false
                required: [name, seeds]
                properties:
                  name: {type: string, minLength: 1}
                  seeds: {type: array, items: {type: integer, minimum: 0}, minItems: 1, uniqueItems: true}
  workflow:
    type: object
    additionalProperties: false
    required: [config_file, reference_dir, seeds, eval_episodes, eval_epsilons, tables, as_written_seeds, noise_sigmas, record_episodes, fig7_episodes, fig7_experiments, threads_per_run]
    properties:
      config_file: {type: string, description: this config's path, handed to every CLI call of the workflow}
      reference_dir: {type: string, minLength: 1, description: "the committed runs that source=reference rebuilds from (data/reference: the calibrated default's)"}
      seeds: {type: array, items: {type: integer, minimum: 0}, minItems: 1, uniqueItems: true}
      eval_episodes: {type: integer, minimum: 1, description: fixed test starts per evaluation (200)}
      eval_epsilons: {type: array, items: {type: number, exclusiveMinimum: 0, maximum: 1}, uniqueItems: true, description: "Tables 3 and 4 (not Table 5) are also evaluated epsilon-greedy with each (ref. 22: 0.05)"}
      tables:
        type: object
        additionalProperties: false
        required: [table3, table3_beyond, table3_as_written, table4, remedies, table4_as_written, table5]
        description: what each table holds (paper_repro.workflow_tables)
        properties:
          table3: {type: array, items: {type: string, minLength: 1}, uniqueItems: true, description: "Table 3's columns, the paper's (Fig. 5)"}
          table3_beyond: {type: array, items: {type: string, minLength: 1}, uniqueItems: true, description: "one-robot rows beyond the paper, every seed"}
          table3_as_written: {type: array, items: {type: string, minLength: 1}, uniqueItems: true, description: "Table 3 with eq. 4 and Table 2 as written, every seed"}
          table4: {type: array, items: {type: string, minLength: 1}, uniqueItems: true, description: "Table 4's five methods, the paper's order"}
          remedies: {type: array, items: {type: string, minLength: 1}, uniqueItems: true, description: "region growing + reuse with a remedy (beyond the paper): rows of Tables 4 and 5, every seed"}
          table4_as_written: {type: array, items: {type: string, minLength: 1}, uniqueItems: true, description: "Table 4's methods as written, beside it (seeds: as_written_seeds)"}
          table5: {type: string, minLength: 1, description: "the experiment of Table 5's noise sweep"}
      as_written_seeds: {type: array, items: {type: integer, minimum: 0}, uniqueItems: true, description: "the seeds of tables.table4_as_written"}
      noise_sigmas: {type: array, items: {type: number, minimum: 0}, minItems: 1, description: Table 5}
      record_episodes: {type: array, items: {type: integer, minimum: 0}, description: recorded per method}
      fig7_episodes: {type: array, items: {type: integer, minimum: 0}, minItems: 1, description: Figure 7 panels}
      fig7_experiments: {type: array, items: {type: string, minLength: 1}, minItems: 1, uniqueItems: true, description: "the rows of Figure 7: two-robot rows of Table 4"}
      threads_per_run: {type: integer, minimum: 1, description: simulator threads of each training job}
$defs:
  partial_experiment:
    type: object
    additionalProperties: false
    properties:
      inherit: {type: string, description: name of the experiment this one starts from}
      num_robots: {enum: [1, 2, 3, 4], description: "robots pushing the pallet: 1 or 2 (the paper), 3 or 4 (beyond it)"}
      pallet_mass: {enum: [0.1, 0.3, 0.6, 1.0], description: "the paper's kg, naming its two pallets: 0.1 light (one robot), 0.3 heavy (two; Sec. 7.2-7.3); beyond it 0.6 and 1.0, the pallets of three and four robots (scene.pallet.PALLETS)"}
      curriculum: {enum: [none, region], description: region growing (Sec. 6.1) or the whole arena}
      learner: {enum: [dqn, iql], description: one Q-network over the joint action, or one per robot (IQL)}
      policy_reuse: {type: boolean, description: single- to multi-robot curriculum (Algorithm 2)}
      q_single_source: {type: string, minLength: 1, description: "policy reuse: the experiment whose same-seed run gives Q_single (the workflow's --reuse-from)"}
      reuse_choice: {enum: [step, episode, jump_start], description: "Algorithm 2's psi coin, drawn every step (as printed) or once per episode; or Q_single's first round(psi T) steps of each episode (JSRL)"}
      reuse_epsilon: {type: number, minimum: 0, maximum: 1, description: per-robot exploration of the Q_single actions}
      episodes: {type: integer, minimum: 1, description: M in Table 2}
      max_steps: {type: integer, minimum: 1, description: T in Table 2}
      iterations: {type: integer, minimum: 0, description: L in Table 2, gradient steps per finished episode}
      num_envs: {type: integer, minimum: 1, description: parallel environments collecting episodes}
      control_period: {type: number, exclusiveMinimum: 0, description: seconds per control step}
      num_stages: {type: integer, minimum: 1, description: H in Table 2}
      frames: {type: integer, minimum: 1, description: consecutive eq. 5 frames per robot in the Q input}
      hidden: {type: array, items: {type: integer, minimum: 1}, minItems: 1, description: MLP hidden sizes}
      gamma: {type: number, minimum: 0, maximum: 1, description: discount factor}
      lr: {type: number, exclusiveMinimum: 0, description: Adam learning rate}
      batch_size: {type: integer, minimum: 1}
      replay_capacity: {type: integer, minimum: 1}
      target_update: {type: integer, minimum: 1, description: K in Table 2, episodes between target copies}
      epsilon_initial: {type: number, minimum: 0, maximum: 1}
      epsilon_final: {type: number, minimum: 0, maximum: 1}
      loss: {enum: [mse, huber], description: eq. 4 as written (mse) or Huber (Mnih et al. 2015)}
      double_dqn: {type: boolean, description: Double-DQN targets (van Hasselt et al. 2016)}
      conservative_alpha: {type: number, minimum: 0, description: "weight of the CQL(H) term (beyond the paper; 0: off)"}
      advantage_alpha: {type: number, minimum: 0, exclusiveMaximum: 1, description: "alpha of the advantage-learning target (Bellemare et al. 2016; beyond the paper; 0: off)"}
      n_step: {type: integer, minimum: 1, description: "n of the n-step returns in the replay (beyond the paper; 1: one-step, eq. 4)"}
      dueling: {type: boolean, description: "a dueling head: value and advantage outputs after the hidden layers (Wang et al. 2016)"}
      conservative_data: {enum: [all, demonstrations], description: "the transitions the CQL(H) term covers: all, or those whose action Q_single chose"}
      demo_margin_weight: {type: number, minimum: 0, description: "lambda of DQfD's large-margin loss on Q_single's transitions (Hester et al. 2018; 0: off)"}
      demo_margin: {type: number, minimum: 0, description: "l of the large-margin loss: how far Q_single's action must stay above the others"}
      bcq_threshold: {type: number, minimum: 0, exclusiveMaximum: 1, description: "tau of discrete BCQ: the target's max only over actions a behaviour-cloning net gives tau of the likeliest's probability (Fujimoto et al. 2019; 0: off)"}
      q_single_init_steps: {type: integer, minimum: 0, description: "regression steps fitting Q_multi(S, a1 * 6 + a2) to Q_single(s1, a1) + Q_single(s2, a2) before the first update (policy reuse; 0: off)"}
      residual_prior: {enum: [none, sum, mean, mean_advantages, advantages], description: "Q_multi = P + R on the frozen Q_single pair P (policy reuse; none: one network, Fig. 3)"}
      residual_l2: {type: number, minimum: 0, description: "weight of the L2 term that pulls a residual Q_multi's R towards zero (0: off)"}
      residual_l2_centred: {type: boolean, description: "the L2 term on R(s, a) - mean_b R(s, b), leaving R's state value free"}
      residual_over: {enum: [team, pairs, robots], description: "what a residual Q_multi's R sums over: one network over the team, or one shared by every pair (a coordination graph) or every robot (VDN)"}
      kickstart_weight: {type: number, minimum: 0, description: "lambda of kickstarting: the KL term towards the Q_single pair's joint softmax on every replayed state, annealed by psi (0: off)"}
      kickstart_temperature: {type: number, exclusiveMinimum: 0, description: "tau of kickstarting's softmaxes, in units of Q"}
      grad_clip: {type: [number, "null"], exclusiveMinimum: 0, description: max gradient L2 norm, null = off}
      update: {enum: [fast, reference], description: "the gradient step: hand-written (fast) or autograd and torch.optim.Adam (reference); tested equal"}
      replay_warmup: {type: integer, minimum: 0, description: transitions stored before updates start}
      action_noise:
        description: "eq. 8 sigma during training; several: each training episode draws its own from them"
        oneOf:
          - {type: number, minimum: 0}
          - {type: array, items: {type: number, minimum: 0}, minItems: 1}
      wall_penalty: {enum: [replace, add], description: "eq. 7: a wall contact replaces the distance terms (as printed) or adds to them"}
      wall_penalty_scale: {type: number, minimum: 0, description: "the factor on eq. 7's wall penalties (1: as printed)"}
      together_weight: {type: number, minimum: 0, description: "the weight on the rise of rules.together, the robots pushing side by side towards the goal, added to eq. 7 (0: as printed)"}
      state:
        enum: [paper, last_action, walls, last_action_walls, last_action_pallet_yaw, last_action_partner, last_action_pallet_yaw_partner]
        description: "each robot's frame: eq. 5 (paper), and beyond the paper its previous action one-hot, its distances to the four walls, the pallet's yaw, its partner (rules.STATE_PARTS)"
      start_frames: {enum: [repeat, zeros], description: "a new episode's older frames: its first frame repeated, or zeros"}
      floor_friction: {enum: [axes, isotropic], description: "how the floor holds the pallet: friction on each planar joint (a square) or Coulomb's through a floor contact (a circle)"}
      eval_every: {type: integer, minimum: 1, description: finished episodes between greedy evaluations}
      eval_episodes: {type: integer, minimum: 1, description: starts per evaluation set during training}
      eval_max_steps: {type: [integer, "null"], minimum: 1, description: "control steps of a validation episode during training (null: T)"}
      eval_epsilon: {type: number, minimum: 0, maximum: 1, description: epsilon of evaluation episodes}
      checkpoint_every: {type: integer, minimum: 1, description: finished episodes between checkpoints}
      select_best: {type: boolean, description: model.pt is the best on the whole-arena validation starts}
  experiment:
    # its required keys are the fields of paper_repro.config.Experiment without a default (every key but
    # the learner keys of paper_repro.learn.settings.LearnerSettings; added when the schema is loaded)
    allOf: [{$ref: "#/$defs/partial_experiment"}]
