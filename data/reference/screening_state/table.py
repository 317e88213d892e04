"""The screening tables of issue 25 (docs/findings.md) from the files stored here: one row per run, the
means over seeds, and the networks of the stored floor on the isotropic one (``floor_friction/``).

    python data/reference/screening_state/table.py

The eq. 5 rows are the committed runs of the calibrated default (`data/reference/single_region`, its
`q_single_each` and `single_region_heavy` evaluations) with their anatomy from `baseline/`.
"""

import json
from pathlib import Path

from paper_repro.report.stats import mean_ci

HERE = Path(__file__).resolve().parent
REFERENCE = HERE.parent
COLUMNS = (
    "experiment | seed | greedy | epsilon 0.05 | best validated, greedy | pair, greedy | one robot, heavy "
    "pallet | failed | still | robot at wall (end) | pallet at wall (end) | steps at wall | travel | "
    "pair: failed / both still / pallet moved | training wall time"
)


def _rate(path: Path) -> str:
    return f"{json.loads(path.read_text())['success_rate']:.3f}" if path.exists() else "-"


def _row(
    experiment: str, seed: int, run: Path, pair: Path, heavy: Path, anatomy: Path, pair_anatomy: Path
) -> str:
    a = json.loads(anatomy.read_text())["summary"]
    p = json.loads(pair_anatomy.read_text())["summary"] if pair_anatomy.exists() else None
    pair_cell = f"{p['failed']} / {p['both_still']} / {p['median_pallet_moved']:.2f} m" if p else "-"
    wall_time = json.loads((run / "timing.json").read_text())["total"]
    cells = [
        f"`{experiment}`", str(seed), _rate(run / "eval_noise0.json"),
        _rate(run / "eval_noise0_eps0.05.json"), _rate(run / "eval_best_noise0.json"), _rate(pair),
        _rate(heavy), str(a["failed"]), str(a["still_last_100"]), str(a["robot_wall_end"]),
        str(a["pallet_wall_end"]), f"{a['median_robot_wall_steps']:.0f}", f"{a['median_robot_travel']:.1f} m",
        pair_cell, f"{wall_time:.0f} s",
    ]  # fmt: skip
    return "| " + " | ".join(cells) + " |"


def rows() -> list[str]:
    out = [f"| {COLUMNS} |", "|" + " --- |" * len(COLUMNS.split(" | "))]
    for seed in (0, 1):
        base = HERE / "baseline" / f"single_region_seed{seed}"
        out.append(
            _row(
                "single_region (eq. 5, committed)",
                seed,
                REFERENCE / "single_region" / f"seed{seed}",
                REFERENCE / "q_single_each" / f"seed{seed}_noise0.json",
                REFERENCE / "single_region_heavy" / f"seed{seed}_noise0.json",
                Path(f"{base}_anatomy_noise0.json"),
                Path(f"{base}_anatomy_q_single_each_noise0.json"),
            )  # fmt: skip
        )
    for run in sorted(p for p in HERE.glob("*/seed*") if (p / "anatomy_noise0.json").exists()):
        out.append(
            _row(
                run.parent.name,
                int(run.name[4:]),
                run,
                run / "q_single_each_noise0.json",
                run / "single_on_heavy_noise0.json",
                run / "anatomy_noise0.json",
                run / "anatomy_q_single_each_noise0.json",
            )  # fmt: skip
        )
    return out


def seed_means() -> list[str]:
    """Each experiment run on three or more seeds: the mean over seeds and its 95% percentile-bootstrap
    interval (as in Tables 3-5), greedy, at epsilon 0.05 and for the pair."""
    out = ["| experiment | seeds | greedy | epsilon 0.05 | pair, greedy |", "| --- | --- | --- | --- | --- |"]
    for experiment in sorted(p for p in HERE.iterdir() if len(list(p.glob("seed*/eval_noise0.json"))) >= 3):
        runs = sorted(experiment.glob("seed*"))
        cells = []
        for name in ("eval_noise0.json", "eval_noise0_eps0.05.json", "q_single_each_noise0.json"):
            mean, low, high = mean_ci(json.loads((run / name).read_text())["success_rate"] for run in runs)
            cells.append(f"{mean:.3f} [{low:.3f}, {high:.3f}]")
        out.append(f"| `{experiment.name}` | {len(runs)} | " + " | ".join(cells) + " |")
    return out


def _seeds(paths: list[Path]) -> str:
    return " / ".join(_rate(path) for path in paths)


def floor_rows() -> list[str]:
    """Networks trained on the stored ``axes`` floor, evaluated on it and on the committed isotropic floor
    (``floor_friction/committed``): one robot, the pair, one robot alone on the heavy pallet, seeds 0-2."""
    wide = HERE / "single_region_last_action_add_wide"
    floor = HERE / "floor_friction" / "committed"
    seeds = (0, 1, 2)
    out = [
        "| network | floor | one robot, light pallet (seeds 0 / 1 / 2) | pair, heavy pallet | "
        "one robot alone, heavy pallet |",
        "| --- | --- | --- | --- | --- |",
    ]
    eq5 = [REFERENCE / "single_region" / f"seed{k}" for k in seeds]
    out.append("| eq. 5 (`single_region`, committed) | square | " + " | ".join([
        _seeds([run / "eval_noise0.json" for run in eq5]),
        _seeds([REFERENCE / "q_single_each" / f"seed{k}_noise0.json" for k in seeds]),
        _seeds([REFERENCE / "single_region_heavy" / f"seed{k}_noise0.json" for k in seeds]),
    ]) + " |")  # fmt: skip
    out.append(
        "| eq. 5 | isotropic | - | "
        + _seeds([floor / f"eq5_{k}" / "q_single_each_isotropic.json" for k in seeds])
        + " | - |"
    )
    out.append("| previous action, penalty added, 256 wide | square | " + " | ".join(
        _seeds([wide / f"seed{k}" / name for k in seeds])
        for name in ("eval_noise0.json", "q_single_each_noise0.json", "single_on_heavy_noise0.json")
    ) + " |")  # fmt: skip
    out.append("| the same | isotropic | " + " | ".join(
        _seeds([floor / f"wide{k}" / name for k in seeds])
        for name in ("eval_isotropic.json", "q_single_each_isotropic.json", "single_on_heavy_isotropic.json")
    ) + " |")  # fmt: skip
    return out


if __name__ == "__main__":
    print("\n".join(rows()))
    print()
    print("\n".join(seed_means()))
    print()
    print("\n".join(floor_rows()))
