"""The Snakemake workflow: the paper config plans every job; the smoke config runs end to end."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from paper_repro.report import paper_values as pv

ROOT = Path(__file__).resolve().parent.parent
PAPER_JOBS = {  # 10 experiments x 3 seeds (Table 3 with the 2 as written, Table 4 with 1 remedy) and the 5
    "train": 35,  # two-robot as-written ones x seed 0; evaluations: 35 greedy, 35 at epsilon 0.05 (Tables 3
    "evaluate": 106,  # and 4), Table 5's 6 noisy levels x 3 seeds x 2 (the paper's row, the remedy)
    "evaluate_single_on_heavy": 3,  # each seed's Q_single alone on the heavy pallet
    "evaluate_q_single_each": 24,  # Q_single on each robot: 3 seeds x (Table 5's 7 noise levels + epsilon)
    "record": 18,  # 2 episodes of each of 8 methods + 2 more Figure 7 episodes of region + reuse
    "table": 3,  # Tables 3, 4, 5
    "figure": 4,  # Figures 5, 6, the success rates, the noise sweep
    "fig7_sample_paths": 1,
    "report": 1,
    "all": 1,
}


def _workdir(tmp_path: Path) -> Path:
    work = tmp_path / "work"
    shutil.copytree(ROOT / "config", work / "config")
    return work


def _snakemake(work: Path, *args: str, timeout: int = 1200) -> subprocess.CompletedProcess:
    cmd = ["snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(work), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def _planned(output: str) -> dict[str, int]:
    table = output[output.index("Job stats:") :].split("total")[0].splitlines()
    return {
        m.group(1): int(m.group(2)) for line in table if (m := re.match(r"^(\w+)\s+(\d+)$", line.strip()))
    }


def test_paper_config_plans_every_job(tmp_path):
    result = _snakemake(_workdir(tmp_path), "-n", "--cores", "2")
    assert result.returncode == 0, result.stdout + result.stderr
    assert _planned(result.stdout) == PAPER_JOBS


def test_slurm_profile_plans_the_same_jobs(tmp_path):
    profile = ROOT / "profiles" / "slurm"
    result = _snakemake(_workdir(tmp_path), "-n", "--profile", str(profile))
    assert result.returncode == 0, result.stderr + result.stdout
    assert _planned(result.stdout) == PAPER_JOBS


def test_a_bad_config_value_fails_before_any_job_naming_the_key(tmp_path):
    work = _workdir(tmp_path)
    result = _snakemake(work, "-n", "--cores", "1", "--config", "source=elsewhere")
    assert result.returncode != 0 and "key source: 'elsewhere' is not one of" in result.stdout + result.stderr
    assert not (work / "data").exists()


def test_reference_source_plans_no_training_and_uses_the_committed_seeds(tmp_path):
    work = _workdir(tmp_path)
    shutil.copytree(ROOT / "data" / "reference", work / "data" / "reference")
    result = _snakemake(work, "-n", "--cores", "2", "--config", "source=reference")
    assert result.returncode == 0, result.stdout + result.stderr
    planned = _planned(result.stdout)
    assert "train" not in planned and "data/runs/" not in result.stdout
    # Evaluated only where a committed run lacks an evaluation the config asks for, from its model.pt.
    evaluated = re.findall(r"output: data/eval/(\w+)/seed(\d+)_(\S+)\.json", result.stdout)
    runs = [(e, s, policy) for e, s, policy in evaluated if e not in (pv.Q_SINGLE_EACH, pv.SINGLE_ON_HEAVY)]
    assert len(runs) == planned.get("evaluate", 0)
    committed = [ROOT / f"data/reference/{e}/seed{s}/eval_{policy}.json" for e, s, policy in runs]
    assert not any(path.exists() for path in committed)
    # A remedy without a committed run yet is left out (the paper's experiments must all be there).
    remedies = [e for e in ("multi_region_reuse_margin",) if (ROOT / "data/reference" / e / "seed0").exists()]
    assert planned["record"] == PAPER_JOBS["record"] - 2 + 2 * len(remedies) and planned["report"] == 1
    # The Q_single evaluations beyond its experiment are made from the committed networks, on this scene.
    assert planned["evaluate_single_on_heavy"] == 3 and planned["evaluate_q_single_each"] == 24
    assert "data/reference/single_region/seed2/model.pt" in result.stdout


def test_reference_source_without_a_committed_run_names_the_experiment(tmp_path):
    work = _workdir(tmp_path)
    only = Path("data", "reference", "single_region")
    shutil.copytree(ROOT / only, work / only)
    result = _snakemake(work, "-n", "--cores", "1", "--config", "source=reference")
    assert result.returncode != 0
    assert "data/reference/single_none holds no run of seeds [0, 1, 2]" in result.stdout + result.stderr


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    work = _workdir(tmp_path_factory.mktemp("smoke"))
    result = _snakemake(work, "--cores", "2", "--configfile", str(work / "config" / "smoke.yaml"))
    assert result.returncode == 0, result.stderr[-5000:]
    return work


def test_smoke_workflow_writes_the_data_contract(smoke):
    for experiment in (
        "single_none",
        "single_region",
        "multi_iql",
        "multi_dqn",
        "multi_region",
        "multi_reuse",
    ):
        run = smoke / "data" / "runs" / experiment / "seed0"
        assert (run / "model.pt").stat().st_size > 0
        episodes = pd.read_csv(run / "episodes.csv")
        assert len(episodes) == 8 and {"episode", "stage", "epsilon", "psi", "reward", "success"} <= set(
            episodes
        )
        summary = json.loads((smoke / "data" / "eval" / experiment / "seed0_noise0.json").read_text())
        assert {"success_rate", "successes", "episodes", "mean_steps_success", "mean_steps_all",
                "mean_pallet_distance", "mean_robot_distance"} <= set(summary)  # fmt: skip
        assert summary["episodes"] == 10
    for sigma in ("0", "2"):
        assert (smoke / "data" / "eval" / "multi_region_reuse" / f"seed0_noise{sigma}.json").exists()
        each = json.loads(
            (smoke / "data" / "eval" / "q_single_each" / f"seed0_noise{sigma}.json").read_text()
        )
        assert (each["evaluation"], each["experiment"], each["num_robots"]) == (
            "q_single_each", "single_region", 2,
        )  # fmt: skip
    alone = json.loads((smoke / "data" / "eval" / "single_region_heavy" / "seed0_noise0.json").read_text())
    assert (alone["num_robots"], alone["pallet_mass"]) == (1, 0.3)


def test_smoke_tables_figures_and_report(smoke):
    figures = smoke / "figures"
    for n in (3, 4, 5):
        table = pd.read_csv(figures / f"table{n}.csv")
        assert {"mean", "ci_low", "ci_high", "paper", "paper_inside"} <= set(table.columns)
        assert (figures / f"table{n}.md").read_text().strip()
    for name in (
        "fig5_single_reward",
        "fig6_multi_reward",
        "fig7_sample_paths",
        "fig_success_rates",
        "fig_noise",
    ):
        png = (figures / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
        assert (figures / f"{name}.pdf").read_bytes()[:4] == b"%PDF"
    table4 = pd.read_csv(figures / "table4.csv")
    assert list(dict.fromkeys(table4["experiment"]))[-3:] == [
        "multi_region_reuse_margin", "q_single_each", "multi_region_reuse_paper_as_written",
    ]  # fmt: skip  # the paper's five, then the remedy, the baseline, the as-written variant
    assert all(eps == [0.0, 0.05] for eps in table4.groupby("experiment")["epsilon"].apply(list))
    table5 = set(pd.read_csv(figures / "table5.csv")["experiment"])
    assert table5 == {"multi_region_reuse", "multi_region_reuse_margin", "q_single_each"}
    report = (figures / "REPORT.md").read_text()
    assert "One robot, heavy pallet" in report and "| at most 2%" in report
    assert "Table 3" in report and "fig7_sample_paths.png" in report and "Wall time of every rule" in report
    assert "Training runs: wall time" in report and "| multi_iql" in report and "source: train" in report


def test_smoke_recordings_verify(smoke):
    recordings = sorted((smoke / "data" / "recordings").glob("*.rrd"))
    assert len(recordings) == 9  # 1 episode of each of 8 methods (the remedy too) + 1 more Figure 7 episode
    for path in recordings:
        result = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
