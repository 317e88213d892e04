# Helpers of the Snakefile: which runs exist, where their files are, what each job needs.
# Every input and parameter function of the rules lives here, named; the rules hold no logic.

import re
from pathlib import Path

from paper_repro.config import resolve, screened_config, validate_config, with_base
from paper_repro.learn.settings import residual_terms
from paper_repro.rules import frame_size
from paper_repro.scene.pallet import pallet_for
from paper_repro.workflow_tables import Q_SINGLE_EACH, SINGLE_ON_HEAVY, screens_of, tables_of

_resolved = with_base(config, "config")  # extensions.yaml (or smoke.yaml) on top of the files they name
config.clear()
config.update(_resolved)
validate_config(config, "snakemake config")  # a bad value fails before any job starts, naming the key

CONFIG_FILE = config["workflow"]["config_file"]
SEEDS = config["workflow"]["seeds"]
EVAL_EPISODES = config["workflow"]["eval_episodes"]
SIGMAS = config["workflow"]["noise_sigmas"]
RECORD_EPISODES = config["workflow"]["record_episodes"]
FIG7_EPISODES = config["workflow"]["fig7_episodes"]
FIG7_EXPERIMENTS = config["workflow"]["fig7_experiments"]
THREADS = config["workflow"]["threads_per_run"]
SOURCE = config.get("source", "train")
REFERENCE = SOURCE == "reference"
REFERENCE_DIR = config["workflow"]["reference_dir"]  # the committed runs of this config
TRAIN_PRIORITY = 10  # above every other rule's (0): a ready training never waits behind evaluations

TABLE_ROWS = tables_of(config)  # what each table holds: config workflow.tables, read once here
FIG5 = list(TABLE_ROWS.table3)
TABLE3 = list(TABLE_ROWS.table3_rows)
EVAL_EPSILONS = config["workflow"]["eval_epsilons"]  # Tables 3 and 4 also epsilon-greedy (ref. 22: 0.05)
TABLE4_PAPER = list(TABLE_ROWS.table4)
REMEDIES = list(TABLE_ROWS.remedies)  # beyond the paper: Tables 4 and 5, every seed
TABLE4_AS_WRITTEN = list(TABLE_ROWS.table4_as_written)  # beside Table 4, as_written_seeds only
TABLE4 = list(TABLE_ROWS.table4_rows)
FIG6 = list(TABLE_ROWS.fig6)
NOISE_EXPERIMENT = TABLE_ROWS.table5  # Table 5
TABLE5 = list(TABLE_ROWS.table5_rows)
EXPERIMENTS = {name: resolve(config, name, "snakemake config") for name in TABLE3 + TABLE4}
Q_SINGLE_SOURCE = EXPERIMENTS[NOISE_EXPERIMENT].q_single_source  # Q_single of the baseline q_single_each
HEAVY_PALLET = EXPERIMENTS[NOISE_EXPERIMENT].pallet_mass  # the two-robot experiments' pallet
_fig7_unknown = sorted(set(FIG7_EXPERIMENTS) - set(TABLE4))
if _fig7_unknown:  # Figure 7 draws two-robot runs the workflow trains
    raise ValueError(f"workflow.fig7_experiments: {_fig7_unknown} not among Table 4's rows {TABLE4}")
# Evaluations of the Q_single runs beyond their own experiment: SINGLE_ON_HEAVY, one robot alone on the
# heavy pallet (must fail, Sec. 7.3); Q_SINGLE_EACH, Q_single on each of two robots (Table 4's baseline).


def sigma_label(sigma) -> str:
    """File-name form of a noise level: 0, 1, 2.5 (the same string the evaluate rule's wildcard gets)."""
    return f"{float(sigma):g}"


def trained_run_dir(experiment, seed) -> str:
    """Where the train rule writes a run (also with wildcards: trained_run_dir("{experiment}", "{seed}"))."""
    return f"data/runs/{experiment}/seed{seed}"


def run_dir(experiment, seed) -> str:
    """A run's directory: trained here, or the committed reference copy."""
    return f"{REFERENCE_DIR}/{experiment}/seed{seed}" if REFERENCE else trained_run_dir(experiment, seed)


def policy_label(sigma, epsilon=None) -> str:
    """File-name form of an evaluation: noise{sigma}, then _eps{epsilon} unless greedy by the experiment's
    own evaluation epsilon."""
    return f"noise{sigma_label(sigma)}" + ("" if epsilon is None else f"_eps{float(epsilon):g}")


