"""The generated blocks of README.md and docs/: every table of results they quote, rebuilt from the committed
runs in data/reference (``python -m paper_repro report docs``; ``--check`` only compares).

A block is ``<!-- generated: NAME -->``, its content, ``<!-- end: NAME -->``, anywhere in README.md or a
page under docs/; :data:`BLOCKS` names the builder of each. What each table holds is the workflow config's
``workflow.tables`` (:mod:`paper_repro.workflow_tables`) for today's default, and the archive's own
``tables.yaml`` for an earlier one. A three-decimal number (a success rate) in a page's prose must be one
of that page's generated blocks: :func:`unsourced_numbers`.
"""

from __future__ import annotations

import ast
import inspect
import json
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import pandas as pd
import yaml

from paper_repro.analysis.cooperation import RELATIONS
from paper_repro.config import Experiment, load_config, resolve
from paper_repro.learn.settings import LearnerSettings, TrainingSettings
from paper_repro.report import paper_values as pv
from paper_repro.report import tables
from paper_repro.report.stats import mean_ci
from paper_repro.run.files import run_file
from paper_repro.scene.pallet import PALLETS, pallet_for
from paper_repro.workflow_tables import Q_SINGLE_EACH, Screen, Tables, screens_of, tables_of

BLOCK = re.compile(r"<!-- generated: (?P<name>[\w-]+) -->\n(?P<body>.*?)\n?<!-- end: (?P=name) -->", re.S)
RESULT_NUMBER = re.compile(r"(?<![\d.])\d\.\d{3}(?!\d)")  # 0.727: how the tables print a success rate
SIGMAS = ("0", "0.5", "1", "2", "3", "4", "5")  # Table 5's eq. 8 noise levels, as the file names write them
AS_WRITTEN = "_paper_as_written"  # the suffix of an experiment with eq. 4 and Table 2 exactly as written
ARCHIVE = "archive/eq5_state_axes_floor"  # the earlier default: eq. 5's state, per-axis floor, 64 x 64


@dataclass(frozen=True)
class Source:
    """Where a configuration's committed runs are, and what its tables hold."""

    reference: Path
    tables: Tables

    def seeds(self, experiment: str) -> list[int]:
        """The seeds of an experiment with a committed greedy test evaluation."""
        runs = (self.reference / experiment).glob("seed*/eval_noise0.json")
        return sorted(int(p.parent.name.removeprefix("seed")) for p in runs)

    def run_evals(self, experiment: str, policy: str) -> list[Path]:
        """An experiment's committed evaluations (one per seed) under one evaluation policy."""
        return [
            self.reference / experiment / f"seed{s}" / f"eval_{policy}.json" for s in self.seeds(experiment)
        ]

    def pair_evals(self, policy: str) -> list[Path]:
        """Q_single on each robot (the seeds of its single_region run), one evaluation policy."""
        return [
            self.reference / Q_SINGLE_EACH / f"seed{s}_{policy}.json" for s in self.seeds("single_region")
        ]


def today(root: Path) -> Source:
    """Today's default: data/reference, config/extensions.yaml's tables."""
    return Source(root / "data" / "reference", tables_of(load_config(root / "config" / "extensions.yaml")))


def archive(root: Path) -> Source:
    """The earlier default (eq. 5's state, the per-axis floor): its runs' summaries and its tables.yaml."""
    reference = root / "data" / "reference" / ARCHIVE
    config = yaml.safe_load((reference / "tables.yaml").read_text())
    return Source(reference, tables_of(config))


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def _greedy_and_eps(source: Source, experiments: Iterable[str]) -> dict[str, list[Path]]:
    """The greedy and epsilon-0.05 evaluations of each experiment with a committed run."""
    return {
        e: source.run_evals(e, "noise0") + source.run_evals(e, "noise0_eps0.05")
        for e in experiments
        if source.seeds(e)
    }


def table3_block(source: Source) -> str:
    """figures/table3.md as the workflow writes it in reference mode (greedy and epsilon 0.05)."""
    return tables.markdown(tables.table3(_greedy_and_eps(source, source.tables.table3_rows))).strip()


def table4_block(source: Source) -> str:
    """figures/table4.md as the workflow writes it in reference mode (greedy and epsilon 0.05)."""
    evals = _greedy_and_eps(source, source.tables.table4_rows)
    evals[Q_SINGLE_EACH] = source.pair_evals("noise0") + source.pair_evals("noise0_eps0.05")
    return tables.markdown(tables.table4(evals)).strip()


def table5_block(source: Source) -> str:
    """figures/table5.md as the workflow writes it (greedy, each sigma of eq. 8)."""
    evals = {
        e: {float(sigma): source.run_evals(e, f"noise{sigma}") for sigma in SIGMAS}
        for e in source.tables.table5_rows
    }
    evals[Q_SINGLE_EACH] = {float(sigma): source.pair_evals(f"noise{sigma}") for sigma in SIGMAS}
    return tables.markdown(tables.table5(evals)).strip()


def best_validation(run: Path) -> tuple[float, int]:
    """A run's best whole-arena validation success (evals.csv) and its episode, the latest among equals:
    the network model_best.pt holds."""
    evals = pd.read_csv(run / "evals.csv")
    top = evals["whole_success"].max()
    return float(top), int(evals.loc[evals["whole_success"] == top, "episode"].max())


