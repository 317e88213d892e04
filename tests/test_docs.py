"""Numbers quoted in docs/results.md are the committed runs' numbers: each generated block is rebuilt from
data/reference/ and must match the file (on a mismatch the message holds the block to paste). The workflow
run of the calibrated default before issue 25 is committed in data/reference/before_issue25/ (its tables,
README's results); the runs of today's default, in data/reference/, as they are made."""

import json
import re
from datetime import datetime
from pathlib import Path

import pandas as pd
import pytest

from paper_repro.report import tables
from paper_repro.report.stats import mean_ci

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "data" / "reference"
BEFORE_25 = REFERENCE / "before_issue25"  # the workflow run of the calibrated default before issue 25
TABLE3 = ["single_none", "single_region", "single_none_paper_as_written", "single_region_paper_as_written"]
TABLE3_NOW = [*TABLE3[:2], "single_region_paper_state", *TABLE3[2:]]  # today's default: eq. 5's state too
TABLE4 = [
    "multi_iql",
    "multi_dqn",
    "multi_region",
    "multi_reuse",
    "multi_region_reuse",
    "multi_region_reuse_margin",
]
TABLE4_AS_WRITTEN = [f"{e}_paper_as_written" for e in TABLE4[:5]]  # seed 0 only
TWO_ROBOTS = TABLE4 + TABLE4_AS_WRITTEN
TABLE5 = ["multi_region_reuse", "multi_region_reuse_margin"]
REMEDY = "multi_region_reuse_residual_centred_l2"  # today's remedy of Tables 4 and 5 (issue 26)
TABLE4_NOW = [*TABLE4[:5], REMEDY]
TWO_ROBOTS_NOW = TABLE4_NOW + TABLE4_AS_WRITTEN
TABLE5_NOW = [TABLE5[0], REMEDY]  # today's Table 5: the paper's method and the remedy, beside the pair
SIGMAS = ("0", "0.5", "1", "2", "3", "4", "5")  # Table 5's eq. 8 noise levels, as the file names write them


def seeds(experiment: str, reference: Path = BEFORE_25) -> list[int]:
    """The committed seeds of an experiment (what the workflow's reference mode uses)."""
    return sorted(
        int(p.parent.name.removeprefix("seed")) for p in (reference / experiment).glob("seed*/model.pt")
    )


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def _run_evals(experiment: str, policy: str, reference: Path = BEFORE_25) -> list[Path]:
    """An experiment's committed evaluations (one per seed) under one evaluation policy."""
    return [reference / experiment / f"seed{s}" / f"eval_{policy}.json" for s in seeds(experiment, reference)]


def _greedy_and_eps(experiments: list[str], reference: Path = BEFORE_25) -> dict[str, list[Path]]:
    """The greedy and epsilon-0.05 evaluations of each experiment with a committed run, as
    tables.table3/table4 take them."""
    return {
        e: _run_evals(e, "noise0", reference) + _run_evals(e, "noise0_eps0.05", reference)
        for e in experiments
        if seeds(e, reference)
    }


def table3_block(tmp_path: Path, experiments: list[str] = TABLE3, reference: Path = BEFORE_25) -> str:
    """figures/table3.md as the workflow writes it in reference mode (greedy and epsilon 0.05)."""
    evals = _greedy_and_eps(experiments, reference)
    _, md = tables.write_table(tables.table3(evals), tmp_path / "table3")
    return md.read_text().strip()


def _q_single_each(policy: str, reference: Path = BEFORE_25) -> list[Path]:
    """Q_single on each robot (the seeds of its single_region run), one evaluation policy."""
    return [reference / "q_single_each" / f"seed{s}_{policy}.json" for s in seeds("single_region", reference)]