def eval_json(experiment, seed, sigma, epsilon=None) -> str:
    """An evaluation of a run; in reference mode the committed one, or, where the committed run has none
    (a noise level or epsilon added to the config later), one the evaluate rule makes from its model.pt."""
    policy = policy_label(sigma, epsilon)
    committed = f"{REFERENCE_DIR}/{experiment}/seed{seed}/eval_{policy}.json"
    if REFERENCE and Path(committed).exists():
        return committed
    return f"data/eval/{experiment}/seed{seed}_{policy}.json"


def unique_conditions(*groups) -> list:
    """(sigma, epsilon) conditions in order, each once (by its file name, policy_label)."""
    return list({policy_label(*c): c for group in groups for c in group}.values())


# The conditions each network is evaluated under (one evaluate job plays all of a network's): greedy and
# with each epsilon of eval_epsilons (Tables 3 and 4), and for Table 5's networks and Q_single on each
# robot also greedy at each noise sigma.
GREEDY_AND_EPSILONS = [(0, None), *((0, eps) for eps in EVAL_EPSILONS)]
NOISE_SWEEP = unique_conditions([(sigma, None) for sigma in SIGMAS], GREEDY_AND_EPSILONS)


def policies(conditions) -> list:
    return [policy_label(*c) for c in conditions]


def experiment_pattern(experiments) -> str:
    """A wildcard constraint that matches exactly these experiment names."""
    return "|".join(map(re.escape, experiments)) or "(?!)"


def condition_arguments(conditions):
    """The evaluate command's `--condition SIGMA[:EPSILON] OUT.json` for each condition, with the rule's
    `summaries` outputs (in the order of `conditions`)."""

    def arguments(wildcards, output) -> str:
        return " ".join(
            f"--condition {sigma_label(sigma)}{'' if eps is None else f':{float(eps):g}'} {summary}"
            for (sigma, eps), summary in zip(conditions, output.summaries, strict=True)
        )

    return arguments


def evaluate_runtime(conditions) -> int:
    """Minutes: an evaluation of 200 starts took under 2 min in the workflow run (two robots, two jobs on
    2 cores), so about 3x that per condition."""
    return 10 + 5 * len(conditions)


def condition_outputs(stem, conditions, suffix) -> list:
    """The output files of an evaluate job: `{stem}_{policy}{suffix}` for each condition (wildcards of
    `stem` kept)."""
    return [f"{stem}_{policy}{suffix}" for policy in policies(conditions)]


def model_of(wildcards) -> str:
    return f"{run_dir(wildcards.experiment, wildcards.seed)}/model.pt"


def q_single_model(wildcards) -> str:
    """The Q_single of a seed (the single_region run that policy reuse starts from)."""
    return f"{run_dir(Q_SINGLE_SOURCE, wildcards.seed)}/model.pt"


def q_single_eval_json(name, seed, sigma, epsilon=None) -> str:
    """An evaluation of a seed's Q_single beyond its own experiment (name: SINGLE_ON_HEAVY or
    Q_SINGLE_EACH); in reference mode the committed one (REFERENCE_DIR/{name}/, named as in data/eval),
    or one made from the committed model.pt where REFERENCE_DIR has none."""
    policy = policy_label(sigma, epsilon)
    committed = f"{REFERENCE_DIR}/{name}/seed{seed}_{policy}.json"
    if REFERENCE and Path(committed).exists():
        return committed
    return f"data/eval/{name}/seed{seed}_{policy}.json"


def out_dir_of(wildcards) -> str:
    return trained_run_dir(wildcards.experiment, wildcards.seed)


def trained_experiment(name):
    """A trained experiment of the workflow: one of the tables', or a run of three or four robots."""
    return EXPERIMENTS[name] if name in EXPERIMENTS else TEAM_EXPERIMENTS[name]


def train_inputs(wildcards) -> dict:
    """Policy reuse (Algorithm 2) starts from the same seed's run of the experiment's q_single_source."""
    e = trained_experiment(wildcards.experiment)
    if e.policy_reuse:
        return {"q_single": f"{trained_run_dir(e.q_single_source, wildcards.seed)}/model.pt"}
    return {}


def reuse_argument(wildcards) -> str:
    e = trained_experiment(wildcards.experiment)
    if e.policy_reuse:
        return f"--reuse-from {trained_run_dir(e.q_single_source, wildcards.seed)}"
    return ""


