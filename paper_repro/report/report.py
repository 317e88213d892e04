"""``figures/REPORT.md``: every table and figure, our numbers beside the paper's, seeds, the wall time of
every workflow rule, package versions and the machine."""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from paper_repro.config import load_config, resolve
from paper_repro.report import figures, tables
from paper_repro.run.record import record, trace_episodes
from paper_repro.workflow_tables import tables_of

PACKAGES = (
    "mujoco",
    "dm-control",
    "torch",
    "numpy",
    "scipy",
    "pandas",
    "matplotlib",
    "rerun-sdk",
    "snakemake",
)
SINGLE_ON_HEAVY_LIMIT = 0.02  # success rate of one robot on the heavy pallet that the premise allows
CAPTIONS = {
    "table3": "Table 3: one robot, 0.1 kg pallet, no curriculum vs region growing",
    "table4": "Table 4: two robots, 0.3 kg pallet, success rate of each method",
    "table5": "Table 5: region growing + policy reuse (and Q_single on each robot) under eq. 8 action noise",
    "fig5_single_reward": "Figure 5: average reward per episode of one robot, and epsilon",
    "fig6_multi_reward": "Figure 6: average reward per episode of the multi-robot curriculum combinations",
    "fig7_sample_paths": "Figure 7: sample paths of region growing + policy reuse and the chosen remedy",
    "fig_success_rates": "Table 4 as bars, the paper's values marked",
    "fig_noise": "Table 5: success rate against the action-noise sigma",
}


def _benchmarks(root: Path) -> pd.DataFrame:
    """Wall time of every job from Snakemake's ``benchmark:`` files (``benchmarks/{rule}/{job}.tsv``)."""
    rows = []
    for path in sorted(root.rglob("*.tsv")):
        table = pd.read_csv(path, sep="\t")
        rows.append({"rule": path.parent.name, "job": path.stem, "seconds": float(table["s"].iloc[-1])})
    return pd.DataFrame(rows, columns=["rule", "job", "seconds"])


def _machine() -> str:
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    cpu = platform.processor() or platform.machine()
    return f"{platform.platform()}, {cpu}, {os.cpu_count()} cores, {memory:.0f} GiB"


def _training_times(runs: list[Path]) -> pd.DataFrame:
    """Each training run's wall time and its split, from the run's ``timing.json`` (data contract)."""
    rows = []
    for run in runs:
        timing = json.loads((run / "timing.json").read_text())
        total = timing["total"]
        rows.append(
            {
                "experiment": run.parent.name,
                "seed": run.name.removeprefix("seed"),
                "wall time, min": total / 60,
                "simulation %": 100 * timing["simulation"] / total,
                "gradient steps %": 100 * timing["updates"] / total,
                "other %": 100 * timing["other"] / total,
                "of which evaluations %": 100 * timing["evaluation"] / total,
            }
        )
    return pd.DataFrame(rows)


def _single_on_heavy(paths: list[Path]) -> list[str]:
    """The premise of Sec. 7.3 checked with a learned policy: each seed's single_region network driving
    one robot on the heavy pallet over the test starts (it has to fail: at most 2% of them)."""
    rows = []
    for path in paths:
        summary = tables.load_eval(path)
        rows.append({
            "seed": summary["seed"],
            "pallet (paper kg)": summary.get("pallet_mass"),
            "success rate": summary["success_rate"],
            "successes": f"{summary['successes']} / {summary['episodes']}",
            "pallet travel per episode, m": summary["mean_pallet_distance"],
            "at most 2%": "yes" if summary["success_rate"] <= SINGLE_ON_HEAVY_LIMIT else "**no**",
        })  # fmt: skip
    return [
        "## One robot, heavy pallet: the single_region network of each seed alone",
        "",
        'The premise of Sec. 7.3 ("a single robot ... cannot push a heavyweight pallet"), checked with a '
        "learned policy: each seed's Q_single drives one robot on the two-robot experiments' pallet from the "
        f"same test starts. It has to fail: success in at most {SINGLE_ON_HEAVY_LIMIT:.0%} of them.",
        "",
        pd.DataFrame(rows).sort_values("seed").to_markdown(index=False, floatfmt=".3f"),
        "",
    ]


