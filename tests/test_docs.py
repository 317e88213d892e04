"""Numbers quoted in docs/results.md are the committed runs' numbers: each generated block is rebuilt from
data/reference/ and must match the file (on a mismatch the message holds the block to paste)."""

import json
import re
from pathlib import Path

import pytest

from paper_repro.report import tables

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "data" / "reference"
RESULTS = ROOT / "docs" / "results.md"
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


def _block(name: str) -> str:
    text = RESULTS.read_text()
    match = re.search(rf"<!-- generated: {name} -->\n(.*?)\n<!-- end: {name} -->", text, re.S)
    assert match, f"docs/results.md has no generated block {name!r}"
    return match.group(1).strip()


@pytest.mark.parametrize("name", ["table3", "final_vs_best", "wall_time"])
def test_generated_blocks_match_the_committed_runs(name, tmp_path):
    build = {"table3": lambda: table3_block(tmp_path), "final_vs_best": final_vs_best_block,
             "wall_time": wall_time_block}[name]  # fmt: skip
    expected = build()
    assert _block(name) == expected, f"docs/results.md block {name} is stale; it should read:\n{expected}"