def network_inputs(e) -> int:
    """The Q-network's input length: each robot's frames (IQL keeps each robot's half in its own network
    and memory: the same total)."""
    return e.num_robots * e.frames * frame_size(e.state)


def memory_mb(e) -> int:
    """Replay memory grows with what is stored: M x T transitions of (2 x inputs + 3) floats at most."""
    inputs = network_inputs(e)
    rows = min(e.replay_capacity, e.episodes * e.max_steps)
    return 1500 + rows * (2 * inputs + 3) * 4 * 2 // 2**20  # x2: a checkpoint copy while it is written


def runtime_minutes(e) -> int:
    """Minutes, about 3x what the paper-scale runs take on one core here: M x L gradient steps of about
    1.24 ms + 83 ns per multiply-add of the network on one sample, fitted to a 64 x 64 Q_single's 360 s for
    2000 x 100 steps (1.8 ms a step) and a 3 x 256 one's about 5000 s for 4000 x 100 (13 ms; 7443-8108 s
    with three runs on the 2 cores); the two-robot runs' 20-37 min for 4000 x 200 (Q_multi 64 x 64) fit.
    An R summed over groups of robots runs its network on each group's row of a state."""
    rows, n_inputs, n_actions = residual_terms(e.num_robots, e.residual_over, network_inputs(e), 6**e.num_robots)
    sizes = (n_inputs, *e.hidden, n_actions)
    multiply_adds = rows * sum(a * b for a, b in zip(sizes, sizes[1:]))
    step_ms = 1.24 + 8.3e-5 * multiply_adds
    return 5 + int(3 * e.episodes * e.iterations * step_ms / 60_000)


def train_mem_mb(wildcards) -> int:
    return memory_mb(trained_experiment(wildcards.experiment))


def train_runtime(wildcards) -> int:
    return runtime_minutes(trained_experiment(wildcards.experiment))


def seeds_of(experiment) -> list:
    """The seeds of an experiment: all configured ones when training; in reference mode those with a
    committed run (a paper-scale multi-robot run is long, so fewer seeds may be committed), none for an
    experiment beyond the paper (a Table 3 row beyond it, a remedy, an as-written variant) that has no
    committed run yet. The two-robot as-written experiments run the as_written_seeds only."""
    configured = config["workflow"]["as_written_seeds"] if experiment in TABLE4_AS_WRITTEN else SEEDS
    if not REFERENCE:
        return configured
    seeds = [s for s in configured if Path(run_dir(experiment, s), "model.pt").exists()]
    if not seeds and experiment not in TABLE_ROWS.beyond:
        raise ValueError(f"source=reference: {REFERENCE_DIR}/{experiment} holds no run of seeds {configured}")
    return seeds


def table_evals(experiments, sigmas=(0,), epsilons=(None,)) -> list:
    return [
        eval_json(e, s, sigma, eps) for e in experiments for s in seeds_of(e) for sigma in sigmas for eps in epsilons
    ]


def table3_evals() -> list:
    """Table 3's experiments, greedy and with each epsilon of eval_epsilons."""
    return table_evals(TABLE3, epsilons=(None, *EVAL_EPSILONS))


def q_single_evals(name, sigmas=(0,), epsilons=(None,)) -> list:
    return [
        q_single_eval_json(name, s, sigma, eps)
        for s in seeds_of(Q_SINGLE_SOURCE)
        for sigma in sigmas
        for eps in epsilons
    ]


def table4_evals() -> list:
    """Table 4's five methods, the remedies and the as-written variants, then Q_single on each robot;
    greedy and with each epsilon of eval_epsilons."""
    epsilons = (None, *EVAL_EPSILONS)
    return table_evals(TABLE4, epsilons=epsilons) + q_single_evals(Q_SINGLE_EACH, epsilons=epsilons)


def table5_evals() -> list:
    """Table 5's noise sweep of region growing + reuse and its remedies, and of Q_single on each robot."""
    return table_evals(TABLE5, SIGMAS) + q_single_evals(Q_SINGLE_EACH, SIGMAS)


