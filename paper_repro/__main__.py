"""Command line of paper_repro.

python -m paper_repro train --config config/paper.yaml --experiment single_region --seed 0 --out DIR
python -m paper_repro evaluate --run DIR --episodes 200 --noise SIGMA --out FILE.json
python -m paper_repro evaluate --run DIR --condition 0 A.json --condition 1 B.json --condition 0:0.05 C.json
python -m paper_repro record --run DIR --episodes 0 1 --out-dir DIR
python -m paper_repro report table3|...|fig7|markdown INPUTS --out STEM
python -m paper_repro report docs [--check]
python -m paper_repro report screen --runs RUN... [--q-singles RUN...] [--pairs EXPERIMENT/seedK=FILE...]
    [--noise SIGMA...] --out FILE.md
python -m paper_repro plot-run DIR
python -m paper_repro bench sim|learn|all [--json]
python -m paper_repro crosscheck --experiment single_region --seed 0 --out DIR
python -m paper_repro probe-pallet [--robots K] [--pallet-mass M] [--json]
python -m paper_repro store RUN_DIR DEST_DIR [--evaluations data/eval] [--prior-from Q_SINGLE_RUN]
python -m paper_repro anatomy --run DIR --episodes 200 [--pair] --out FILE.json
python -m paper_repro stuck-q|prior-scale|pair-geometry|q-bias --run DIR --episodes 200 --out FILE.json
python -m paper_repro cooperation --run DIR --episodes 200 [--pair] --out FILE.json
python -m paper_repro team-cooperation --run DIR --episodes 200 [--robots N] --out FILE.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import yaml

DEFAULT_CONFIG = "config/extensions.yaml"  # the paper's experiments (config/paper.yaml) and ours


def _overrides(args: argparse.Namespace) -> dict:
    """The experiment keys the command line changes: --episodes, --max-steps, ... and --set KEY=VALUE."""
    overrides = {
        key: value
        for key, value in (
            ("episodes", args.episodes),
            ("max_steps", args.max_steps),
            ("iterations", args.iterations),
            ("num_envs", args.num_envs),
        )
        if value is not None
    }
    for item in args.set or []:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        overrides[key] = yaml.safe_load(value)
    return overrides


def _train(args: argparse.Namespace) -> int:
    from paper_repro.config import load_experiment
    from paper_repro.run.train import train

    experiment = load_experiment(args.config, args.experiment, _overrides(args), screened=args.screened)
    out = train(
        experiment, args.seed, args.out, device=args.device, quiet=args.quiet, nthread=args.threads,
        reuse_from=args.reuse_from, keep_checkpoint=args.keep_checkpoint,
    )  # fmt: skip
    print(f"{experiment.name} seed {args.seed}: {out}")
    return 0


def _condition(text: str) -> tuple[float, float | None]:
    """``SIGMA`` or ``SIGMA:EPSILON`` of ``evaluate --condition`` (no epsilon: the experiment's)."""
    noise, sep, epsilon = text.partition(":")
    values = []
    for what, value in (("noise sigma", noise), ("epsilon", epsilon))[: 2 if sep else 1]:
        try:
            number = float(value)
        except ValueError:
            raise ValueError(
                f"--condition {text!r}: the {what} {value!r} is not a number (SIGMA or SIGMA:EPSILON)"
            ) from None
        if not math.isfinite(number) or number < 0:
            raise ValueError(f"--condition {text!r}: the {what} must be a finite number >= 0, got {value}")
        values.append(number)
    return values[0], values[1] if sep else None


def _conditions(args: argparse.Namespace) -> tuple[list[tuple[float, float | None]], list[str | None]]:
    """The (noise, epsilon) conditions of ``evaluate`` and their output files: each ``--condition``, or
    the one of ``--noise``, ``--epsilon`` and ``--out``."""
    if not args.condition:
        return [(0.0 if args.noise is None else args.noise, args.epsilon)], [args.out]
    single = [
        flag
        for flag, value in (("--noise", args.noise), ("--epsilon", args.epsilon), ("--out", args.out))
        if value is not None
    ]
    if single:
        raise ValueError(
            f"--condition gives each evaluation's noise, epsilon and output: drop {', '.join(single)}"
        )
    outs = [out for _, out in args.condition]
    twice = sorted({out for out in outs if outs.count(out) > 1})
    if twice:
        raise ValueError(f"--condition: each OUT.json once, got {', '.join(twice)} more than once")
    return [_condition(text) for text, _ in args.condition], outs


def _evaluate(args: argparse.Namespace) -> int:
    from paper_repro.run.evaluate import evaluate_conditions

    conditions, outs = _conditions(args)
    summaries = evaluate_conditions(
        args.run, conditions, episodes=args.episodes, outs=outs, pallet_mass=args.pallet_mass,
        num_robots=args.robots, name=args.name, floor_friction=args.floor_friction, nthread=args.threads,
    )  # fmt: skip
    print(json.dumps(summaries if args.condition else summaries[0], indent=2))
    return 0


def _plot_run(args: argparse.Namespace) -> int:
    from paper_repro.report.curves import plot_run

    print(plot_run(args.run))
    return 0


def _record(args: argparse.Namespace) -> int:
    from paper_repro.run.record import record_run

    paths = record_run(
        args.run, args.episodes, args.out_dir, total=args.total, noise=args.noise, epsilon=args.epsilon,
        nthread=args.threads, pallet_mass=args.pallet_mass, num_robots=args.robots,
    )  # fmt: skip
    for path in paths:
        print(path)
    return 0


def _report(args: argparse.Namespace) -> int:
    if args.what == "docs":
        return _report_docs(args)
    if args.what == "screen":
        return _report_screen(args)
    from paper_repro.report import report

    if args.out is None:
        raise ValueError(f"report {args.what} needs --out")
    paths = report.build(
        args.what, args.inputs, args.out, runs=args.run, episodes=args.episodes, total=args.total,
        config=args.config, benchmarks=args.benchmarks, source=args.source, record_dir=args.record_dir,
        record_episodes=args.record, nthread=args.threads,
    )  # fmt: skip
    for path in paths:
        print(path)
    return 0


def _report_docs(args: argparse.Namespace) -> int:
    """``report docs [--check]``: every generated block of README.md and docs/ from data/reference."""
    from paper_repro.report.docs import update_docs

    problems = update_docs(args.root, check=args.check)
    for problem in problems:
        print(problem, file=sys.stderr)
    return 1 if problems else 0


def _report_screen(args: argparse.Namespace) -> int:
    """``report screen --runs RUN... [--q-singles RUN...] [--pairs Q_SINGLE/seedK=FILE...] [--noise
    SIGMA...] --out FILE.md``: a screen's table."""
    from paper_repro.report.docs import run_pairs, screen_block
    from paper_repro.run.train import atomic_write

    if args.out is None:
        raise ValueError("report screen needs --out")
    missing = [run for run in [*args.runs, *args.q_singles] if not Path(run).is_dir()]
    if missing:
        raise ValueError(f"report screen: no run directory {missing[0]}")
    pairs = run_pairs(Path(run) for run in args.q_singles)
    for pair in args.pairs:
        key, sep, greedy = pair.partition("=")
        if not sep or key.count("/") != 1 or not Path(greedy).is_file():
            raise ValueError(f"report screen: --pairs {pair!r} is not Q_SINGLE/seedK=EXISTING_FILE.json")
        pairs[tuple(key.split("/"))] = Path(greedy)
    text = (
        screen_block([Path(run) for run in args.runs], pairs, args.noise)
        if args.runs
        else "No run of this screen is there yet (in reference mode: none is committed)."
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    atomic_write(Path(args.out), lambda tmp: tmp.write_text(text + "\n"))
    print(args.out)
    return 0


def _crosscheck(args: argparse.Namespace) -> int:
    from paper_repro.config import load_experiment
    from paper_repro.run.crosscheck import crosscheck

    experiment = load_experiment(args.config, args.experiment, _overrides(args))
    summary = crosscheck(experiment, args.seed, args.out, eval_episodes=args.eval_episodes)
    print(json.dumps(summary, indent=2))
    return 0


def _bench(args: argparse.Namespace) -> int:
    result: dict = {}
    text: list[str] = []
    if args.what in ("sim", "all"):
        from paper_repro.bench.sim import bench_sim, format_sim

        result["sim"] = bench_sim(num_envs=args.num_envs, nthread=args.threads)
        text.append(format_sim(result["sim"]))
    if args.what in ("learn", "all"):
        from paper_repro.bench.learn import bench_learn, format_report

        result["learn"] = bench_learn(device=args.device, threads=args.torch_threads)
        text.append(format_report(result["learn"]))
    if args.json:
        # A single benchmark prints its own object; `all` nests them under their names.
        print(json.dumps(result[args.what] if args.what != "all" else result, indent=2))
    else:
        print("\n\n".join(text))
    return 0


def _probe_pallet(args: argparse.Namespace) -> int:
    from paper_repro.config import load_experiment
    from paper_repro.probes import probe_report

    experiment = load_experiment(args.config, args.experiment)
    pallet_mass = experiment.pallet_mass if args.pallet_mass is None else args.pallet_mass
    floor_friction = experiment.floor_friction if args.floor_friction is None else args.floor_friction
    rows = probe_report(
        experiment.control_period, pallet_mass, floor_friction=floor_friction, num_robots=args.robots
    )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    team = "one robot" if args.robots == 1 else f"{args.robots} robots"
    print(
        f"{team}, pallet {pallet_mass} (paper kg), control period {experiment.control_period} s, "
        f"floor friction {floor_friction}:"
    )
    print(f"{'probe':<80} {'max m':>7} {'net m':>7}")
    for row in rows:
        print(f"{row['probe']:<80} {row['max_m']:7.3f} {row['net_m']:7.3f}")
    return 0


def _analyze(args: argparse.Namespace) -> int:
    """``anatomy``, ``stuck-q``, ``prior-scale``, ``pair-geometry``, ``cooperation``, ``team-cooperation``,
    ``q-bias``: the analysis of ``--run`` into ``--out``; prints the result without its per-episode rows."""
    from paper_repro.analysis import write_json
    from paper_repro.analysis.anatomy import anatomy
    from paper_repro.analysis.cooperation import cooperation, team_cooperation
    from paper_repro.analysis.pair_geometry import pair_geometry
    from paper_repro.analysis.prior_scale import prior_scale
    from paper_repro.analysis.q_bias import q_bias
    from paper_repro.analysis.stuck_q import stuck_q

    if Path(args.out).is_dir():
        raise ValueError(f"--out {args.out} is a directory: give the JSON file to write")
    analyses = {
        "anatomy": anatomy,
        "stuck-q": stuck_q,
        "prior-scale": prior_scale,
        "pair-geometry": pair_geometry,
        "cooperation": cooperation,
        "team-cooperation": team_cooperation,
        "q-bias": q_bias,
    }
    options = {"pair": args.pair} if args.command in ("anatomy", "cooperation") else {}
    if args.command == "team-cooperation":
        options = {"robots": args.robots}
    result = analyses[args.command](args.run, args.episodes, nthread=args.threads, **options)
    write_json(args.out, result)
    print(
        json.dumps({key: value for key, value in result.items() if key not in ("episodes", "rows")}, indent=2)
    )
    return 0


def _positive_int(text: str) -> int:
    """An argument that counts something: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def _add_train(commands: argparse._SubParsersAction) -> None:
    train = commands.add_parser(
        "train", help="train one experiment with one seed (resumes from its checkpoint)"
    )
    train.add_argument(
        "--config", default=DEFAULT_CONFIG, help=f"config file (default: {DEFAULT_CONFIG}: every experiment)"
    )
    train.add_argument("--experiment", required=True, help="experiment name in the config")
    train.add_argument(
        "--screened", action="store_true",
        help="resolve the experiment on the default its screen ran on (the config's screening.default)",
    )  # fmt: skip
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--out", required=True, help="run directory")
    train.add_argument("--episodes", type=int, help="override M")
    train.add_argument("--max-steps", type=int, help="override T")
    train.add_argument("--iterations", type=int, help="override L")
    train.add_argument("--num-envs", type=int, help="override E")
    train.add_argument("--set", action="append", metavar="KEY=VALUE", help="override any experiment key")
    train.add_argument("--device", default="auto", help="auto (CUDA when available), cpu or cuda")
    _add_sim_threads(train)
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.add_argument(
        "--reuse-from", help="policy reuse (Algorithm 2): the single_region run whose Q_single to use"
    )
    train.add_argument(
        "--keep-checkpoint", action="store_true",
        help="keep checkpoint/ (the replay memory) once the run is finished (default: deleted)",
    )  # fmt: skip
    train.set_defaults(handler=_train)


def _add_sim_threads(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    """``--threads``: the simulator's threads (``BatchedTransport(nthread=...)``; the workflow passes the
    threads its rule declares)."""
    parser.add_argument(
        "--threads", type=int, default=None, help=f"{prefix}simulator threads (default: all cores)"
    )


def _add_evaluate(commands: argparse._SubParsersAction) -> None:
    evaluate = commands.add_parser(
        "evaluate", help="greedy evaluation on the fixed test starts (several conditions: one simulator)"
    )
    evaluate.add_argument("--run", required=True, help="run directory (or its model.pt)")
    evaluate.add_argument("--episodes", type=int, default=200)
    evaluate.add_argument("--noise", type=float, default=None, help="eq. 8 sigma on v and w (default: 0)")
    evaluate.add_argument(
        "--epsilon", type=float, default=None, help="default: the experiment's eval_epsilon"
    )
    evaluate.add_argument(
        "--pallet-mass",
        type=float,
        help="the pallet (paper kg: 0.1, 0.3; 0.6, 1.0 for 3, 4 robots) instead of the run's",
    )
    evaluate.add_argument(
        "--floor-friction", help="the pallet's floor friction (axes or isotropic) instead of the run's"
    )
    evaluate.add_argument(
        "--robots", type=int, help="2-4 for a one-robot run: its Q_single on each robot, on its own frames"
    )
    evaluate.add_argument("--name", help="the evaluation's name in the tables (default: the experiment)")
    evaluate.add_argument("--out", help="summary JSON (a per-episode CSV is written beside it)")
    evaluate.add_argument(
        "--condition", nargs=2, action="append", metavar=("SIGMA[:EPSILON]", "OUT.json"),
        help="instead of --noise, --epsilon and --out, repeatable: one evaluation with eq. 8 sigma SIGMA "
        "(and EPSILON, default: the experiment's eval_epsilon) into OUT.json; all of them are played on one "
        "simulator, each file as the one-condition evaluation writes it",
    )  # fmt: skip
    _add_sim_threads(evaluate)
    evaluate.set_defaults(handler=_evaluate)


def _add_plot_run(commands: argparse._SubParsersAction) -> None:
    plot = commands.add_parser("plot-run", help="learning curves of a run into DIR/curves.png")
    plot.add_argument("run", help="run directory")
    plot.set_defaults(handler=_plot_run)


def _add_record(commands: argparse._SubParsersAction) -> None:
    record = commands.add_parser("record", help="rerun recordings (.rrd) of evaluation episodes")
    record.add_argument("--run", required=True, help="run directory (or its model.pt)")
    record.add_argument(
        "--episodes", type=int, nargs="+", required=True, metavar="K",
        help="episode indices k of the evaluation (rows of its per-episode CSV)",
    )  # fmt: skip
    record.add_argument("--out-dir", required=True, help="directory of {experiment}_seed{seed}_ep{k}.rrd")
    record.add_argument(
        "--total", type=int, default=200, help="episodes of the evaluation (evaluate --episodes)"
    )
    record.add_argument("--noise", type=float, default=0.0, help="eq. 8 sigma on v and w (evaluate --noise)")
    record.add_argument("--epsilon", type=float, default=None, help="default: the experiment's eval_epsilon")
    record.add_argument("--robots", type=int, help="2-4 for a one-robot run: its Q_single on each robot")
    record.add_argument("--pallet-mass", type=float, help="the pallet (paper kg) instead of the run's")
    _add_sim_threads(record)
    record.set_defaults(handler=_record)


def _add_report(commands: argparse._SubParsersAction) -> None:
    report = commands.add_parser("report", help="tables, figures and REPORT.md from runs and evaluations")
    reports = [
        "table3",
        "table4",
        "table5",
        "fig5",
        "fig6",
        "fig-success",
        "fig-noise",
        "fig-many-robots",
        "fig7",
        "markdown",
        "docs",
        "screen",
    ]
    report.add_argument("what", choices=reports)
    report.add_argument(
        "inputs", nargs="*", help="evaluation JSONs, episodes.csv files, tables or report parts"
    )
    report.add_argument("--out", help="output stem (tables, figures) or REPORT.md path (all but docs)")
    report.add_argument(
        "--check", action="store_true", help="docs: write nothing, exit 1 naming each stale block"
    )
    report.add_argument(
        "--root", default=".", help="docs: the repository whose README.md and docs/ are rebuilt"
    )
    report.add_argument("--runs", nargs="*", default=[], help="screen: the screen's run directories")
    report.add_argument(
        "--q-singles",
        nargs="+",
        default=[],
        help="screen: the Q_single runs whose pairs its two-robot runs face",
    )
    report.add_argument(
        "--pairs",
        nargs="+",
        default=[],
        help="screen: Q_SINGLE/seedK=FILE, the greedy evaluation of a pair its two-robot runs face",
    )
    report.add_argument(
        "--noise", nargs="+", type=float, default=[], help="screen: eq. 8 sigmas its runs were evaluated at"
    )
    report.add_argument(
        "--run", nargs="+", default=[], help="fig7: the runs whose evaluation episodes are drawn, a row each"
    )
    report.add_argument("--episodes", type=int, nargs="+", default=[0, 1, 2, 3], help="fig7: episode indices")
    report.add_argument("--total", type=int, default=200, help="fig7: episodes of the evaluation")
    report.add_argument("--record-dir", help="fig7: also rerun recordings (.rrd) here, same simulation")
    report.add_argument(
        "--record", type=int, nargs="+", metavar="K", help="fig7: episodes recorded (default: drawn)"
    )
    report.add_argument("--config", help="markdown, fig-many-robots: the config file of the workflow")
    report.add_argument("--benchmarks", default="benchmarks", help="markdown: Snakemake benchmark folder")
    report.add_argument(
        "--source", choices=["train", "reference"], default="train", help="markdown: where the runs came from"
    )
    _add_sim_threads(report, "fig7: ")
    report.set_defaults(handler=_report)


def _add_crosscheck(commands: argparse._SubParsersAction) -> None:
    check = commands.add_parser(
        "crosscheck", help="Stable-Baselines3's DQN with an experiment's settings, on the test starts"
    )
    check.add_argument("--config", default=DEFAULT_CONFIG, help=f"config file (default: {DEFAULT_CONFIG})")
    check.add_argument("--experiment", default="single_region", help="a one-robot experiment")
    check.add_argument("--seed", type=int, default=0)
    check.add_argument("--out", required=True, help="output directory (model.pt, episodes.csv, evaluation)")
    for flag, what in (("--episodes", "M"), ("--max-steps", "T"), ("--iterations", "L"), ("--num-envs", "E")):
        check.add_argument(flag, type=int, help=f"override {what}")
    check.add_argument("--set", action="append", metavar="KEY=VALUE", help="override any experiment key")
    check.add_argument("--eval-episodes", type=int, default=200, help="test starts to evaluate on")
    check.set_defaults(handler=_crosscheck)


def _add_bench(commands: argparse._SubParsersAction) -> None:
    bench = commands.add_parser("bench", help="speed benchmarks (ratios measured in one run)")
    bench.add_argument("what", choices=["sim", "learn", "all"])
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--num-envs", type=int, default=64, help="sim: parallel environments")
    bench.add_argument("--threads", type=int, default=2, help="sim: rollout threads")
    bench.add_argument("--device", default="cpu", help="learn: torch device (cpu or cuda)")
    bench.add_argument("--torch-threads", type=int, default=1, help="learn: torch threads (training uses 1)")
    bench.set_defaults(handler=_bench)


def _add_probe_pallet(commands: argparse._SubParsersAction) -> None:
    probe = commands.add_parser(
        "probe-pallet",
        help="how far one robot (or a team) moves a pallet: pushes, pivots, rams, walls, random search",
    )
    probe.add_argument(
        "--config", default=DEFAULT_CONFIG, help=f"config file (default: {DEFAULT_CONFIG}: every experiment)"
    )
    probe.add_argument(
        "--experiment",
        default="multi_region_reuse",
        help="its pallet and control period (default: the heavy one)",
    )
    probe.add_argument(
        "--robots", type=int, default=1, help="robots pushing together, 1-4 (default 1: the paper's premise)"
    )
    probe.add_argument("--pallet-mass", type=float, help="the pallet (paper kg: 0.1, 0.3, 0.6, 1.0) instead")
    probe.add_argument("--floor-friction", help="the floor friction (axes or isotropic) instead")
    probe.add_argument("--json", action="store_true", help="print the rows as JSON")
    probe.set_defaults(handler=_probe_pallet)


ANALYSES = {
    "anatomy": "why the greedy test episodes fail: robots still, at a wall, their travel, the pallet's move",
    "stuck-q": "a one-robot network's Q(s, .) where its robot ends still, beside what staying is worth",
    "prior-scale": "the n-step TD error of each residual prior P built on a one-robot run's Q_single",
    "pair-geometry": "where Q_single's two robots stand at the end of their failed heavy-pallet episodes",
    "cooperation": "where two robots push over every test episode: one face, adjacent, opposite, alone",
    "team-cooperation": "whether N robots push together: how long all of them are at one face of the pallet",
    "q-bias": "the n-step TD error of a joint network's greedy value on its own greedy test paths",
}


def _add_analyses(commands: argparse._SubParsersAction) -> None:
    """One subcommand per entry of :data:`ANALYSES` (``paper_repro.analysis``), all of the same options."""
    for name, what in ANALYSES.items():
        analysis = commands.add_parser(name, help=what, description=f"{what} (paper_repro.analysis)")
        analysis.add_argument("--run", required=True, help="run directory (or its model.pt, model_best.pt)")
        analysis.add_argument(
            "--episodes", type=_positive_int, default=200, help="fixed test starts played (default: 200)"
        )
        if name in ("anatomy", "cooperation"):
            analysis.add_argument(
                "--pair", action="store_true",
                help="a one-robot run's Q_single on each of two robots, the heavy pallet "
                "(evaluate --robots 2 --pallet-mass 0.3)",
            )  # fmt: skip
        if name == "team-cooperation":
            analysis.add_argument(
                "--robots", type=_positive_int,
                help="a one-robot run's Q_single on each of N robots, the pallet built for N "
                "(evaluate --robots N --pallet-mass pallet_for(N))",
            )  # fmt: skip
        analysis.add_argument("--out", required=True, help="the JSON file written")
        _add_sim_threads(analysis)
        analysis.set_defaults(handler=_analyze)


def _store(args: argparse.Namespace) -> int:
    from paper_repro.run.store import named_priors, store_run

    written = store_run(args.run, args.dest, args.evaluations, args.prior_from)
    print(f"{args.dest}: {'stored' if written else 'already holds it, unchanged'} ({args.run})")
    for name, reference in named_priors(args.dest).items():
        print(f"{args.dest}/{name}: its frozen Q_single read from {reference}")
    return 0


def _add_store(commands: argparse._SubParsersAction) -> None:
    store = commands.add_parser(
        "store", help="a finished run in data/reference's form (compressed tables, each network once)",
        description="Copy a finished run into the stored form of data/reference (paper_repro.run.store): "
        "per-episode CSVs xz-compressed (the same bytes each time), model.pt a symlink, no checkpoint.",
    )  # fmt: skip
    store.add_argument("run", help="the finished run directory (RUN_DIR)")
    store.add_argument("dest", help="the directory written (DEST_DIR); an existing one must hold the same")
    store.add_argument(
        "--evaluations", metavar="DIR",
        help="also the run's evaluations DIR/{experiment}/seed{seed}_*.json and .csv (the workflow's "
        "data/eval), as eval_*.json and eval_*.csv.xz",
    )  # fmt: skip
    store.add_argument(
        "--prior-from", metavar="Q_SINGLE_RUN",
        help="a residual Q_multi's frozen Q_single: its stored models name this run's model.pt instead of "
        "holding its weights (default: the run's reuse_from, where its weights are that one's)",
    )  # fmt: skip
    store.set_defaults(handler=_store)


SUBCOMMANDS = (
    _add_train,
    _add_evaluate,
    _add_plot_run,
    _add_record,
    _add_report,
    _add_crosscheck,
    _add_bench,
    _add_probe_pallet,
    _add_store,
    _add_analyses,
)


def build_parser() -> argparse.ArgumentParser:
    """The command line: one subcommand per entry of :data:`SUBCOMMANDS`."""
    parser = argparse.ArgumentParser(prog="python -m paper_repro", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    commands = parser.add_subparsers(dest="command", required=True)
    for add in SUBCOMMANDS:
        add(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except (ValueError, FileNotFoundError) as exc:  # bad input: one clear line, no traceback
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