def final_vs_best_block(source: Source, experiments: Iterable[str]) -> str:
    """Per run: the final network (model.pt) and the best validated one (model_best.pt) on the test starts."""
    lines = [
        "| experiment | seed | final network, greedy | final, epsilon 0.05 | best validation (episode) "
        "| best validated network, greedy | median action gap, final |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in experiments:
        for s in source.seeds(e):
            run = source.reference / e / f"seed{s}"
            final, eps = _json(run / "eval_noise0.json"), _json(run / "eval_noise0_eps0.05.json")
            best = _json(run / "eval_best_noise0.json")
            top, episode = best_validation(run)
            gap = final["q_statistics"]["action_gap_median"]
            lines.append(
                f"| {e} | {s} | {final['success_rate']:.3f} | {eps['success_rate']:.3f} "
                f"| {top:.2f} ({episode}) | {best['success_rate']:.3f} | {gap:.4f} |"
            )
    return "\n".join(lines)


def wall_time_block(source: Source, experiments: Iterable[str]) -> str:
    """Per run: wall time and its split (timing.json)."""
    lines = [
        "| experiment | seed | wall time, s | simulation | gradient steps | validation | other |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in experiments:
        for s in source.seeds(e):
            t = _json(source.reference / e / f"seed{s}" / "timing.json")
            total = t["total"]
            other = total - t["simulation"] - t["updates"] - t["evaluation"]
            shares = [100 * v / total for v in (t["simulation"], t["updates"], t["evaluation"], other)]
            lines.append(f"| {e} | {s} | {total:.0f} | " + " | ".join(f"{v:.1f}%" for v in shares) + " |")
    return "\n".join(lines)


def workflow_run_block(run: Path) -> str:
    """A workflow run's record: its spans between interruptions (sessions.log: each `start` to the next
    `end` or `killed`, a last `start` without one in progress; the other lines, such as `unlock` or
    `renice`, are notes), each rule's time from its benchmark files, the peak disk use (disk.log)."""
    lines = ["| span | cores | wall time, min | how it ended |", "| --- | --- | --- | --- |"]
    total, start, cores = 0.0, None, ""
    for line in (run / "sessions.log").read_text().splitlines():
        stamp, what = line.split(" ", 1)
        t = datetime.fromisoformat(stamp)
        if what.startswith("start"):
            start, cores = t, re.search(r"(?:cores=|--cores )(\d+)", what).group(1)
            continue
        if not what.startswith(("end", "killed")):
            continue
        seconds = (t - start).total_seconds()
        total += seconds
        until = f"{t:%H:%M:%S}" if t.date() == start.date() else f"{t:%Y-%m-%d %H:%M:%S}"
        lines.append(f"| {start:%Y-%m-%d %H:%M:%S} - {until} | {cores} | {seconds / 60:.1f} | {what} |")
        start = None
    if start is not None:  # a run whose record was committed while it went on
        lines.append(f"| {start:%Y-%m-%d %H:%M:%S} - | {cores} | | in progress |")
    lines += ["", f"Sum of the spans: {total:.0f} s = {total / 3600:.2f} h.", ""]
    lines += ["| rule | jobs | wall time, s (sum) | min - max | CPU time, s (sum) |"]
    lines += ["| --- | --- | --- | --- | --- |"]
    groups: dict[str, list[tuple[float, float]]] = {}
    for tsv in sorted((run / "benchmarks").glob("*/*.tsv")):
        rule = {"report": "tables and figures"}.get(tsv.parent.name, tsv.parent.name)
        if rule in ("train", "evaluate"):  # split by robots: multi_* and q_single_each have two
            two = tsv.stem.startswith(("multi_", Q_SINGLE_EACH))
            rule = f"{rule}, {'two robots' if two else 'one robot'}"
        header, *rows = (line.split("\t") for line in tsv.read_text().splitlines())
        measured = dict(zip(header, rows[-1], strict=True))
        groups.setdefault(rule, []).append((float(measured["s"]), float(measured["cpu_time"])))
    for rule, times in sorted(groups.items()):
        wall = [w for w, _ in times]
        lines.append(
            f"| {rule} | {len(times)} | {sum(wall):.0f} | {min(wall):.0f} - {max(wall):.0f} "
            f"| {sum(c for _, c in times):.0f} |"
        )
    jobs = [time for times in groups.values() for time in times]
    lines.append(f"| all | {len(jobs)} | {sum(w for w, _ in jobs):.0f} | | {sum(c for _, c in jobs):.0f} |")
    samples = [line.split() for line in (run / "disk.log").read_text().splitlines()]
    stamp, peak = max(samples, key=lambda s: int(s[1]))
    lines += ["", f"Peak disk use of the outputs: {int(peak) / 1e9:.2f} GB ({stamp})."]
    return "\n".join(lines)


def _run_cells(run: Path, noise: Sequence[float] = ()) -> list[str]:
    """A screening run's final network greedy, at epsilon 0.05 and under each sigma of ``noise``, its best
    validated network greedy, its validations (episodes 400, 800, ...) and its wall time."""
    greedy = run / "eval_noise0.json"
    rates = [_rate(path) for path in [greedy, *_protocol_files(greedy, noise)]]
    best = _rate(run / "eval_best_noise0.json")
    evals = pd.read_csv(run / "evals.csv")["whole_success"]
    total = _json(run / "timing.json")["total"]
    validation = " ".join(f"{v:.2f}" for v in evals)
    return [*rates, best, validation, f"{total:.0f}"]


def _pair_cells(greedy: Path, noise: Sequence[float] = ()) -> list[str]:
    """The untrained pair's greedy, epsilon-0.05 and each sigma's test results (beside ``greedy``)."""
    return [_rate(path) for path in [greedy, *_protocol_files(greedy, noise)]] + ["n/a"] * 3


def _screen_runs(directory: Path) -> list[Path]:
    """The trained runs of a committed screen (``{experiment}/seed{k}/`` with a greedy test evaluation)."""
    return sorted(path.parent for path in directory.glob("*/seed*/eval_noise0.json"))


def _episode_successes(summary: Path) -> pd.Series:
    """Which test starts an evaluation solved (its per-episode table beside the summary)."""
    table = run_file(summary.parent, summary.with_suffix(".csv").name)
    return pd.read_csv(table)["success"].astype(bool)


def two_robot_columns(noise: Sequence[float] = ()) -> str:
    """The columns of a screen's two-robot runs; with ``noise``, each sigma's test result and the starts
    won and lost against the pair in every protocol."""
    under = [f"final, sigma {sigma:g}" for sigma in noise]
    protocols = ["greedy"] + (["epsilon 0.05", *(f"sigma {sigma:g}" for sigma in noise)] if noise else [])
    return " | ".join(
        ["experiment", "seed", "final network, greedy", "final, epsilon 0.05", *under]
        + ["best validated network, greedy", "validation (episodes 400, 800, ...)", "wall time, s"]
        + [f"won / lost against the pair, {protocol}" for protocol in protocols]
    )


def _protocol_files(greedy: Path, noise: Sequence[float]) -> list[Path]:
    """The evaluations beside a greedy one (``..._noise0.json``): epsilon 0.05, then each sigma's."""
    stem = greedy.name.removesuffix("noise0.json")
    return [greedy.with_name(f"{stem}noise0_eps0.05.json")] + [
        greedy.with_name(f"{stem}noise{sigma:g}.json") for sigma in noise
    ]


def _won_lost(ours: Path, theirs: Path) -> str:
    """The test starts solved by ``ours`` and not ``theirs``, and the other way round."""
    if not (ours.exists() and theirs.exists()):
        return "-"
    mine, other = _episode_successes(ours), _episode_successes(theirs)
    if len(mine) != len(other):
        raise ValueError(f"{ours} and {theirs} evaluate different test starts")
    return f"{int((mine & ~other).sum())} / {int((other & ~mine).sum())}"


def screen_block(
    runs: Iterable[Path], pairs: Mapping[tuple[str, str], Path] | None = None, noise: Sequence[float] = ()
) -> str:
    """A screen's table (``report screen``: the workflow's figures/screens/NAME.md, and the docs' screen
    blocks), each run a directory ``{experiment}/seed{k}/`` (a missing file reads ``-``). One-robot runs:
    their test results, their Q_single on each of two robots (the pair), alone on the heavy pallet, and
    the anatomy of their failures. Two-robot runs: their test results and the test starts won and lost
    against the untrained pair of their Q_single (solved by one and not the other): ``pairs``, the pair's
    greedy test evaluation by (Q_single experiment, ``seed{k}``), whose rows follow; with ``noise``, also
    greedy under each sigma, and won and lost in every protocol."""
    runs = sorted(runs, key=lambda path: path.parts[-2:])
    robots = {run: _json(run / "config.json")["experiment"]["num_robots"] for run in runs}
    sections = []
    one = [run for run in runs if robots[run] == 1]
    if one:
        lines = [f"| {STATE_SCREEN_COLUMNS} |", "|" + " --- |" * len(STATE_SCREEN_COLUMNS.split(" | "))]
        for run in one:
            pair, heavy = run / "q_single_each_noise0.json", run / "single_on_heavy_noise0.json"
            seed = int(run.name.removeprefix("seed"))
            lines.append(
                _state_screen_row(run.parent.name, seed, run, pair, heavy, run / "anatomy_noise0.json")
            )
        sections.append("\n".join(lines))
    two = [run for run in runs if robots[run] == 2]
    if two:
        pairs = pairs or {}
        columns = two_robot_columns(noise)
        lines = [f"| {columns} |", "|" + " --- |" * len(columns.split(" | "))]
        used = {}
        for run in two:
            q_single = _json(run / "config.json")["experiment"]["q_single_source"]
            key = (q_single, run.name)
            if key not in pairs:
                raise ValueError(f"{run}: no run of its Q_single {q_single} {run.name} among {sorted(pairs)}")
            used[key] = pairs[key]
            ours, theirs = [run / "eval_noise0.json"], [pairs[key]]
            if noise:
                ours, theirs = (
                    ours + _protocol_files(ours[0], noise),
                    theirs + _protocol_files(theirs[0], noise),
                )
            won_lost = [_won_lost(mine, other) for mine, other in zip(ours, theirs, strict=True)]
            seed = run.name.removeprefix("seed")
            lines.append(
                "| " + " | ".join([run.parent.name, seed, *_run_cells(run, noise), *won_lost]) + " |"
            )
        for (q_single, seed), greedy in sorted(used.items()):
            cells = [f"{Q_SINGLE_EACH} of {q_single} (no training)", seed.removeprefix("seed")]
            not_applicable = ["n/a"] * (1 + (1 + len(noise) if noise else 0))
            lines.append("| " + " | ".join([*cells, *_pair_cells(greedy, noise), *not_applicable]) + " |")
        sections.append("\n".join(lines))
    return "\n\n".join(sections)


def remedies_screen_block(reference: Path) -> str:
    """The remedies screen (data/reference/screening/), on the earlier default's Q_single (its pair:
    screening/single_region/)."""
    screen = reference / "screening"
    return screen_block(_screen_runs(screen), run_pairs(sorted((screen / "single_region").glob("seed*"))))


def run_pairs(q_singles: Iterable[Path]) -> dict[tuple[str, str], Path]:
    """The pairs of Q_single runs ``{experiment}/seed{k}/``: each one's ``q_single_each_noise0.json``."""
    return {run.parts[-2:]: run / "q_single_each_noise0.json" for run in q_singles}


def residual_screen_block(source: Source) -> str:
    """The residual screen (data/reference/screening_reuse/, on the state screen's 3 x 256 Q_single), then
    today's remedies beside today's pair (Q_single on each robot)."""
    reference = source.reference
    q_singles = (reference / "screening_state" / "single_region_last_action_add_deep_isotropic").glob("seed*")
    screened = screen_block(_screen_runs(reference / "screening_reuse"), run_pairs(sorted(q_singles)))
    remedies = [reference / e / f"seed{s}" for e in source.tables.remedies for s in source.seeds(e)]
    q_single = {_json(run / "config.json")["experiment"]["q_single_source"] for run in remedies}
    pairs = {
        (q, f"seed{s}"): source.pair_evals("noise0")[i]
        for q in q_single
        for i, s in enumerate(source.seeds(q))
    }
    return screened + "\n\n" + screen_block(remedies, pairs)


def crosscheck_block(root: Path) -> str:
    """Stable-Baselines3's DQN (data/reference/crosscheck/) beside ours, seed 0 of the earlier default's
    single_region: test results, learning curve (training success per 250 episodes), wall time."""
    reference = root / "data" / "reference"
    runs = {
        "ours (`single_region`)": reference / ARCHIVE / "single_region" / "seed0",
        "Stable-Baselines3 DQN": reference / "crosscheck" / "single_region_sb3" / "seed0",
    }
    lines = [
        "| learner | greedy | epsilon 0.05 | steps per success | training success per 250 episodes | "
        "wall time, s |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, run in runs.items():
        greedy, eps = _json(run / "eval_noise0.json"), _json(run / "eval_noise0_eps0.05.json")
        curve = _curve(run)
        total = _json(run / "timing.json")["total"]
        lines.append(
            f"| {name} | {greedy['success_rate']:.3f} | {eps['success_rate']:.3f} "
            f"| {greedy['mean_steps_success']:.1f} | {' '.join(f'{c:.2f}' for c in curve)} | {total:.0f} |"
        )
    return "\n".join(lines)


def _curve(run: Path, episodes: int = 2000, width: int = 250) -> list[float]:
    """Training success per ``width`` episodes of the first ``episodes`` (episodes.csv)."""
    done = pd.read_csv(run_file(run, "episodes.csv"))
    done = done[done["episode"] < episodes]
    success = done["success"].astype(str).isin(["1", "True", "1.0"])
    return [float(success[(done["episode"] // width) == b].sum()) / width for b in range(episodes // width)]


def _mean_cell(rates: list[float]) -> str:
    """A results cell: mean [95% percentile bootstrap interval over seeds] (per seed)."""
    _, low, high = mean_ci(rates)
    per_seed = ", ".join(f"{r:.3f}" for r in rates)
    return f"{sum(rates) / len(rates):.3f} [{low:.3f}, {high:.3f}] ({per_seed})"


def _rates(paths: list[Path]) -> list[float]:
    return [_json(path)["success_rate"] for path in paths]


def _means(rates: Iterable[list[float]]) -> str:
    """Each list's mean (one per experiment, over its seeds), joined by " / "."""
    return " / ".join(f"{sum(r) / len(r):.3f}" for r in rates)


STATE_SCREEN_COLUMNS = (
    "experiment | seed | greedy | epsilon 0.05 | best validated, greedy | pair, greedy | one robot, heavy "
    "pallet | failed | still | robot at wall (end) | pallet at wall (end) | steps at wall | travel | "
    "pair: failed / both still / pallet moved | training wall time"
)


def _rate(path: Path) -> str:
    return f"{_json(path)['success_rate']:.3f}" if path.exists() else "-"


ANATOMY_KEYS = ("failed", "still_last_100", "robot_wall_end", "pallet_wall_end")
ANATOMY_KEYS += ("median_robot_wall_steps", "median_robot_travel")  # analysis.anatomy's summary


def _cell(value: float | None, form: str) -> str:
    return "-" if value is None else form.format(value)


def _state_screen_row(experiment: str, seed: int, run: Path, pair: Path, heavy: Path, anatomy: Path) -> str:
    """One run of the state screen: its test results, its pair's and alone on the heavy pallet, and the
    anatomy of its failures (``anatomy`` names the one-robot file; the pair's is beside it)."""
    a = _json(anatomy)["summary"] if anatomy.exists() else dict.fromkeys(ANATOMY_KEYS)
    pair_anatomy = anatomy.with_name(anatomy.name.replace("anatomy_", "anatomy_q_single_each_"))
    p = _json(pair_anatomy)["summary"] if pair_anatomy.exists() else None
    pair_cell = f"{p['failed']} / {p['both_still']} / {p['median_pallet_moved']:.2f} m" if p else "-"
    cells = [
        f"`{experiment}`", str(seed), _rate(run / "eval_noise0.json"),
        _rate(run / "eval_noise0_eps0.05.json"), _rate(run / "eval_best_noise0.json"), _rate(pair),
        _rate(heavy), *(_cell(a[k], "{}") for k in ANATOMY_KEYS[:4]),
        _cell(a["median_robot_wall_steps"], "{:.0f}"), _cell(a["median_robot_travel"], "{:.1f} m"),
        pair_cell, f"{_json(run / 'timing.json')['total']:.0f} s",
    ]  # fmt: skip
    return "| " + " | ".join(cells) + " |"


def state_screen_block(root: Path) -> str:
    """The state screen (data/reference/screening_state/): one robot, each run's test results and the
    anatomy of its failures, after the earlier default's single_region (eq. 5's state) it started from."""
    screen, earlier = root / "data" / "reference" / "screening_state", root / "data" / "reference" / ARCHIVE
    out = [f"| {STATE_SCREEN_COLUMNS} |", "|" + " --- |" * len(STATE_SCREEN_COLUMNS.split(" | "))]
    for seed in (0, 1):
        run = earlier / "single_region" / f"seed{seed}"
        pair = earlier / Q_SINGLE_EACH / f"seed{seed}_noise0.json"
        heavy = earlier / "single_region_heavy" / f"seed{seed}_noise0.json"
        anatomy = screen / "baseline" / f"single_region_seed{seed}_anatomy_noise0.json"
        out.append(
            _state_screen_row("single_region (eq. 5, earlier default)", seed, run, pair, heavy, anatomy)
        )
    rows = screen_block(_screen_runs(screen)).splitlines()[2:]  # its runs, below the earlier default's
    return "\n".join([*out, *rows, "", _state_screen_means(screen)])


def _state_screen_means(screen: Path) -> str:
    """Each state-screen experiment run on three or more seeds: the mean over seeds and its 95% percentile
    bootstrap interval (as in Tables 3-5), greedy, at epsilon 0.05 and for the pair."""
    out = ["| experiment | seeds | greedy | epsilon 0.05 | pair, greedy |", "| --- | --- | --- | --- | --- |"]
    for experiment in sorted(p for p in screen.iterdir() if len(list(p.glob("seed*/eval_noise0.json"))) >= 3):
        runs = sorted(experiment.glob("seed*"))
        cells = []
        for name in ("eval_noise0.json", "eval_noise0_eps0.05.json", "q_single_each_noise0.json"):
            mean, low, high = mean_ci([_json(run / name)["success_rate"] for run in runs])
            cells.append(f"{mean:.3f} [{low:.3f}, {high:.3f}]")
        out.append(f"| `{experiment.name}` | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def floor_screen_block(root: Path) -> str:
    """Networks trained on the per-axis floor, evaluated on it and on the isotropic one
    (data/reference/screening_state/floor_friction/committed): one robot, the pair, one robot alone on the
    heavy pallet, seeds 0-2."""
    screen, earlier = root / "data" / "reference" / "screening_state", root / "data" / "reference" / ARCHIVE
    wide, floor, seeds = (
        screen / "single_region_last_action_add_wide",
        screen / "floor_friction" / "committed",
        (0, 1, 2),
    )

    def per_seed(paths: Iterable[Path]) -> str:
        return " / ".join(_rate(path) for path in paths)

    out = [
        "| network | floor | one robot, light pallet (seeds 0 / 1 / 2) | pair, heavy pallet | "
        "one robot alone, heavy pallet |",
        "| --- | --- | --- | --- | --- |",
    ]
    eq5 = [
        per_seed(earlier / "single_region" / f"seed{k}" / "eval_noise0.json" for k in seeds),
        per_seed(earlier / Q_SINGLE_EACH / f"seed{k}_noise0.json" for k in seeds),
        per_seed(earlier / "single_region_heavy" / f"seed{k}_noise0.json" for k in seeds),
    ]
    out.append("| eq. 5 (`single_region`, earlier default) | square | " + " | ".join(eq5) + " |")
    isotropic = per_seed(floor / f"eq5_{k}" / "q_single_each_isotropic.json" for k in seeds)
    out.append(f"| eq. 5 | isotropic | - | {isotropic} | - |")
    names = ("eval_noise0.json", "q_single_each_noise0.json", "single_on_heavy_noise0.json")
    cells = [per_seed(wide / f"seed{k}" / name for k in seeds) for name in names]
    out.append("| previous action, penalty added, 256 wide | square | " + " | ".join(cells) + " |")
    names = ("eval_isotropic.json", "q_single_each_isotropic.json", "single_on_heavy_isotropic.json")
    cells = [per_seed(floor / f"wide{k}" / name for k in seeds) for name in names]
    out.append("| the same | isotropic | " + " | ".join(cells) + " |")
    return "\n".join(out)


def stuck_q_block(root: Path) -> str:
    """The stuck-Q probe of the 3 x 256 Q_single of the state screen (``analysis.stuck_q``, seeds 0-2): at
    the last state of each failed greedy episode whose robot ends still, the medians of Q(s, greedy), what
    the greedy action earns there for ever, the action gap, greedy minus the straight way out, and the gap
    Q* needs."""
    screen = root / "data" / "reference" / "screening_state" / "single_region_last_action_add_deep_isotropic"
    keys = (
        "median_q_greedy",
        "median_value_of_staying",
        "median_gap",
        "median_way_out_deficit",
        "median_gap_needed",
    )
    out = [
        "| seed | Q(s, greedy) | what the greedy action earns there for ever | best minus second best "
        "| greedy minus the straight way out | the gap Q* needs |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for probe in sorted(screen.glob("seed*/stuck_q_noise0.json")):
        summary = _json(probe)["summary"]
        seed = probe.parent.name.removeprefix("seed")
        out.append(f"| {seed} | " + " | ".join(f"{summary[k]:.3f}" for k in keys) + " |")
    return "\n".join(out)


PRIORS = {
    "sum": "`sum`: Q_1(a1) + Q_2(a2)",
    "mean": "`mean`: the sum / 2",
    "mean_advantages": "`mean_advantages`: mean_k V_k + A_1 + A_2",
    "advantages": "`advantages`: A_1 + A_2 (no value)",
}  # learn.networks.PairPrior's combinations of the frozen pair


def prior_scale_block(root: Path) -> str:
    """The scale of each residual prior P (``analysis.prior_scale``): P taken as Q_multi on the pair's own
    greedy episodes, its mean max and its 5-step TD errors, seeds 0 / 1."""
    probes = sorted((root / "data" / "reference" / "screening_reuse" / "prior_scale").glob("*_seed*.json"))
    priors = [_json(probe)["priors"] for probe in probes]
    out = ["| P | max P, mean | TD error, mean | median | RMS |", "| --- | --- | --- | --- | --- |"]
    for prior, label in PRIORS.items():
        keys = ("max_p_mean", "td_error_mean", "td_error_median", "td_error_rms")
        cells = [" / ".join(f"{p[prior][k]:.3f}" for p in priors) for k in keys]
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def old_scene_conservative_block(root: Path) -> str:
    """The CQL(H) term on the old scene (data/reference/archive/old_scene/): each run's test results beside
    the paper's value of the same method without the term, its best validation and wall time."""
    archived = root / "data" / "reference" / "archive" / "old_scene"
    out = [
        "| experiment | greedy success | epsilon 0.05 | paper (same method without the term) "
        "| best network (validation) | wall time, split sim / updates / other |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    order = ("multi_region_reuse_conservative", "multi_reuse_conservative", "multi_region_conservative")
    for e in order:
        for run in sorted((archived / e).glob("seed*")):
            greedy, eps = _json(run / "eval_noise0.json"), _json(run / "eval_noise0_eps0.05.json")
            top, episode = best_validation(run)
            t = _json(run / "timing.json")
            simulation, updates = (100 * t[k] / t["total"] for k in ("simulation", "updates"))
            other = 100 - simulation - updates
            wall = f"{t['total'] / 60:.1f} min, {simulation:.0f} / {updates:.0f} / {other:.0f}%"
            paper = pv.TABLE4[e.removesuffix("_conservative")]
            out.append(
                f"| `{e}`, seed {run.name.removeprefix('seed')} | {greedy['success_rate']:.3f} "
                f"| {eps['success_rate']:.3f} "
                f"| {paper:g} | episode {episode} ({top:.2f}) | {wall} |"
            )
    return "\n".join(out)


def _label(e: str) -> str:
    """A row's method in the results at a glance: the paper's short name, a remedy's, or the paper's name."""
    if e in pv.REMEDIES:
        return f"region + reuse with {pv.REMEDIES[e]} (ours, the remedy)"
    label = pv.SHORT.get(e, pv.LABELS.get(e, e))
    return label[0].lower() + label[1:] if label[1:2].islower() else label  # not an acronym (IQL, DQN)


def headline_block(source: Source) -> str:
    """The results at a glance (README.md, docs/README.md): the final network of every run, greedy on the
    200 test starts unless said, mean [interval] (per seed), beside the paper."""
    t = source.tables

    def rates(e: str, policy: str = "noise0") -> list[float]:
        return _rates(source.pair_evals(policy) if e == Q_SINGLE_EACH else source.run_evals(e, policy))

    baseline = "Q_single on each robot, no Q_multi (ours, the baseline)"
    one, two = (*t.table3, *t.table3_beyond), (t.table5, *t.remedies, Q_SINGLE_EACH)
    rows = [
        (f"Table 3, one robot, {_label(e)}", f"{pv.TABLE3[e]['success_rate']:g}", _mean_cell(rates(e)))
        for e in t.table3
    ]
    rows += [(f"Table 3, {_label(e)}", "", _mean_cell(rates(e))) for e in t.table3_beyond]
    rows.append((f"the same {len(one)} at epsilon 0.05", "", _means(rates(e, "noise0_eps0.05") for e in one)))
    names = " / ".join(_label(e.removesuffix(AS_WRITTEN)) for e in t.table3_as_written)
    rows.append(
        (
            f"Table 3 with eq. 4 and Table 2 as written ({names})",
            "",
            _means(rates(e) for e in t.table3_as_written),
        )
    )
    for e in two:
        paper = f"{pv.TABLE4[e]:g}" if e in pv.TABLE4 else ""
        rows.append(
            (
                f"Table 4, two robots, {baseline if e == Q_SINGLE_EACH else _label(e)}",
                paper,
                _mean_cell(rates(e)),
            )
        )
    rows.append((f"the same {len(two)} at epsilon 0.05", "", _means(rates(e, "noise0_eps0.05") for e in two)))
    others = [e for e in t.table4 if e != t.table5]
    rows.append(
        (
            f"Table 4, {' / '.join(_label(e) for e in others)} (means)",
            " / ".join(f"{pv.TABLE4[e]:g}" for e in others),
            _means(rates(e) for e in others),
        )
    )
    as_written = [e for e in t.table4_as_written if source.seeds(e)]
    first = sorted({source.seeds(e)[0] for e in as_written})
    rows.append(
        (
            f"Table 4 with eq. 4 and Table 2 as written, seed {'/'.join(map(str, first))} "
            f"({' / '.join(_label(e.removesuffix(AS_WRITTEN)) for e in as_written)})",
            "",
            " / ".join(f"{rates(e)[0]:.3f}" for e in as_written),
        )
    )
    paper5 = " / ".join(f"{pv.TABLE5[float(s)]:g}" if float(s) in pv.TABLE5 else "-" for s in SIGMAS)
    for e in two:
        what = (
            f"{_label(e)} under eq. 8 noise, sigma {' / '.join(SIGMAS)} (means)"
            if e == t.table5
            else (f"{baseline if e == Q_SINGLE_EACH else _label(e)}, the same sigmas")
        )
        cells = _means(rates(e, f"noise{s}") for s in SIGMAS)
        rows.append((f"Table 5, {what}", paper5 if e == t.table5 else "", cells))
    return "\n".join(
        ["| | paper | ours |", "| --- | --- | --- |", *(f"| {a} | {b} | {c} |" for a, b, c in rows)]
    )


def _field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of a dataclass (its own fields), on one line."""
    (node,) = ast.parse(inspect.getsource(cls)).body
    docs = {}
    for field, doc in zip(node.body[:-1], node.body[1:], strict=True):
        if (
            isinstance(field, ast.AnnAssign)
            and isinstance(doc, ast.Expr)
            and isinstance(doc.value, ast.Constant)
        ):
            docs[field.target.id] = " ".join(doc.value.value.split())
    return docs


def _key_cell(value: object) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def experiment_keys_block(root: Path) -> str:
    """config/README.md's experiment keys: a row per field of the training settings and the run's own
    (``Experiment``), in field order, with its default in config/paper.yaml and its docstring."""
    defaults = yaml.safe_load((root / "config" / "paper.yaml").read_text())["defaults"]
    docs = _field_docs(TrainingSettings) | _field_docs(Experiment)
    rows = [
        f"| `{k}` | {f'`{_key_cell(defaults[k])}`' if k in defaults else 'per experiment'} | {doc} |"
        for k, doc in docs.items()
        if k != "name"
    ]
    return "\n".join(["| key | default (`paper.yaml`) | meaning |", "| --- | --- | --- |", *rows])


def learner_keys_block() -> str:
    """config/README.md's learner keys: a row per field of ``LearnerSettings``, its default, its docstring."""
    default = LearnerSettings()
    rows = [
        f"| `{k}` | `{_key_cell(getattr(default, k))}` | {doc} |"
        for k, doc in _field_docs(LearnerSettings).items()
    ]
    return "\n".join(["| key | default (`LearnerSettings`) | meaning |", "| --- | --- | --- |", *rows])


def bench_learn_block(root: Path) -> str:
    """The update benchmark on the workflow's networks (data/reference/bench/learn.json, written by
    ``python -m paper_repro bench learn --json``): each network's fast update, its matmul floor and the
    reference update, measured side by side in one run."""
    result = _json(root / "data" / "reference" / "bench" / "learn.json")
    lines = [
        f"Device {result['device']}, {result['torch_threads']} torch thread(s), clock {result['clock']}.",
        "",
        "| network | role | shape | batch | fast, ms | floor, ms | fast / floor | reference, ms "
        "| reference / fast |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in result["networks"].items():
        shape = " - ".join(map(str, (r["n_inputs"], *r["hidden"], r["n_actions"])))
        shape += f" (x {r['learners']})" if r["learners"] > 1 else ""
        lines.append(
            f"| {name} | {r['role']} | {shape} | {r['batch']} | {r['ms_per_update']:.2f} "
            f"| {r['floor_ms']:.2f} | {r['ratio_to_floor']:.2f} | {r['reference_ms']:.2f} "
            f"| {r['speedup_vs_reference']:.2f} |"
        )
    return "\n".join(lines)


def _shares(shares: dict) -> str:
    return " / ".join("-" if shares[r] is None else f"{shares[r]:.2f}" for r in RELATIONS)


def _degrees(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def cooperation_block(source: Source) -> str:
    """Where the two robots push (``analysis.cooperation``) for every two-robot network of Table 4 and the
    pair: per run, its failures by the relation they end in and the median share of their steps in each,
    its successes' median shares, and the median angle between a push together and the goal."""
    runs = [
        (e, s, source.reference / e / f"seed{s}" / "cooperation_noise0.json")
        for e in source.tables.table4_rows
        for s in source.seeds(e)
    ]
    return cooperation_rows(runs + _pair_cooperation(source, source.seeds("single_region")))


def _pair_cooperation(source: Source, seeds: Iterable[int]) -> list[tuple[str, int, Path]]:
    pair = source.reference / Q_SINGLE_EACH
    return [(f"{Q_SINGLE_EACH} (the pair)", s, pair / f"seed{s}_cooperation_noise0.json") for s in seeds]


def cooperation_rows(runs: Iterable[tuple[str, int, Path]]) -> str:
    """The cooperation table of ``(network, seed, cooperation_noise0.json)`` (a missing file: no row)."""
    order = " / ".join(RELATIONS)
    lines = [
        f"| network | seed | failures | failures ending ({order}) | failures' median share of steps "
        f"({order}) | successes | successes' median share of steps ({order}) | angle to the goal together, "
        "failures / successes (median, degrees) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e, s, path in (run for run in runs if run[2].exists()):
        fail, win = (_json(path)[kind] for kind in ("failures", "successes"))
        ends = " / ".join(str(fail["end"][r]) for r in RELATIONS)
        angles = " / ".join(_degrees(x["median_angle_to_goal_together"]) for x in (fail, win))
        lines.append(
            f"| {e} | {s} | {fail['episodes']} | {ends} | {_shares(fail['median_time'])} "
            f"| {win['episodes']} | {_shares(win['median_time'])} | {angles} |"
        )
    return "\n".join(lines)


def cooperation_screen_runs(root: Path) -> tuple[Screen, list[Path], list[Path]]:
    """The cooperation screen (config ``screening.screens.cooperation``, on today's default), its committed
    runs, and beside them today's remedies that it does not list and Table 5's method (the paper's) on the
    same seeds."""
    source = today(root)
    screen = screens_of(load_config(root / "config" / "extensions.yaml"))["cooperation"]
    runs = _screen_runs(source.reference / screen.directory)
    seeds = sorted({int(run.name.removeprefix("seed")) for run in runs})
    methods = [e for e in (*source.tables.remedies, source.tables.table5) if e not in screen.seeds]
    return screen, runs, [source.reference / e / f"seed{s}" for e in methods for s in seeds]


def cooperation_screen_block(root: Path) -> str:
    """The cooperation screen's runs, today's remedy and the paper's method beside them, each against
    today's pair (Q_single on each robot) greedy, at epsilon 0.05 and under the screen's noise."""
    screen, runs, beside = cooperation_screen_runs(root)
    reference = today(root).reference
    q_singles = {_json(run / "config.json")["experiment"]["q_single_source"] for run in [*beside, *runs]}
    seeds = sorted({run.name for run in runs})
    pairs = {
        (q, seed): reference / Q_SINGLE_EACH / f"{seed}_noise0.json" for q in q_singles for seed in seeds
    }
    return screen_block([*beside, *runs], pairs, screen.noise)


def cooperation_screen_anatomy_block(root: Path) -> str:
    """Where the robots push (``analysis.cooperation``) for the cooperation screen's runs, beside today's
    remedy, the paper's method and the pair on the same seeds."""
    _, runs, beside = cooperation_screen_runs(root)
    seeds = sorted({int(run.name.removeprefix("seed")) for run in runs})
    rows = [
        (run.parent.name, int(run.name.removeprefix("seed")), run / "cooperation_noise0.json")
        for run in beside
    ]
    rows += [
        (run.parent.name, int(run.name.removeprefix("seed")), run / "cooperation_noise0.json") for run in runs
    ]
    return cooperation_rows(rows + _pair_cooperation(today(root), seeds))


MANY_ROBOTS = Path("data", "reference", "many_robots")  # the target many_robots' files, committed


def _seed_files(directory: Path, name: str) -> list[Path]:
    """``directory``'s ``seed{k}_{name}`` files, in seed order (not ``seed{k}_{other}_{name}``)."""
    pattern = re.compile(rf"seed(\d+)_{re.escape(name)}")
    found = [(m, p) for p in directory.glob("seed*") if (m := pattern.fullmatch(p.name))]
    return [p for m, p in sorted(found, key=lambda mp: int(mp[0].group(1)))]


def _team_cell(paths: list[Path]) -> str:
    """Success of a Q_single team over the seeds it has (``seed{k}_*.json``): mean [interval] (per seed),
    for one seed its rate and seed, "-" for none."""
    if len(paths) == 1:
        seed = paths[0].name.split("_")[0].removeprefix("seed")
        return f"{_rates(paths)[0]:.3f} (seed {seed})"
    return _mean_cell(_rates(paths)) if paths else "-"


def many_robots_block(root: Path) -> str:
    """For each N of the committed target many_robots: the pallet built for N robots, the worst probe of
    N - 1 robots against it (60 s, m), and each seed's Q_single on each of N - 1 and of N robots on it,
    greedy and at epsilon 0.05."""
    here = root / MANY_ROBOTS
    out = [
        "| N | pallet | N - 1 robots' worst probe: largest / net | N - 1 Q_singles, greedy | "
        "at epsilon 0.05 | N Q_singles, greedy | at epsilon 0.05 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for probes in sorted(here.glob("probes_*robots_pallet_for*.json")):
        n = int(re.search(r"pallet_for(\d+)", probes.name).group(1))
        label = pallet_for(n)
        physics = PALLETS[label]
        pallet = (
            f"{label} ({physics.mass:.0f} kg, {physics.sliding_friction('isotropic'):.1f} N, "
            f"turning radius {1000 * physics.turning_radius:.0f} mm)"
        )
        worst = max(_json(probes), key=lambda row: row["max_m"])
        largest, net = (1000 * worst[key] for key in ("max_m", "net_m"))
        cells = [str(n), pallet, f"{largest:.0f} / {net:.0f} mm ({worst['probe']})"]
        for robots in (n - 1, n):
            team = here / "q_single_team" / f"{robots}robots_pallet_for{n}"
            for policy in ("noise0", "noise0_eps0.05"):
                cells.append(_team_cell(_seed_files(team, f"{policy}.json")))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


MANY_ROBOTS_BENCH = Path("data", "reference", "bench", "learn_many_robots.json")  # bench learn, one run


def many_robots_update_block(root: Path) -> str:
    """One update of each network of two to four robots (``bench learn``, side by side in one run): the
    two-robot remedy (R over the team, which is the one pair's) and the runs of three and four robots,
    with the time per group of a residual over groups."""
    result = _json(root / MANY_ROBOTS_BENCH)
    lines = [
        f"Device {result['device']}, {result['torch_threads']} torch thread(s), clock {result['clock']}.",
        "",
        "| N | network | R over | terms a state | network of an update | fast, ms | ms per term | "
        "floor, ms | fast / floor | reference, ms |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in result["networks"].items():
        if r["num_robots"] < 2 or r["role"] not in ("Q_multi remedy", *(f"{n} robots" for n in (3, 4))):
            continue
        over = r["residual_over"] or "-"
        terms = r["groups"] * r["learners"]
        network = " - ".join(map(str, r["group_network"]))
        lines.append(
            f"| {r['num_robots']} | {name} | {over} | {terms} | {network} | {r['ms_per_update']:.2f} "
            f"| {r['ms_per_update'] / terms:.2f} | {r['floor_ms']:.2f} | {r['ratio_to_floor']:.2f} "
            f"| {r['reference_ms']:.2f} |"
        )
    return "\n".join(lines)


def _team_baseline(root: Path, num_robots: int, seed: int, policy: str) -> float | None:
    """The untrained team's success (each robot the seed's Q_single) on N's pallet, where committed."""
    path = root / MANY_ROBOTS / "q_single_team" / f"{num_robots}robots_pallet_for{num_robots}"
    path = path / f"seed{seed}_{policy}.json"
    return _json(path)["success_rate"] if path.exists() else None


def many_robots_runs_block(root: Path) -> str:
    """Every run of config many_robots.experiments: committed (final network greedy and at epsilon 0.05,
    the best validated one greedy, the untrained team of the same seed, the wall time), or not yet."""
    config = load_config(root / "config" / "extensions.yaml")
    lines = [
        "| N | experiment | seed | greedy | epsilon 0.05 | best validated, greedy | untrained team, greedy "
        "/ epsilon 0.05 | greedy above the team | training wall time |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, seeds in config["many_robots"]["experiments"].items():
        n = resolve(config, name).num_robots
        for seed in seeds:
            run = root / MANY_ROBOTS / "runs" / name / f"seed{seed}"
            stem = run / "eval"
            team = [_team_baseline(root, n, seed, policy) for policy in ("noise0", "noise0_eps0.05")]
            team_cell = " / ".join("-" if v is None else f"{v:.3f}" for v in team)
            if not (run / "model.pt").exists():
                lines.append(f"| {n} | {name} | {seed} | not run yet | | | {team_cell} | | |")
                continue
            greedy, eps, best = (
                _json(Path(f"{stem}_{policy}.json"))["success_rate"]
                for policy in ("noise0", "noise0_eps0.05", "best_noise0")
            )
            above = "-" if team[0] is None else f"{greedy - team[0]:+.3f}"
            wall = _json(run / "timing.json")["total"]
            lines.append(
                f"| {n} | {name} | {seed} | {greedy:.3f} | {eps:.3f} | {best:.3f} | {team_cell} | {above} "
                f"| {wall:.0f} s |"
            )
    return "\n".join(lines)


TEAM_COOPERATION = "team_cooperation_noise0.json"  # analysis.cooperation.team_cooperation, greedy
TEAM_SHARES = ("time_all_one_face", "time_all_pushing_one_face")


def _team_cooperation_files(root: Path) -> list[tuple[int, str, Path]]:
    """The committed ``team-cooperation`` analyses: the pair's (two robots, the heavy pallet), each team of
    Q_singles on the pallet built for it, each run of three or four robots; as (N, network, file)."""
    here = root / MANY_ROBOTS
    pair = _seed_files(root / "data" / "reference" / Q_SINGLE_EACH, TEAM_COOPERATION)
    found = [(2, f"{Q_SINGLE_EACH} (the pair)", path) for path in pair]
    for n in (3, 4):
        team = here / "q_single_team" / f"{n}robots_pallet_for{n}"
        found += [(n, "the team of Q_singles", p) for p in _seed_files(team, TEAM_COOPERATION)]
    for path in sorted((here / "runs").glob(f"*/seed*/{TEAM_COOPERATION}")):
        found.append((_json(path)["num_robots"], path.parent.parent.name, path))
    return found


def many_robots_cooperation_block(root: Path) -> str:
    """Whether N robots push together (``team-cooperation``): for each committed analysis its greedy
    success, and over its failures (successes) the median share of steps with all N robots at one face
    and with all N pushing one face (at it or through the robot in front), the median mean number at the
    pallet, and how many failures end with 0, 1, ..., N robots pushing the face that the most push."""
    lines = [
        "| N | network | seed | greedy | failures | failures' median share of steps: all N at one face / "
        "all N pushing one face | failures' median robots at the pallet | failures ending with 0 / 1 / ... / "
        "N robots pushing one face | successes' median share of steps: all N at one face / all N pushing "
        "one face | successes' median robots at the pallet |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n, name, path in _team_cooperation_files(root):
        result = _json(path)
        seed = re.search(r"seed(\d+)", path.relative_to(root).as_posix()).group(1)
        fail, win = result["failures"], result["successes"]
        shares = [" / ".join(_cell(x[f"median_{key}"], "{:.2f}") for key in TEAM_SHARES) for x in (fail, win)]
        at = [_cell(x["median_mean_at_pallet"], "{:.2f}") for x in (fail, win)]
        ends = " / ".join(map(str, fail["end_most_pushing_one_face"]))
        lines.append(
            f"| {n} | {name} | {seed} | {result['success_rate']:.3f} | {fail['episodes']} | {shares[0]} "
            f"| {at[0]} | {ends} | {shares[1]} | {at[1]} |"
        )
    return "\n".join(lines)


Q_BIAS = "q_bias_noise0.json"  # analysis.q_bias, greedy


def many_robots_q_bias_block(root: Path, remedies: Sequence[str]) -> str:
    """The Q-bias probe (``q-bias``) of each committed run of two to four robots: the two-robot
    ``remedies``' and every run of three and four robots that has one; its greedy success, the mean
    n-step TD error of its greedy value over all, successful and failed test episodes, and that value's
    mean over their states and at their first state."""
    found = [
        (2, name, path)
        for name in remedies
        for path in sorted((root / "data" / "reference" / name).glob(f"seed*/{Q_BIAS}"))
    ]
    found += [
        (_json(path)["num_robots"], path.parent.parent.name, path)
        for path in sorted((root / MANY_ROBOTS / "runs").glob(f"*/seed*/{Q_BIAS}"))
    ]
    found.sort(key=lambda row: row[0])  # by N, then by experiment and seed
    lines = [
        "| N | experiment | seed | greedy | mean n-step TD error: all / successes / failures | greedy value, "
        "mean over the states: successes / failures | greedy value at the first state |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n, name, path in found:
        result = _json(path)
        seed = path.parent.name.removeprefix("seed")
        groups = [result["summary"][g] for g in ("all", "successes", "failures")]
        td = " / ".join("-" if g is None else _cell(g["td_error_mean"], "{:+.3f}") for g in groups)
        value = " / ".join("-" if g is None else f"{g['max_q_mean']:.3f}" for g in groups[1:])
        lines.append(
            f"| {n} | {name} | {seed} | {result['success_rate']:.3f} | {td} | {value} "
            f"| {groups[0]['max_q_start_mean']:.3f} |"
        )
    return "\n".join(lines)


def blocks(root: Path) -> dict[str, Callable[[], str]]:
    """Each generated block's builder, by name."""
    now = today(root)
    t = now.tables
    one, two = (*t.table3_rows,), (*t.table4_rows,)

    def earlier() -> Source:
        return archive(root)

    return {
        "headline": lambda: headline_block(now),
        "table3": lambda: table3_block(now),
        "final_vs_best_one_robot": lambda: final_vs_best_block(now, one),
        "wall_time_one_robot": lambda: wall_time_block(now, one),
        "table4": lambda: table4_block(now),
        "final_vs_best_two_robots": lambda: final_vs_best_block(now, two),
        "wall_time_two_robots": lambda: wall_time_block(now, two),
        "table5": lambda: table5_block(now),
        "workflow_run": lambda: workflow_run_block(now.reference / "workflow_run"),
        "residual_screen": lambda: residual_screen_block(now),
        "remedies_screen": lambda: remedies_screen_block(now.reference),
        "crosscheck": lambda: crosscheck_block(root),
        "state_screen": lambda: state_screen_block(root),
        "floor_screen": lambda: floor_screen_block(root),
        "stuck_q": lambda: stuck_q_block(root),
        "prior_scale": lambda: prior_scale_block(root),
        "old_scene_conservative": lambda: old_scene_conservative_block(root),
        "experiment_keys": lambda: experiment_keys_block(root),
        "bench_learn": lambda: bench_learn_block(root),
        "cooperation": lambda: cooperation_block(now),
        "cooperation_screen": lambda: cooperation_screen_block(root),
        "cooperation_screen_anatomy": lambda: cooperation_screen_anatomy_block(root),
        "many_robots": lambda: many_robots_block(root),
        "many_robots_update": lambda: many_robots_update_block(root),
        "many_robots_cooperation": lambda: many_robots_cooperation_block(root),
        "many_robots_runs": lambda: many_robots_runs_block(root),
        "many_robots_q_bias": lambda: many_robots_q_bias_block(root, t.remedies),
        "learner_keys": learner_keys_block,
        "archive_table3": lambda: table3_block(earlier()),
        "archive_final_vs_best_one_robot": lambda: final_vs_best_block(
            earlier(), earlier().tables.table3_rows
        ),
        "archive_wall_time_one_robot": lambda: wall_time_block(earlier(), earlier().tables.table3_rows),
        "archive_table4": lambda: table4_block(earlier()),
        "archive_final_vs_best_two_robots": lambda: final_vs_best_block(
            earlier(), earlier().tables.table4_rows
        ),
        "archive_wall_time_two_robots": lambda: wall_time_block(earlier(), earlier().tables.table4_rows),
        "archive_table5": lambda: table5_block(earlier()),
        "archive_workflow_run": lambda: workflow_run_block(earlier().reference / "workflow_run"),
    }


def pages(root: Path) -> list[Path]:
    """README.md, config/README.md (the keys) and every page under docs/."""
    return [root / "README.md", root / "config" / "README.md", *sorted((root / "docs").rglob("*.md"))]


def unsourced_numbers(text: str) -> list[str]:
    """The three-decimal numbers of a page's prose that none of its generated blocks holds."""
    held = {n for match in BLOCK.finditer(text) for n in RESULT_NUMBER.findall(match.group("body"))}
    prose = BLOCK.sub("", text)
    return sorted({n for n in RESULT_NUMBER.findall(prose) if n not in held})


def render(text: str, built: dict[str, str], page: str) -> str:
    """``text`` with every generated block's content replaced by its builder's."""

    def fill(match: re.Match) -> str:
        name = match.group("name")
        if name not in built:
            raise ValueError(f"{page}: no builder for the generated block {name!r} (known: {sorted(built)})")
        return f"<!-- generated: {name} -->\n{built[name]}\n<!-- end: {name} -->"

    return BLOCK.sub(fill, text)


def update_docs(root: str | Path, check: bool = False) -> list[str]:
    """Rebuilds every generated block of README.md and docs/ from data/reference; with ``check``, writes
    nothing. Returns the problems, each naming its page and block: a stale block (``check``), a block twice
    in a page, a builder whose block is on no page, a result number in prose that no block of its page
    holds. Raises on a block without a builder."""
    root = Path(root)
    builders = blocks(root)
    texts = {page: page.read_text() for page in pages(root)}
    names = {page: [m.group("name") for m in BLOCK.finditer(text)] for page, text in texts.items()}
    used = {name for found in names.values() for name in found}
    built = {name: build() for name, build in builders.items() if name in used}
    problems = [
        f"block {name!r} is on no page of README.md or docs/" for name in builders if name not in used
    ]
    for page, text in texts.items():
        where = page.relative_to(root).as_posix()
        problems += [
            f"{where}: block {n!r} appears more than once"
            for n in set(names[page])
            if names[page].count(n) > 1
        ]
        new = render(text, built, where)
        stale = [
            m.group("name") for m in BLOCK.finditer(text) if m.group("body").strip() != built[m.group("name")]
        ]
        if check:
            problems += [f"{where}: block {name!r} differs from the committed runs" for name in stale]
        elif new != text:
            page.write_text(new)
        problems += [
            f"{where}: {n} in the prose is in none of its generated blocks" for n in unsourced_numbers(new)
        ]
    return problems