def analysis_json(analysis, name, seed) -> str:
    """An analysis (``anatomy``, ``cooperation``) of a network's greedy test episodes (a run of ``name``, or
    Q_SINGLE_EACH: the seed's Q_single on each robot); in reference mode the committed one where it exists
    (beside the run's evaluations; REFERENCE_DIR/{Q_SINGLE_EACH}/, named as in data/eval)."""
    output = f"data/eval/{name}/seed{seed}_{analysis}_noise0.json"
    committed = (
        f"{REFERENCE_DIR}/{output.removeprefix('data/eval/')}"
        if name == Q_SINGLE_EACH
        else f"{REFERENCE_DIR}/{name}/seed{seed}/{analysis}_noise0.json"
    )
    return committed if REFERENCE and Path(committed).exists() else output


TWO_ROBOT_EXPERIMENTS = [e for e in TABLE4 if EXPERIMENTS[e].num_robots == 2]


def analyses() -> list:
    """The failures' anatomy of every evaluated network (each run of Tables 3 and 4, and Q_single on each
    robot) and, of every two-robot one, where its robots push (cooperation)."""
    runs = [analysis_json("anatomy", e, s) for e in TABLE3 + TABLE4 for s in seeds_of(e)]
    runs += [analysis_json("anatomy", Q_SINGLE_EACH, s) for s in seeds_of(Q_SINGLE_SOURCE)]
    runs += [analysis_json("cooperation", e, s) for e in TWO_ROBOT_EXPERIMENTS for s in seeds_of(e)]
    return runs + [analysis_json("cooperation", Q_SINGLE_EACH, s) for s in seeds_of(Q_SINGLE_SOURCE)]


def run_models(experiments) -> list:
    """The runs' model.pt files: a run is finished (episodes.csv complete) when its model.pt exists."""
    return [f"{run_dir(e, s)}/model.pt" for e in experiments for s in seeds_of(e)]


def recorded_episodes(experiment) -> list:
    """Two evaluation episodes of each method, and the Figure 7 episodes of the methods it draws."""
    fig7 = FIG7_EPISODES if experiment in FIG7_EXPERIMENTS else []
    return sorted({*RECORD_EPISODES, *fig7})


RECORDED = FIG5 + TABLE4_PAPER + REMEDIES  # the methods recorded (their seed SEEDS[0])


def fig7_experiments() -> list:
    """The methods Figure 7 draws, a row each (in reference mode those with a committed seed SEEDS[0])."""
    return [e for e in FIG7_EXPERIMENTS if SEEDS[0] in seeds_of(e)]


def fig7_models() -> list:
    return [f"{run_dir(e, SEEDS[0])}/model.pt" for e in fig7_experiments()]


def fig7_recordings() -> list:
    """The recordings the Figure 7 job writes from the simulation it draws."""
    return [recording(e, SEEDS[0], k) for e in fig7_experiments() for k in recorded_episodes(e)]


def recording(experiment, seed, k) -> str:
    return f"data/recordings/{experiment}_seed{seed}_ep{k}.rrd"


def recordings() -> list:
    seed = SEEDS[0]
    return [recording(e, seed, k) for e in RECORDED if seed in seeds_of(e) for k in recorded_episodes(e)]


def episode_list(episodes) -> str:
    return " ".join(str(k) for k in episodes)


# The report rules: each table's evaluations; each figure's report command and what it is drawn from
# (the runs of a list of experiments, or a table).
TABLES = {"3": table3_evals, "4": table4_evals, "5": table5_evals}
FIGURES = {
    "fig5_single_reward": ("fig5", FIG5),
    "fig6_multi_reward": ("fig6", FIG6),
    "fig_success_rates": ("fig-success", "figures/table4.csv"),
    "fig_noise": ("fig-noise", "figures/table5.csv"),
}


def table_inputs(wildcards) -> list:
    return TABLES[wildcards.n]()


def figure_inputs(wildcards) -> list:
    source = FIGURES[wildcards.figure][1]
    return [source] if isinstance(source, str) else run_models(source)


def figure_command(wildcards) -> str:
    return FIGURES[wildcards.figure][0]



# The screens (config screening; workflow/rules/screening.smk): each experiment resolved on the default
# its screen ran on (screening.default, or the config's own: on_current_default), its runs trained into
# data/screens/{dir}/, or, in reference mode, read from the committed data/reference/{dir}/. Every file
# of a screen's run lies in its run directory.
SCREENS = screens_of(config)
SCREENED = screened_config(config, "snakemake config") if SCREENS else config
SCREEN_DIRS = {screen.directory for screen in SCREENS.values()}
SCREEN_CONDITIONS = GREEDY_AND_EPSILONS  # a screen's run and its pair: greedy and at each eval_epsilons
SCREEN_NOISE = sorted({sigma_label(s) for screen in SCREENS.values() for s in screen.noise}, key=float)