def table4_block(tmp_path: Path, experiments: list[str] = TWO_ROBOTS, reference: Path = BEFORE_25) -> str:
    """figures/table4.md as the workflow writes it in reference mode (greedy and epsilon 0.05)."""
    evals = _greedy_and_eps(experiments, reference)
    evals["q_single_each"] = _q_single_each("noise0", reference) + _q_single_each("noise0_eps0.05", reference)
    _, md = tables.write_table(tables.table4(evals), tmp_path / "table4")
    return md.read_text().strip()


def table5_block(tmp_path: Path, experiments: list[str] = TABLE5, reference: Path = BEFORE_25) -> str:
    """figures/table5.md as the workflow writes it (greedy, each sigma of eq. 8)."""
    evals = {
        e: {float(sigma): _run_evals(e, f"noise{sigma}", reference) for sigma in SIGMAS} for e in experiments
    }
    evals["q_single_each"] = {float(sigma): _q_single_each(f"noise{sigma}", reference) for sigma in SIGMAS}
    _, md = tables.write_table(tables.table5(evals), tmp_path / "table5")
    return md.read_text().strip()


def final_vs_best_block(experiments: list[str], reference: Path = BEFORE_25) -> str:
    """Per run: the final network (model.pt) and the best validated one (model_best.pt) on the test starts."""
    lines = [
        "| experiment | seed | final network, greedy | final, epsilon 0.05 | best validation (episode) "
        "| best validated network, greedy | median action gap, final |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in experiments:
        for s in seeds(e, reference):
            run = reference / e / f"seed{s}"
            final, eps = _json(run / "eval_noise0.json"), _json(run / "eval_noise0_eps0.05.json")
            best = _json(run / "eval_best_noise0.json")
            evals = [line.split(",") for line in (run / "evals.csv").read_text().splitlines()[1:]]
            top = max(float(row[2]) for row in evals)
            episode = max(int(row[0]) for row in evals if float(row[2]) == top)  # latest among equals
            gap = final["q_statistics"]["action_gap_median"]
            lines.append(
                f"| {e} | {s} | {final['success_rate']:.3f} | {eps['success_rate']:.3f} "
                f"| {top:.2f} ({episode}) | {best['success_rate']:.3f} | {gap:.4f} |"
            )
    return "\n".join(lines)


def wall_time_block(experiments: list[str], reference: Path = BEFORE_25) -> str:
    """Per run: wall time and its split (timing.json)."""
    lines = [
        "| experiment | seed | wall time, s | simulation | gradient steps | validation | other |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in experiments:
        for s in seeds(e, reference):
            t = _json(reference / e / f"seed{s}" / "timing.json")
            total = t["total"]
            other = total - t["simulation"] - t["updates"] - t["evaluation"]
            shares = [100 * v / total for v in (t["simulation"], t["updates"], t["evaluation"], other)]
            lines.append(f"| {e} | {s} | {total:.0f} | " + " | ".join(f"{v:.1f}%" for v in shares) + " |")
    return "\n".join(lines)


def workflow_run_block(run: Path = BEFORE_25 / "workflow_run") -> str:
    """A workflow run's record (before issue 25's, or today's data/reference/workflow_run/): its spans
    between interruptions (sessions.log: each `start` to the next `end` or `killed`, a last `start` without
    one in progress; the other lines, such as `unlock` or `renice`, are notes), each rule's time from its
    benchmark files, the peak disk use (disk.log)."""
    lines = ["| span | cores | wall time, min | how it ended |", "| --- | --- | --- | --- |"]
    total, start = 0.0, None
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
            two = tsv.stem.startswith(("multi_", "q_single_each"))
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


def _block(name: str, doc: str = "results.md") -> str:
    text = (ROOT / "docs" / doc).read_text()
    match = re.search(rf"<!-- generated: {name} -->\n(.*?)\n<!-- end: {name} -->", text, re.S)
    assert match, f"docs/{doc} has no generated block {name!r}"
    assert text.count(f"<!-- generated: {name} -->") == 1, f"docs/{doc} holds block {name!r} more than once"
    return match.group(1).strip()


def _run_cells(run: Path) -> list[str]:
    """A screening run's final network greedy and at epsilon 0.05, its best validated network greedy, its
    validations (episodes 400, 800, ...) and its wall time."""
    rates = [_json(run / f"{name}.json")["success_rate"] for name in ("eval_noise0", "eval_noise0_eps0.05")]
    best = _json(run / "eval_best_noise0.json")["success_rate"]
    evals = pd.read_csv(run / "evals.csv")["whole_success"]
    total = _json(run / "timing.json")["total"]
    validation = " ".join(f"{v:.2f}" for v in evals)
    return [f"{rates[0]:.3f}", f"{rates[1]:.3f}", f"{best:.3f}", validation, f"{total:.0f}"]


def _pair_cells(greedy: Path) -> list[str]:
    """The untrained pair's greedy and epsilon-0.05 test results (``..._eps0.05.json`` beside ``greedy``)."""
    eps = greedy.with_name(greedy.stem + "_eps0.05.json")
    return [f"{_json(path)['success_rate']:.3f}" for path in (greedy, eps)] + ["n/a"] * 3


def screening_block() -> str:
    """Every two-robot screening run (data/reference/screening/): its test results and wall time."""
    lines = [
        "| experiment | seed | final network, greedy | final, epsilon 0.05 | best validated network, greedy "
        "| validation (episodes 400, 800, ..., 4000) | wall time, s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for run in sorted((REFERENCE / "screening").glob("*/seed*/model.pt")):
        seed = run.parent.name.removeprefix("seed")
        lines.append("| " + " | ".join([run.parent.parent.name, seed, *_run_cells(run.parent)]) + " |")
    for greedy in sorted((REFERENCE / "screening" / "q_single_each").glob("seed*_noise0.json")):
        seed = greedy.name.removeprefix("seed").split("_")[0]
        lines.append("| " + " | ".join(["q_single_each (no training)", seed, *_pair_cells(greedy)]) + " |")
    return "\n".join(lines)


def screening_reuse_block() -> str:
    """Every finished run of issue 26's screening (data/reference/screening_reuse/, and the chosen
    remedy's runs where the workflow keeps them) beside the untrained pair of its Q_single: test results,
    how many test starts each wins that the other loses, wall time."""
    screening = REFERENCE / "screening_reuse"
    lines = [
        "| experiment | seed | final network, greedy | final, epsilon 0.05 | best validated network, greedy "
        "| validation (episodes 400, 800, ..., 4000) | wall time, s | won / lost against the pair, greedy |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    runs = [*screening.glob("*/seed*/model.pt"), *(REFERENCE / REMEDY).glob("seed*/model.pt")]
    for run in sorted(runs, key=lambda path: path.parts[-3:]):
        run, seed = run.parent, run.parent.name.removeprefix("seed")
        q_single = _json(run / "config.json")["experiment"]["q_single_source"]
        pair = _pair_of(q_single, run.name).with_suffix(".csv")
        ours, theirs = (pd.read_csv(path)["success"].astype(bool) for path in (run / "eval_noise0.csv", pair))
        assert len(ours) == len(theirs), f"{run} and {pair} evaluate different test starts"
        won, lost = int((ours & ~theirs).sum()), int((theirs & ~ours).sum())
        lines.append("| " + " | ".join([run.parent.name, seed, *_run_cells(run), f"{won} / {lost}"]) + " |")
    screened = sorted(screening.glob("q_single_each/*/noise0.json"))
    pairs = [(*greedy.parent.name.rsplit("_seed", 1), greedy) for greedy in screened]
    for seed in seeds("single_region", REFERENCE):  # the calibrated default's, once evaluated at epsilon 0.05
        greedy = _pair_of("single_region", f"seed{seed}")
        if greedy.with_name(greedy.stem + "_eps0.05.json").exists():
            pairs.append(("single_region", str(seed), greedy))
    for single, seed, greedy in pairs:
        cells = [f"q_single_each of {single} (no training)", seed, *_pair_cells(greedy), "n/a"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _pair_of(q_single: str, run: str) -> Path:
    """The greedy test evaluation (.json; .csv beside it) of a Q_single's untrained pair: the calibrated
    default's (single_region) where the workflow keeps it, a screened network's in screening_reuse/."""
    if q_single == "single_region":
        return REFERENCE / "q_single_each" / f"{run}_noise0.json"
    return REFERENCE / "screening_reuse" / "q_single_each" / f"{q_single}_{run}" / "noise0.json"


def crosscheck_block() -> str:
    """Stable-Baselines3's DQN (data/reference/crosscheck/) beside ours, seed 0: test results, learning
    curve (training success per 250 episodes), wall time."""
    runs = {
        "ours (`single_region`)": BEFORE_25 / "single_region" / "seed0",
        "Stable-Baselines3 DQN": REFERENCE / "crosscheck" / "single_region_sb3" / "seed0",
    }
    bins = range(0, 2000, 250)
    lines = [
        "| learner | greedy | epsilon 0.05 | steps per success | training success per 250 episodes | "
        "wall time, s |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, run in runs.items():
        greedy, eps = _json(run / "eval_noise0.json"), _json(run / "eval_noise0_eps0.05.json")
        rows = [line.split(",") for line in (run / "episodes.csv").read_text().splitlines()]
        episode, success = rows[0].index("episode"), rows[0].index("success")
        done = [(int(r[episode]), r[success] in ("1", "True")) for r in rows[1:] if int(r[episode]) < 2000]
        curve = [sum(s for e, s in done if b <= e < b + 250) / 250 for b in bins]
        total = _json(run / "timing.json")["total"]
        lines.append(
            f"| {name} | {greedy['success_rate']:.3f} | {eps['success_rate']:.3f} "
            f"| {greedy['mean_steps_success']:.1f} | {' '.join(f'{c:.2f}' for c in curve)} | {total:.0f} |"
        )
    return "\n".join(lines)


BLOCKS = {
    "results.md": (
        "table3_now", "final_vs_best_now", "wall_time_now",
        "table4_now", "final_vs_best_two_robots_now", "wall_time_two_robots_now",
        "table3", "final_vs_best", "wall_time", "crosscheck",
        "table4", "table5", "final_vs_best_two_robots", "wall_time_two_robots", "workflow_run",
        "table5_now", "workflow_run_now",
    ),
    "findings.md": ("screening", "screening_reuse"),
}  # fmt: skip


@pytest.mark.parametrize("doc, name", [(doc, name) for doc, names in BLOCKS.items() for name in names])
def test_generated_blocks_match_the_committed_runs(doc, name, tmp_path):
    build = {
        "table3_now": lambda: table3_block(tmp_path, TABLE3_NOW, REFERENCE),
        "table4_now": lambda: table4_block(tmp_path, TWO_ROBOTS_NOW, REFERENCE),
        "final_vs_best_two_robots_now": lambda: final_vs_best_block(TWO_ROBOTS_NOW, REFERENCE),
        "wall_time_two_robots_now": lambda: wall_time_block(TWO_ROBOTS_NOW, REFERENCE),
        "table5_now": lambda: table5_block(tmp_path, TABLE5_NOW, REFERENCE),
        "final_vs_best_now": lambda: final_vs_best_block(TABLE3_NOW, REFERENCE),
        "wall_time_now": lambda: wall_time_block(TABLE3_NOW, REFERENCE),
        "table3": lambda: table3_block(tmp_path),
        "table4": lambda: table4_block(tmp_path),
        "table5": lambda: table5_block(tmp_path),
        "final_vs_best": lambda: final_vs_best_block(TABLE3),
        "final_vs_best_two_robots": lambda: final_vs_best_block(TWO_ROBOTS),
        "wall_time": lambda: wall_time_block(TABLE3),
        "wall_time_two_robots": lambda: wall_time_block(TWO_ROBOTS),
        "screening": screening_block,
        "screening_reuse": screening_reuse_block,
        "crosscheck": crosscheck_block,
        "workflow_run": workflow_run_block,
        "workflow_run_now": lambda: workflow_run_block(REFERENCE / "workflow_run"),
    }[name]
    expected = build()
    assert _block(name, doc) == expected, f"docs/{doc} block {name} is stale; it should read:\n{expected}"


def _rates(paths: list[Path]) -> list[float]:
    return [_json(path)["success_rate"] for path in paths]


def _mean_cell(rates: list[float]) -> str:
    """A README cell: mean [95% percentile bootstrap interval over seeds] (per seed)."""
    _, low, high = mean_ci(rates)
    per_seed = ", ".join(f"{r:.3f}" for r in rates)
    return f"{sum(rates) / len(rates):.3f} [{low:.3f}, {high:.3f}] ({per_seed})"


def _run_rates(experiment: str, policy: str = "noise0") -> list[float]:
    return _rates(_run_evals(experiment, policy, REFERENCE))


def _means(rates: list[list[float]]) -> str:
    """A README cell: each list's mean (one per experiment, over its seeds), joined by " / "."""
    return " / ".join(f"{sum(r) / len(r):.3f}" for r in rates)


def readme_numbers() -> list[str]:
    """The cells of the README's "Results at a glance" table (today's default), from the committed files."""
    single = TABLE3_NOW[:3]  # no curriculum, region growing, region growing with eq. 5's state
    two = TABLE5_NOW  # the paper's method and the remedy, beside the pair
    pair = {p: _rates(_q_single_each(p, REFERENCE)) for p in ("noise0", "noise0_eps0.05")}
    cells = [_mean_cell(_run_rates(e)) for e in single]
    cells.append(_means([_run_rates(e, "noise0_eps0.05") for e in single]))
    cells.append(_means([_run_rates(e) for e in TABLE3[2:]]))
    cells += [_mean_cell(_run_rates(e)) for e in two] + [_mean_cell(pair["noise0"])]
    cells.append(_means([_run_rates(e, "noise0_eps0.05") for e in two] + [pair["noise0_eps0.05"]]))
    cells.append(_means([_run_rates(e) for e in ("multi_region", "multi_dqn", "multi_iql", "multi_reuse")]))
    cells.append(" / ".join(f"{_run_rates(e)[0]:.3f}" for e in TABLE4_AS_WRITTEN))
    for e in TABLE5_NOW:  # Table 5: the means over seeds at each sigma
        cells.append(_means([_run_rates(e, f"noise{sigma}") for sigma in SIGMAS]))
    cells.append(_means([_rates(_q_single_each(f"noise{sigma}", REFERENCE)) for sigma in SIGMAS]))
    return cells


def test_readme_results_are_the_committed_runs():
    text = (ROOT / "README.md").read_text()
    missing = [cell for cell in readme_numbers() if f"| {cell} |" not in text]
    assert not missing, f"README.md's results table should hold these cells: {missing}"


def test_findings_quote_the_committed_screening_runs():
    """docs/findings.md's two-robot diagnosis quotes the screening runs' test results."""
    text = (ROOT / "docs" / "findings.md").read_text()
    screening = REFERENCE / "screening"
    for suffix in ("", "_eps0.05"):
        rates = _rates(sorted(screening.glob(f"multi_region_reuse/seed*/eval_noise0{suffix}.json")))
        assert f"{rates[0]:.3f} and {rates[1]:.3f}" in text, (suffix, rates)
    baseline = _rates(sorted(screening.glob("q_single_each/seed*_noise0.json")))
    assert ", ".join(f"{r:.3f}" for r in baseline) + " (seeds 0-2)" in text
