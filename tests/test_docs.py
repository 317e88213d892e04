"""Numbers quoted in docs/results.md are the committed runs' numbers: each generated block is rebuilt from
data/reference/ and must match the file (on a mismatch the message holds the block to paste)."""

import json
import re
from pathlib import Path

import pytest

from paper_repro.report import tables
from paper_repro.report.stats import mean_ci

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "data" / "reference"
TABLE3 = ["single_none", "single_region", "single_none_paper_as_written", "single_region_paper_as_written"]


def seeds(experiment: str) -> list[int]:
    """The committed seeds of an experiment (what the workflow's reference mode uses)."""
    return sorted(
        int(p.parent.name.removeprefix("seed")) for p in (REFERENCE / experiment).glob("seed*/model.pt")
    )


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def table3_block(tmp_path: Path) -> str:
    """figures/table3.md as the workflow writes it in reference mode (greedy and epsilon 0.05)."""
    evals = {
        e: [
            REFERENCE / e / f"seed{s}" / f"eval_noise0{eps}.json"
            for s in seeds(e)
            for eps in ("", "_eps0.05")
        ]
        for e in TABLE3
    }
    _, md = tables.write_table(tables.table3(evals), tmp_path / "table3")
    return md.read_text().strip()


def final_vs_best_block() -> str:
    """Per run: the final network (model.pt) and the best validated one (model_best.pt) on the test starts."""
    lines = [
        "| experiment | seed | final network, greedy | final, epsilon 0.05 | best validation (episode) "
        "| best validated network, greedy | median action gap, final |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in TABLE3:
        for s in seeds(e):
            run = REFERENCE / e / f"seed{s}"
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


def wall_time_block() -> str:
    """Per run: wall time and its split (timing.json)."""
    lines = [
        "| experiment | seed | wall time, s | simulation | gradient steps | validation | other |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in TABLE3:
        for s in seeds(e):
            t = _json(REFERENCE / e / f"seed{s}" / "timing.json")
            total = t["total"]
            other = total - t["simulation"] - t["updates"] - t["evaluation"]
            shares = [100 * v / total for v in (t["simulation"], t["updates"], t["evaluation"], other)]
            lines.append(f"| {e} | {s} | {total:.0f} | " + " | ".join(f"{v:.1f}%" for v in shares) + " |")
    return "\n".join(lines)


def _block(name: str, doc: str = "results.md") -> str:
    text = (ROOT / "docs" / doc).read_text()
    match = re.search(rf"<!-- generated: {name} -->\n(.*?)\n<!-- end: {name} -->", text, re.S)
    assert match, f"docs/{doc} has no generated block {name!r}"
    return match.group(1).strip()


def screening_block() -> str:
    """Every two-robot screening run (data/reference/screening/): its test results and wall time."""
    lines = [
        "| experiment | seed | final network, greedy | final, epsilon 0.05 | best validated network, greedy "
        "| validation (episodes 400, 800, ..., 4000) | wall time, s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for run in sorted((REFERENCE / "screening").glob("*/seed*/model.pt")):
        run = run.parent
        rates = [
            _json(run / f"{name}.json")["success_rate"] for name in ("eval_noise0", "eval_noise0_eps0.05")
        ]
        best = _json(run / "eval_best_noise0.json")["success_rate"]
        evals = [line.split(",")[2] for line in (run / "evals.csv").read_text().splitlines()[1:]]
        total = _json(run / "timing.json")["total"]
        seed = run.name.removeprefix("seed")
        validation = " ".join(f"{float(v):.2f}" for v in evals)
        lines.append(
            f"| {run.parent.name} | {seed} | {rates[0]:.3f} | {rates[1]:.3f} | {best:.3f} | {validation} "
            f"| {total:.0f} |"
        )
    for greedy in sorted((REFERENCE / "screening" / "q_single_each").glob("seed*_noise0.json")):
        eps = greedy.with_name(greedy.stem + "_eps0.05.json")
        rates = [_json(path)["success_rate"] for path in (greedy, eps)]
        seed = greedy.name.removeprefix("seed").split("_")[0]
        lines.append(
            f"| q_single_each (no training) | {seed} | {rates[0]:.3f} | {rates[1]:.3f} | n/a | n/a | n/a |"
        )
    return "\n".join(lines)


def crosscheck_block() -> str:
    """Stable-Baselines3's DQN (data/reference/crosscheck/) beside ours, seed 0: test results, learning
    curve (training success per 250 episodes), wall time."""
    runs = {
        "ours (`single_region`)": REFERENCE / "single_region" / "seed0",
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
    "results.md": ("table3", "final_vs_best", "wall_time", "crosscheck"),
    "findings.md": ("screening",),
}


@pytest.mark.parametrize("doc, name", [(doc, name) for doc, names in BLOCKS.items() for name in names])
def test_generated_blocks_match_the_committed_runs(doc, name, tmp_path):
    build = {"table3": lambda: table3_block(tmp_path), "final_vs_best": final_vs_best_block,
             "wall_time": wall_time_block, "screening": screening_block,
             "crosscheck": crosscheck_block}[name]  # fmt: skip
    expected = build()
    assert _block(name, doc) == expected, f"docs/{doc} block {name} is stale; it should read:\n{expected}"


def _rates(paths: list[Path]) -> list[float]:
    return [_json(path)["success_rate"] for path in paths]


def readme_numbers() -> list[str]:
    """The cells of the README's "Results at a glance" table, from the committed files."""
    cells = []
    for e in ("single_none", "single_region"):
        rates = _rates([REFERENCE / e / f"seed{s}" / "eval_noise0.json" for s in seeds(e)])
        _, low, high = mean_ci(rates)
        per_seed = ", ".join(f"{r:.3f}" for r in rates)
        cells.append(f"{sum(rates) / len(rates):.3f} [{low:.3f}, {high:.3f}] ({per_seed})")
    for suffix, name in (("_eps0.05", ""), ("", "_paper_as_written")):
        means = [
            sum(rates) / len(rates)
            for e in ("single_none", "single_region")
            for rates in [
                _rates(
                    [REFERENCE / f"{e}{name}" / f"seed{s}" / f"eval_noise0{suffix}.json" for s in seeds(e)]
                )
            ]
        ]
        cells.append(f"{means[0]:.3f} / {means[1]:.3f}")
    screening = REFERENCE / "screening"
    for e in ("multi_region_reuse", "multi_region_reuse_margin"):
        reuse = _rates(sorted(screening.glob(f"{e}/seed*/eval_noise0.json")))
        cells.append(", ".join(f"{r:.3f}" for r in reuse) + " (seeds 0, 1; screening)")
    cells.append(
        ", ".join(f"{r:.3f}" for r in _rates(sorted(screening.glob("q_single_each/seed*_noise0.json"))))
    )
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