def screen_experiment(name, screen):
    """An experiment of ``screen``, resolved on the default the screen ran on."""
    return resolve(config if screen.on_current_default else SCREENED, name, "snakemake config, screening")


def screen_of(directory):
    return next(s for s in SCREENS.values() if s.directory == directory)


def q_single_location(q_single, seed, screen) -> tuple:
    """Where a screen's policy-reuse run finds its Q_single: ``(directory, q_single, seed)`` in the screen on
    the same default that lists it, or else in its own, or (on the current default, a workflow experiment)
    ``(None, q_single, seed)``: the workflow's own run."""
    listing = [
        s for s in SCREENS.values() if q_single in s.seeds and s.on_current_default == screen.on_current_default
    ]
    if listing:
        return (listing[0].directory, q_single, seed)
    if screen.on_current_default and q_single in EXPERIMENTS:
        return (None, q_single, seed)
    return (screen.directory, q_single, seed)


def q_single_locations(screen) -> list:
    """The q_single_location of each policy-reuse run of a screen, each once."""
    locations = []
    for e, seeds in screen.seeds.items():
        experiment = screen_experiment(e, screen)
        if experiment.policy_reuse:
            locations += [q_single_location(experiment.q_single_source, k, screen) for k in seeds]
    return list(dict.fromkeys(locations))


def screen_members(screen) -> list:
    """(directory, experiment, seed) of each screen run a screen needs: its own, then the Q_single of each of
    its policy-reuse runs that a screen holds."""
    own = [(screen.directory, e, k) for e, seeds in screen.seeds.items() for k in seeds]
    return list(dict.fromkeys(own + [r for r in q_single_locations(screen) if r[0] is not None]))


def workflow_pairs(screen) -> list:
    """(Q_single, seed) of the workflow's pairs a screen's two-robot runs face (on the current default), whose
    evaluations the workflow makes (at noise_sigmas)."""
    pairs = [(q_single, k) for directory, q_single, k in q_single_locations(screen) if directory is None]
    for q_single, _ in pairs:
        if q_single != Q_SINGLE_SOURCE:
            raise ValueError(
                f"screen {screen.name} reuses {q_single}, whose pair the workflow does not evaluate (only "
                f"{Q_SINGLE_SOURCE}'s)"
            )
    unswept = sorted(set(screen.noise) - {float(s) for s in SIGMAS})
    if pairs and unswept:
        raise ValueError(
            f"screen {screen.name}: noise {unswept} is not among workflow.noise_sigmas {SIGMAS}, where the "
            "workflow evaluates the pair its runs face"
        )
    return pairs


def screen_run(directory, experiment, seed) -> str:
    """A screen's run directory: trained here, or the committed one."""
    root = "data/reference" if REFERENCE else "data/screens"
    return f"{root}/{directory}/{experiment}/seed{seed}"


def screen_files(directory, experiment, seed) -> list:
    """What a screen's run holds once evaluated: its final network's evaluations (and at the screen's
    noise), its best validated one's, the anatomy of its failures; a two-robot run where its robots push
    (cooperation); a one-robot run also its pair (Q_single on each of two robots), the pair's anatomy and
    itself alone on the heavy pallet."""
    screen = screen_of(directory)
    run = screen_run(directory, experiment, seed)
    files = condition_outputs(f"{run}/eval", SCREEN_CONDITIONS, ".json")
    files += [f"{run}/eval_noise{sigma_label(s)}.json" for s in screen.noise]
    files += [f"{run}/eval_best_noise0.json", f"{run}/anatomy_noise0.json"]
    if screen_experiment(experiment, screen).num_robots == 1:
        files += condition_outputs(f"{run}/{Q_SINGLE_EACH}", SCREEN_CONDITIONS, ".json")
        files += [f"{run}/anatomy_{Q_SINGLE_EACH}_noise0.json", f"{run}/single_on_heavy_noise0.json"]
    else:
        files.append(f"{run}/cooperation_noise0.json")
    return files


def workflow_pair_files(screen) -> list:
    """The workflow's evaluations of the pairs a screen faces, at the screen's conditions and noise."""
    conditions = [*SCREEN_CONDITIONS, *((s, None) for s in screen.noise)]
    return [q_single_eval_json(Q_SINGLE_EACH, k, *c) for _, k in workflow_pairs(screen) for c in conditions]