def write_report(
    config_file: str | Path, benchmarks: str | Path, files: list[str | Path], out: str | Path, source: str
) -> Path:
    """Assemble the report from the workflow's tables (``.md``), figures (``.png``), recordings and the
    training runs' ``model.pt`` (their directories hold ``timing.json``)."""
    out = Path(out)
    config = load_config(config_file)
    workflow = config["workflow"]
    tables = [Path(f) for f in files if str(f).endswith(".md")]
    figures = [Path(f) for f in files if str(f).endswith(".png")]
    recordings = [Path(f) for f in files if str(f).endswith(".rrd")]
    alone = [Path(f) for f in files if str(f).endswith(".json")]
    runs_by_experiment = _runs_by_experiment([str(f) for f in files if str(f).endswith(".pt")])
    runs = [run for group in runs_by_experiment.values() for run in group]
    seed_list = "; ".join(
        f"{name} {', '.join(sorted(run.name.removeprefix('seed') for run in group))}"
        for name, group in runs_by_experiment.items()
    )
    lines = [
        "# Reproduction report: cooperative object transportation with curriculum-based DQN",
        "",
        f"Generated by `snakemake` from `{config_file}` (source: {source}); seeds per experiment: "
        f"{seed_list or 'none'}; {workflow['eval_episodes']} fixed test starts per evaluation. Each table "
        "gives our value per seed, the mean with its 95% bootstrap interval over seeds (none with one "
        "seed), the paper's value and whether it lies inside our interval.",
        "",
    ]
    for table in tables:
        lines += [f"## {CAPTIONS.get(table.stem, table.stem)}", "", table.read_text().strip(), ""]
    if alone:
        lines += _single_on_heavy(alone)
    for figure in figures:
        relative = os.path.relpath(figure, out.parent)
        lines += [f"## {CAPTIONS.get(figure.stem, figure.stem)}", "", f"![{figure.stem}]({relative})", ""]
    lines += ["## Recordings", "", "Open one with `rerun FILE.rrd` (rerun-sdk's viewer).", ""]
    lines += [f"- `{path}`" for path in recordings]
    if runs:
        lines += ["", "## Training runs: wall time and its split (from timing.json)", ""]
        lines += [
            "One simulator and torch thread per run; runs that shared the cores with others include the "
            "time they waited for one.",
            "",
            _training_times(runs).to_markdown(index=False, floatfmt=".1f"),
        ]
    timing = _benchmarks(Path(benchmarks))
    lines += ["", "## Wall time of every rule", ""]
    if timing.empty:
        lines.append("No benchmark files were found.")
    else:
        per_rule = timing.groupby("rule")["seconds"].agg(["count", "sum", "max"]).reset_index()
        per_rule.columns = ["rule", "jobs", "total s", "longest s"]
        lines += [per_rule.to_markdown(index=False, floatfmt=".1f"), ""]
        lines += [
            f"All jobs together: {timing['seconds'].sum() / 3600:.2f} h of wall time (summed over jobs).",
            "",
        ]
    versions = ", ".join(f"{name} {importlib.metadata.version(name)}" for name in PACKAGES)
    lines += [
        "## Software and machine",
        "",
        f"- Python {platform.python_version()}; {versions}",
        f"- {_machine()}",
        "",
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    return out


def _evals_by_evaluation(paths: list[str]) -> dict[str, list[Path]]:
    """Evaluation JSONs grouped by what they evaluated (their own contents say which)."""
    groups: dict[str, list[Path]] = {}
    for path in paths:
        groups.setdefault(tables.evaluation_of(tables.load_eval(path)), []).append(Path(path))
    return groups


def _evals_by_noise(paths: list[Path]) -> dict[float, list[Path]]:
    groups: dict[float, list[Path]] = {}
    for path in paths:
        groups.setdefault(float(tables.load_eval(path)["noise"]), []).append(path)
    return groups


def _runs_by_experiment(paths: list[str]) -> dict[str, list[Path]]:
    """Run directories ``{root}/{experiment}/seed{seed}/`` of the given files in them (``model.pt``,
    ``episodes.csv``), grouped by experiment (the data contract)."""
    groups: dict[str, list[Path]] = {}
    for path in map(Path, paths):
        groups.setdefault(path.parent.parent.name, []).append(path.parent)
    return groups


def _fig7(
    runs: Sequence[str],
    episodes: list[int],
    total: int,
    out: str | Path,
    record_dir: str | Path | None,
    record_episodes: list[int] | None,
    nthread: int | None = None,
) -> list[Path]:
    """Figure 7 from the episodes of each of ``runs``' evaluations (one row a run, the same test starts),
    and, into ``record_dir``, the recordings of ``record_episodes`` (default: ``episodes``) of every run
    from the same traces (``record_run``'s file names); ``nthread``: the simulator's threads (default: all
    cores)."""
    if not runs:
        raise ValueError("report fig7 needs --run")
    if record_dir is None and record_episodes is not None:
        raise ValueError("report fig7: --record needs --record-dir")
    recorded = [] if record_dir is None else list(episodes if record_episodes is None else record_episodes)
    wanted = list(dict.fromkeys([*episodes, *recorded]))
    traces = [
        dict(zip(wanted, trace_episodes(run, wanted, total=total, nthread=nthread), strict=True))
        for run in runs
    ]
    paths = list(figures.fig7_sample_paths([[trace[k] for k in episodes] for trace in traces], out))
    return paths + [
        record(trace[k], Path(record_dir, f"{trace[k].name}.rrd")) for trace in traces for k in recorded
    ]


MANY_ROBOT_METHODS = {  # fig-many-robots: the line of each kind of run
    "q_single": "Q_single on each robot (untrained as a team)",
    "residual": "residual on the frozen Q_singles, R over pairs (two robots: the remedy)",
    "residual_jump_start": "the same with jump-start reuse",
    "residual_low_epsilon": "the same exploring less (each stage from a lower epsilon)",
    "residual_jump_start_strong": "jump-start reuse, R pulled harder to the team's ranking (residual_l2)",
    "vdn": "VDN on the frozen Q_singles (R over robots)",
    "vdn_jump_start": "VDN on the frozen Q_singles (R over robots), jump-start reuse",
    "joint": "joint Q_multi, Algorithm 2 (the paper's method)",
    "iql": "IQL",
}
FEWER_UPDATES = ", fewer updates (M x L below Table 2's)"  # fig-many-robots: a run's line beside its kind's


def many_robots_points(inputs: list[str], config: str) -> pd.DataFrame:
    """The greedy evaluations among ``inputs`` (summary JSONs) as the points of ``fig-many-robots``: each
    with its kind of run (:data:`MANY_ROBOT_METHODS`, from its experiment in ``config``: a one-robot
    experiment on N robots is a team of its Q_single; a residual whose stages explore from below the
    defaults' epsilon_initial its own kind, as one with jump-start reuse whose L2 pull is stronger than
    the two-robot remedy's), whether it trains with fewer updates than Table 2's M x L
    (:data:`FEWER_UPDATES`: its own line of that kind), its method (the line's label), N, seed, success
    rate and test episodes."""
    loaded = load_config(config)
    table2 = resolve(loaded, "multi_dqn", config)  # Table 2's two-robot run: M episodes of L updates
    table2_updates = table2.episodes * table2.iterations
    remedy = resolve(loaded, tables_of(loaded).remedies[0], config)  # the two robots' chosen remedy
    rows = []
    for path in inputs:
        summary = json.loads(Path(path).read_text())
        if summary["noise"] != 0.0 or summary["epsilon"] != 0.0:
            continue
        e = resolve(loaded, summary["experiment"], config)
        if e.num_robots == 1:
            kind = "q_single"
        elif e.learner == "iql":
            kind = "iql"
        elif e.residual_prior == "none":
            kind = "joint"
        else:
            kind = "vdn" if e.residual_over == "robots" else "residual"
        if e.reuse_choice == "jump_start":
            kind += "_jump_start"
            if kind == "residual_jump_start" and e.residual_l2 > remedy.residual_l2:
                kind += "_strong"  # R held closer to the team's ranking than the remedy's pull holds it
        elif kind == "residual" and e.epsilon_initial < loaded["defaults"]["epsilon_initial"]:
            kind += "_low_epsilon"  # each stage explores from less than Algorithm 1's epsilon
        if kind not in MANY_ROBOT_METHODS:
            raise ValueError(
                f"fig-many-robots: {path}: no line for a run like {summary['experiment']} ({kind})"
            )
        fewer_updates = e.num_robots > 1 and e.episodes * e.iterations < table2_updates  # teams only
        rows.append({
            "kind": kind, "fewer_updates": fewer_updates,
            "method": MANY_ROBOT_METHODS[kind] + (FEWER_UPDATES if fewer_updates else ""),
            "num_robots": summary["num_robots"], "seed": summary["seed"],
            "success_rate": summary["success_rate"], "episodes": summary["episodes"],
        })  # fmt: skip
    if not rows:
        raise ValueError("fig-many-robots: no greedy evaluation among the inputs")
    order = {kind: k for k, kind in enumerate(MANY_ROBOT_METHODS)}
    return pd.DataFrame(rows).sort_values(
        ["kind", "fewer_updates", "num_robots"], key=lambda c: c.map(order) if c.name == "kind" else c
    )


def build(
    what: str,
    inputs: list[str],
    out: str | Path,
    runs: Sequence[str] = (),
    episodes: list[int] | None = None,
    total: int = 200,
    config: str | None = None,
    benchmarks: str | Path = "benchmarks",
    source: str = "train",
    record_dir: str | Path | None = None,
    record_episodes: list[int] | None = None,
    nthread: int | None = None,
) -> list[Path]:
    """One output of the workflow's report rules (``python -m paper_repro report WHAT``). ``fig7`` draws
    the same test episodes of each of ``runs``, one row a run; with ``record_dir`` it also writes the rerun
    recordings of ``record_episodes`` (default: the episodes drawn) there, traced in the same simulation,
    on ``nthread`` simulator threads (default: all cores)."""
    if what in ("table3", "table4"):
        build_table = tables.table3 if what == "table3" else tables.table4
        return list(tables.write_table(build_table(_evals_by_evaluation(inputs)), out))
    if what == "table5":
        by_evaluation = _evals_by_evaluation(inputs)
        evals = {name: _evals_by_noise(paths) for name, paths in by_evaluation.items()}
        return list(tables.write_table(tables.table5(evals), out))
    if what in ("fig5", "fig6"):
        plot = figures.fig5_single_reward if what == "fig5" else figures.fig6_multi_reward
        return list(plot(_runs_by_experiment(inputs), out))
    if what in ("fig-success", "fig-noise"):
        plot = figures.fig_success_rates if what == "fig-success" else figures.fig_noise
        return list(plot(pd.read_csv(inputs[0]), out))
    if what == "fig-many-robots":
        if config is None:
            raise ValueError("report fig-many-robots needs --config")
        return list(figures.fig_many_robots(many_robots_points(inputs, config), out))
    if what == "fig7":
        return _fig7(runs, episodes or [0, 1, 2, 3], total, out, record_dir, record_episodes, nthread)
    if what == "markdown":
        if config is None:
            raise ValueError("report markdown needs --config")
        return [write_report(config, benchmarks, inputs, out, source)]
    raise ValueError(f"unknown report {what!r}")