def screen_table_inputs(wildcards) -> list:
    """Every file of a screen's runs and of the workflow's pairs it faces; in reference mode those
    committed (a screen's table is rebuilt from what is there, a missing one reads '-')."""
    screen = SCREENS[wildcards.screen]
    files = [f for member in screen_members(screen) for f in screen_files(*member)]
    files += workflow_pair_files(screen)
    return [f for f in files if Path(f).exists()] if REFERENCE else files


def screen_table_runs(wildcards) -> str:
    """The report screen command's --runs (the screen's own runs; in reference mode those committed),
    --q-singles (their Q_single runs in a screen), --pairs (the workflow's pairs they face) and --noise."""
    screen = SCREENS[wildcards.screen]
    members = screen_members(screen)
    own = [screen_run(*m) for m in members if m[0] == screen.directory and m[1] in screen.seeds]
    q_singles = [screen_run(*m) for m in members if screen_run(*m) not in own]
    runs = [run for run in own if Path(run).is_dir()] if REFERENCE else own
    pairs = [f"{q}/seed{k}={q_single_eval_json(Q_SINGLE_EACH, k, 0)}" for q, k in workflow_pairs(screen)]
    arguments = ""
    for option, values in (("--runs", runs), ("--q-singles", q_singles), ("--pairs", pairs), ("--noise", screen.noise)):
        arguments += f" {option} {' '.join(map(str, values))}" if values else ""
    return arguments


def screen_experiment_of(wildcards):
    return screen_experiment(wildcards.experiment, screen_of(wildcards.directory))


def screen_train_inputs(wildcards) -> dict:
    """A policy-reuse run starts from the same seed's run of its Q_single (q_single_location)."""
    e = screen_experiment_of(wildcards)
    if not e.policy_reuse:
        return {}
    directory, q_single, seed = q_single_location(e.q_single_source, wildcards.seed, screen_of(wildcards.directory))
    run = run_dir(q_single, seed) if directory is None else screen_run(directory, q_single, seed)
    return {"q_single": f"{run}/model.pt"}


def screen_reuse_argument(wildcards) -> str:
    inputs = screen_train_inputs(wildcards)
    return f"--reuse-from {Path(inputs['q_single']).parent}" if inputs else ""


def screen_default_argument(wildcards) -> str:
    """`--screened` where the screen ran on screening.default."""
    return "" if screen_of(wildcards.directory).on_current_default else "--screened"


def screen_out_dir(wildcards) -> str:
    return screen_run(wildcards.directory, wildcards.experiment, wildcards.seed)


def screen_train_mem_mb(wildcards) -> int:
    return memory_mb(screen_experiment_of(wildcards))


def screen_train_runtime(wildcards) -> int:
    return runtime_minutes(screen_experiment_of(wildcards))


def screen_experiments(robots) -> list:
    """The experiments of every screen's runs with this many robots (a rule's wildcard constraint)."""
    names = {
        m[1]
        for screen in SCREENS.values()
        for m in screen_members(screen)
        if screen_experiment(m[1], screen_of(m[0])).num_robots == robots
    }
    return sorted(names)


def screen_best_model(wildcards) -> str:
    """The best validated network of a screen's run (written beside model.pt by the same training)."""
    return f"{screen_out_dir(wildcards)}/model_best.pt"


# Three and four robots (config many_robots; workflow/rules/many_robots.smk): for each N the pallet built
# for N robots, probed by teams of N - 1 and driven from the test starts by teams of N - 1 and N of each
# seed's Q_single (the premise and the untrained team), into data/many_robots/.
MANY_ROBOTS = config.get("many_robots", {}).get("robots", [])
TEAM_CONDITIONS = GREEDY_AND_EPSILONS


def team_dir(robots, pallet_for) -> str:
    """Where the evaluations of a Q_single team of `robots` on the pallet built for `pallet_for` go."""
    return f"data/many_robots/q_single_team/{robots}robots_pallet_for{pallet_for}"


def many_robots_file(path) -> str:
    """A file of the target many_robots (``data/many_robots/...``): in reference mode the committed copy
    where there is one (``REFERENCE_DIR/many_robots/...``), else the one its job makes."""
    committed = str(path).replace("data/many_robots", f"{REFERENCE_DIR}/many_robots", 1)
    return committed if REFERENCE and Path(committed).exists() else str(path)


def team_files(robots, pallet_for, seed, conditions) -> list:
    """The evaluations of a seed's Q_single team of `robots` on the pallet built for `pallet_for`."""
    stem = f"{team_dir(robots, pallet_for)}/seed{seed}"
    return [many_robots_file(f) for f in condition_outputs(stem, conditions, ".json")]


def team_pallet(wildcards) -> float:
    """The label (scene.pallet.PALLETS) of the pallet built for `pallet_for` robots."""
    return pallet_for(int(wildcards.pallet_for))


# The trained runs of three and four robots (config many_robots.experiments): experiment -> its seeds.
TEAM_RUNS = config.get("many_robots", {}).get("experiments", {})
TEAM_EXPERIMENTS = {name: resolve(config, name, "snakemake config, many_robots") for name in TEAM_RUNS}


def team_run_dir(experiment, seed) -> str:
    """A run of three or four robots: trained here, or the committed one (source=reference)."""
    root = f"{REFERENCE_DIR}/many_robots/runs" if REFERENCE else "data/many_robots/runs"
    return f"{root}/{experiment}/seed{seed}"


def team_seeds(experiment) -> list:
    """The seeds of a run of three or four robots: all configured ones when training, those committed in
    reference mode (a paper-scale run is long)."""
    configured = TEAM_RUNS[experiment]
    if not REFERENCE:
        return configured
    return [s for s in configured if Path(team_run_dir(experiment, s), "model.pt").exists()]


def team_model(wildcards) -> str:
    return f"{team_run_dir(wildcards.experiment, wildcards.seed)}/model.pt"


def team_eval_stem(experiment, seed) -> str:
    """The evaluations of a run of three or four robots, beside its model (committed with the run, as a
    screen's: reference mode evaluates nothing)."""
    return f"{team_run_dir(experiment, seed)}/eval"


def many_robots_figure_inputs() -> list:
    """The greedy evaluations that the figure of success against N draws: one robot's Q_single (Table 3),
    Table 4's two robots (the pair, the paper's method, IQL, the remedies), each N's team of Q_singles
    and every run of config many_robots."""
    q_single_seeds = seeds_of(Q_SINGLE_SOURCE)
    files = [eval_json(Q_SINGLE_SOURCE, k, 0) for k in q_single_seeds]
    files += [q_single_eval_json(Q_SINGLE_EACH, k, 0) for k in q_single_seeds]
    iql = [e for e in TABLE4_PAPER if EXPERIMENTS[e].learner == "iql"]
    for experiment in [NOISE_EXPERIMENT, *REMEDIES, *iql]:
        files += [eval_json(experiment, k, 0) for k in seeds_of(experiment)]
    for n in MANY_ROBOTS:
        files += [f for k in q_single_seeds for f in team_files(n, n, k, [(0, None)])]
    for experiment in TEAM_RUNS:
        files += [f"{team_eval_stem(experiment, k)}_noise0.json" for k in team_seeds(experiment)]
    return files


def many_robots_outputs() -> list:
    """Every file of the target many_robots: each N's probes by N - 1 robots, the evaluations of the
    teams of N - 1 and of N Q_singles of every seed on N's pallet, and of every trained run (its final
    network greedy and at each eval_epsilons, its best validated one greedy)."""
    files = [many_robots_file(f"data/many_robots/probes_{n - 1}robots_pallet_for{n}.json") for n in MANY_ROBOTS]
    for n in MANY_ROBOTS:
        for robots in (n - 1, n):
            for seed in seeds_of(Q_SINGLE_SOURCE):
                files += team_files(robots, n, seed, TEAM_CONDITIONS)
    for experiment in TEAM_RUNS:
        for seed in team_seeds(experiment):
            stem = team_eval_stem(experiment, seed)
            files += [*condition_outputs(stem, TEAM_CONDITIONS, ".json"), f"{stem}_best_noise0.json"]
    recorded = config["many_robots"].get("record") if MANY_ROBOTS else None
    if recorded is not None and recorded not in TEAM_RUNS:
        raise ValueError(f"config many_robots.record: {recorded!r} is not among many_robots.experiments")
    if recorded is not None and team_seeds(recorded):  # its first seed's test episodes
        seed = team_seeds(recorded)[0]
        files += [f"data/recordings/many_robots/{recorded}_seed{seed}_ep{k}.rrd" for k in RECORD_EPISODES]
    return [*files, "figures/many_robots.png"]
