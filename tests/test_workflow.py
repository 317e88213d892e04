"""The Snakemake workflow: the paper config plans every job; the smoke config runs end to end."""

import json
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from paper_repro.report import docs
from paper_repro.report import paper_values as pv

ROOT = Path(__file__).resolve().parent.parent
PAPER_JOBS = {  # 12 experiments x 3 seeds (Table 3 with eq. 5's state and the 2 as written, Table 4 with
    "train": 41,  # 2 remedies) and the 5 two-robot as-written ones x seed 0; one evaluation job per network:
    "evaluate": 32,  # greedy and at epsilon 0.05 (Tables 3 and 4), and for Table 5's 3 x 3 networks the 6
    "evaluate_noise_sweep": 9,  # noisy levels
    "evaluate_single_on_heavy": 3,  # each seed's Q_single alone on the heavy pallet
    "evaluate_q_single_each": 3,  # Q_single on each robot, per seed: Table 5's 7 noise levels + epsilon
    "record": 7,  # one job per method (its 2 episodes) but the two Figure 7 draws (region + reuse and the
    # jump-start remedy), whose Figure 7 job records their 4 each
    "table": 3,  # Tables 3, 4, 5
    "figure": 4,  # Figures 5, 6, the success rates, the noise sweep
    "fig7_sample_paths": 1,
    "report": 1,
    "anatomy": 41,  # the failures' anatomy of every trained network
    "anatomy_q_single_each": 3,  # and of each seed's Q_single on each robot
    "cooperation": 26,  # where the two robots push, every two-robot network
    "cooperation_q_single_each": 3,
    "all": 1,
}
SCREEN_JOBS = {  # config screening: 62 runs listed, 2 Q_single runs of the remedies screen (seeds 0-1)
    "train_screen": 65,  # listed by none, and the state screen's 3 x 256 one that the residual screen
    "evaluate_screen": 65,  # reuses; each evaluated with its anatomy, a one-robot run also as a pair,
    "evaluate_screen_pair": 30,  # a two-robot one with where its robots push
    "cooperation_screen": 35,
    "evaluate_screen_noise": 24,  # the cooperation screen's twelve runs at sigma 0.5 and 1
    "train": 2,  # their Q_single: the workflow's single_region seeds 0-1, and the workflow's pairs they face
    "evaluate_q_single_each": 2,
    "screen_table": 4,
    "screening": 1,
}
MANY_ROBOT_JOBS = {  # config many_robots, N = 3 and 4: the probes of N - 1 robots against N's pallet, and
    "probe_team": 2,  # the Q_single teams of N - 1 and N robots of each seed (3) on it
    "evaluate_team": 12,
    "train": 15,  # those Q_singles, and the two-robot runs the figure draws (paper's method, remedies, IQL)
    "evaluate": 6,  # Q_single's and IQL's greedy evaluations (the others' come from their noise sweeps)
    "evaluate_noise_sweep": 9,
    "evaluate_q_single_each": 3,  # the pair
    "train_team": 20,  # many_robots.experiments (N = 3: the method 3, its strong-pull screen 1, VDN 3,
    "evaluate_team_run": 20,  # IQL 3, joint 1, and 4 with Table 2's updates; N = 4: 3 + 1 + 1)
    "record_team_run": 1,  # many_robots.record: the four robots' method, seed 0
    "figure_many_robots": 1,  # success against N
    "many_robots": 1,
}
# The committed runs of today's default (config/extensions.yaml's reference_dir): every one committed, as
# data/reference stores them (model.pt a symlink, the per-episode tables compressed).
REFERENCE = "data/reference"
REFERENCE_CONFIG = ("--config", "source=reference")
CONDITIONS = {
    "evaluate": 2,
    "evaluate_noise_sweep": 8,
    "evaluate_q_single_each": 8,
    "evaluate_single_on_heavy": 1,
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


def _jobs(output: str) -> list[dict]:
    """Every job of a dry run: its rule, inputs, outputs and priority (0 where none is printed)."""
    jobs = []
    for match in re.finditer(r"^rule (\w+):\n((?:    .*\n)*)", output, re.MULTILINE):
        fields = dict(re.findall(r"^    (\w+): (.*)$", match.group(2), re.MULTILINE))
        files = {key: fields[key].split(", ") if key in fields else [] for key in ("input", "output")}
        jobs.append({"rule": match.group(1), **files, "priority": int(fields.get("priority", 0))})
    return jobs


def _evaluations(jobs: list[dict]) -> dict[tuple[str, str], dict]:
    """The evaluation jobs by what they evaluate, (evaluation, seed): exactly one job for each."""
    evaluations = [job for job in jobs if job["rule"].startswith("evaluate")]
    by_network = {
        re.match(r"data/eval/(\w+)/seed(\d+)_", job["output"][0]).groups(): job for job in evaluations
    }
    assert len(by_network) == len(evaluations)
    return by_network


def _committed(path: str) -> Path:
    """Where REFERENCE holds an evaluation the workflow writes to data/eval/: a run's in its run directory,
    the Q_single baselines' in REFERENCE/{evaluation}/ under the same name."""
    evaluation, seed, policy = re.match(r"data/eval/(\w+)/seed(\d+)_(\S+)\.json$", path).groups()
    if evaluation in (pv.Q_SINGLE_EACH, pv.SINGLE_ON_HEAVY):
        return Path(f"{REFERENCE}/{evaluation}/seed{seed}_{policy}.json")
    return Path(f"{REFERENCE}/{evaluation}/seed{seed}/eval_{policy}.json")


def _copy_reference(work: Path) -> Path:
    """The committed runs and evaluations the workflow reads, copied into ``work`` as they are stored
    (symlinks kept); the screenings, archives and records it does not read are left out."""
    reference = work / REFERENCE
    unread = ("screening*", "archive", "crosscheck", "heavy_pallet_scene", "workflow_run")
    shutil.copytree(ROOT / REFERENCE, reference, symlinks=True, ignore=shutil.ignore_patterns(*unread))
    return reference


@pytest.fixture(scope="module")
def paper_plan(tmp_path_factory):
    result = _snakemake(_workdir(tmp_path_factory.mktemp("paper")), "-n", "--cores", "2")
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_paper_config_plans_every_job(paper_plan):
    assert _planned(paper_plan) == PAPER_JOBS
    # One evaluation job per network (and per baseline and seed) writes all of its conditions' files.
    for job in _evaluations(_jobs(paper_plan)).values():
        assert len(job["output"]) == 2 * CONDITIONS[job["rule"]]  # a JSON and a CSV each


def test_trainings_run_before_evaluations_and_recordings(paper_plan):
    jobs = _jobs(paper_plan)
    train = {job["priority"] for job in jobs if job["rule"] == "train"}
    others = {job["priority"] for job in jobs if job["rule"] != "train"}
    assert len(train) == 1 and min(train) > max(others)


def test_figure_7_draws_the_papers_method_and_the_chosen_remedy_and_records_both(paper_plan):
    (job,) = [job for job in _jobs(paper_plan) if job["rule"] == "fig7_sample_paths"]
    drawn = ["multi_region_reuse", "multi_region_reuse_residual_centred_l2_jump_start"]
    assert job["input"] == [f"data/runs/{e}/seed0/model.pt" for e in drawn]
    assert sorted(p for p in job["output"] if p.endswith(".rrd")) == sorted(
        f"data/recordings/{e}_seed0_ep{k}.rrd" for e in drawn for k in range(4)
    )
    recorded = {p for job in _jobs(paper_plan) if job["rule"] == "record" for p in job["output"]}
    assert not any(e in Path(p).name for e in drawn[1:] for p in recorded)  # each recording made once


def test_figure_7_of_a_method_outside_table_4_is_refused_naming_the_key(tmp_path):
    work = _workdir(tmp_path)
    (work / "fig7.yaml").write_text("workflow:\n  fig7_experiments: [single_region]\n")
    result = _snakemake(work, "-n", "--cores", "1", "--configfile", str(work / "fig7.yaml"))
    assert result.returncode != 0
    refused = "workflow.fig7_experiments: ['single_region'] not among Table 4's rows"
    assert refused in result.stdout + result.stderr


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


def test_reference_source_reads_the_committed_evaluations_and_evaluates_only_what_they_lack(tmp_path):
    work = _workdir(tmp_path)
    reference = _copy_reference(work)
    result = _snakemake(work, "-n", "--cores", "2", *REFERENCE_CONFIG)
    assert result.returncode == 0, result.stdout + result.stderr
    planned = _planned(result.stdout)
    assert "train" not in planned and "data/runs/" not in result.stdout
    # Every evaluation and analysis the tables and REPORT.md read is committed: none is made again.
    assert not any(rule.startswith(("evaluate", "anatomy", "cooperation")) for rule in planned)
    assert "data/eval/" not in result.stdout
    assert planned["record"] == PAPER_JOBS["record"] and planned["report"] == 1
    # Without some committed evaluations: one job per network that lacks any, from its committed model.pt.
    (reference / pv.Q_SINGLE_EACH / "seed1_noise2.json").unlink()
    shutil.rmtree(reference / pv.SINGLE_ON_HEAVY)
    (reference / "multi_dqn" / "seed2" / "eval_noise0_eps0.05.json").unlink()
    result = _snakemake(work, "-n", "--cores", "2", *REFERENCE_CONFIG)
    assert result.returncode == 0, result.stdout + result.stderr
    evaluations = _evaluations(_jobs(result.stdout))
    assert sorted(evaluations) == [
        ("multi_dqn", "2"), (pv.Q_SINGLE_EACH, "1"), *((pv.SINGLE_ON_HEAVY, s) for s in "012"),
    ]  # fmt: skip
    assert evaluations["multi_dqn", "2"]["input"] == [f"{REFERENCE}/multi_dqn/seed2/model.pt"]
    assert evaluations[pv.Q_SINGLE_EACH, "1"]["input"] == [f"{REFERENCE}/single_region/seed1/model.pt"]
    for job in evaluations.values():  # each makes a file that data/reference lacks
        outputs = [path for path in job["output"] if path.endswith(".json")]
        assert not all((work / _committed(path)).exists() for path in outputs)
    table4 = next(job for job in _jobs(result.stdout) if job["output"][0] == "figures/table4.csv")
    assert "data/eval/multi_dqn/seed2_noise0_eps0.05.json" in table4["input"]
    assert f"{REFERENCE}/multi_dqn/seed2/eval_noise0.json" in table4["input"]


def test_reference_source_without_a_committed_run_names_the_experiment(tmp_path):
    work = _workdir(tmp_path)
    only = Path(REFERENCE, "single_region")
    shutil.copytree(ROOT / only, work / only, symlinks=True)
    result = _snakemake(work, "-n", "--cores", "1", "--config", "source=reference")
    assert result.returncode != 0
    assert "data/reference/single_none holds no run of seeds [0, 1, 2]" in result.stdout + result.stderr


def test_the_screens_plan_every_committed_run(tmp_path):
    result = _snakemake(_workdir(tmp_path), "-n", "--cores", "2", "screening")
    assert result.returncode == 0, result.stdout + result.stderr
    assert _planned(result.stdout) == SCREEN_JOBS
    trained = {
        job["output"][0].removesuffix("/model.pt")
        for job in _jobs(result.stdout)
        if job["rule"] == "train_screen"
    }
    committed = {
        str(p.parent.relative_to(ROOT / REFERENCE))
        for p in (ROOT / REFERENCE).glob("screening*/*/seed*/config.json")
    }
    assert committed <= {
        path.removeprefix("data/screens/") for path in trained
    }  # every committed run a target


def test_the_many_robots_target_plans_each_pallets_probes_and_teams(tmp_path):
    result = _snakemake(_workdir(tmp_path), "-n", "--cores", "2", "many_robots")
    assert result.returncode == 0, result.stdout + result.stderr
    assert _planned(result.stdout) == MANY_ROBOT_JOBS
    outputs = {out for job in _jobs(result.stdout) for out in job["output"]}
    assert {
        "data/many_robots/probes_2robots_pallet_for3.json",
        "data/many_robots/probes_3robots_pallet_for4.json",
    } <= outputs
    for robots, pallet_for in ((2, 3), (3, 3), (3, 4), (4, 4)):
        for seed in (0, 1, 2):
            stem = f"data/many_robots/q_single_team/{robots}robots_pallet_for{pallet_for}/seed{seed}"
            assert {f"{stem}_noise0.json", f"{stem}_noise0_eps0.05.json"} <= outputs
    for seed in (0, 1, 2):
        run = f"data/many_robots/runs/four_robots_residual_pairs_jump_start_m2000_l50/seed{seed}"
        stem = f"{run}/eval"
        assert {f"{stem}_noise0.json", f"{stem}_noise0_eps0.05.json", f"{stem}_best_noise0.json"} <= outputs
        assert f"{run}/model.pt" in outputs
    assert {
        "data/recordings/many_robots/four_robots_residual_pairs_jump_start_m2000_l50_seed0_ep0.rrd",
        "figures/many_robots.png",
    } <= outputs


def test_reference_source_draws_many_robots_from_the_committed_files(tmp_path):
    """With source=reference the target many_robots evaluates nothing: the probes, teams and runs are the
    committed ones; the figure of success against N is drawn and the recorded run's committed model
    re-simulated into its recordings."""
    work = _workdir(tmp_path)
    shutil.copytree(ROOT / REFERENCE, work / REFERENCE, symlinks=True)
    result = _snakemake(work, "--cores", "1", "many_robots", *REFERENCE_CONFIG)
    assert result.returncode == 0, result.stdout + result.stderr
    planned = {"record_team_run": 1, "figure_many_robots": 1, "many_robots": 1}
    assert _planned(result.stdout + result.stderr) == planned
    assert (work / "figures" / "many_robots.png").read_bytes().startswith(b"\x89PNG")
    recordings = sorted((work / "data" / "recordings" / "many_robots").glob("*.rrd"))
    assert [p.name for p in recordings] == [
        f"four_robots_residual_pairs_jump_start_m2000_l50_seed0_ep{k}.rrd" for k in (0, 1)
    ]
    assert all(p.read_bytes().startswith(b"RRF2") for p in recordings)  # rerun's file header
    assert not (work / "data" / "many_robots").exists()


def test_reference_source_tables_the_committed_screens_without_training(tmp_path):
    work = _workdir(tmp_path)
    shutil.copytree(ROOT / REFERENCE, work / REFERENCE, symlinks=True)
    result = _snakemake(work, "--cores", "1", "screening", *REFERENCE_CONFIG)
    assert result.returncode == 0, result.stdout + result.stderr
    assert not (work / "data" / "screens").exists()
    remedies = (work / "figures" / "screens" / "remedies.md").read_text().strip()
    assert remedies == docs.blocks(ROOT)["remedies_screen"]()  # the table docs/policy_reuse.md shows
    residual = (work / "figures" / "screens" / "residual.md").read_text().strip()
    assert docs.blocks(ROOT)["residual_screen"]().startswith(residual)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    work = _workdir(tmp_path_factory.mktemp("smoke"))
    smoke_config = str(work / "config" / "smoke.yaml")
    result = _snakemake(work, "--cores", "2", "all", "screening", "--configfile", smoke_config)
    assert result.returncode == 0, result.stderr[-5000:]
    return work


def test_smoke_screens_train_evaluate_and_table_their_runs(smoke):
    screens = (
        ("state", 1),
        ("remedies", 2),
        ("residual", 2),
        ("cooperation", 2),
    )  # a two-robot run, its pair
    for screen, rows in screens:
        lines = (smoke / "figures" / "screens" / f"{screen}.md").read_text().splitlines()
        assert len(lines) == 2 + rows and all(" - " not in line for line in lines[2:]), lines
    run = smoke / "data" / "screens" / "screening_reuse"
    run = run / "multi_region_reuse_residual_centred_l2_last_action_add_deep_isotropic" / "seed0"
    stored = json.loads((run / "config.json").read_text())["experiment"]
    assert stored["state"] == "last_action" and stored["floor_friction"] == "isotropic"  # as it ran
    assert stored["hidden"] == [64, 64] and stored["episodes"] == 8  # the screens' default, smoke-sized
    reused = json.loads((run / "config.json").read_text())["reuse_from"]
    assert reused.endswith("data/screens/screening_state/single_region_last_action_add_deep_isotropic/seed0")
    for name in ("eval_noise0", "eval_noise0_eps0.05", "eval_best_noise0"):
        assert json.loads((run / f"{name}.json").read_text())["episodes"] == 10
    assert json.loads((run / "anatomy_noise0.json").read_text())["summary"]["failed"] >= 0
    # on today's default: the workflow's own Q_single, R's frames with the pallet's yaw and the partner
    run = smoke / "data" / "screens" / "screening_cooperation"
    run = run / "multi_region_reuse_residual_centred_l2_pallet_yaw_partner" / "seed0"
    config = json.loads((run / "config.json").read_text())
    assert config["experiment"]["state"] == "last_action_pallet_yaw_partner"
    assert config["reuse_from"].endswith("data/runs/single_region/seed0")
    assert json.loads((run / "eval_noise2.json").read_text())["episodes"] == 10
    assert len(json.loads((run / "cooperation_noise0.json").read_text())["episodes"]) == 10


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
    remedies = ["multi_region_reuse_residual_centred_l2", "multi_region_reuse_residual_centred_l2_jump_start"]
    assert list(dict.fromkeys(table4["experiment"]))[-4:] == [
        *remedies, "q_single_each", "multi_region_reuse_paper_as_written",
    ]  # fmt: skip  # the paper's five, then the remedies, the baseline, the as-written variant
    assert all(eps == [0.0, 0.05] for eps in table4.groupby("experiment")["epsilon"].apply(list))
    table5 = set(pd.read_csv(figures / "table5.csv")["experiment"])
    assert table5 == {"multi_region_reuse", *remedies, "q_single_each"}
    report = (figures / "REPORT.md").read_text()
    assert "One robot, heavy pallet" in report and "| at most 2%" in report
    assert "Table 3" in report and "fig7_sample_paths.png" in report and "Wall time of every rule" in report
    assert "Training runs: wall time" in report and "| multi_iql" in report and "source: train" in report


def test_smoke_recordings_verify(smoke):
    recordings = sorted((smoke / "data" / "recordings").glob("*.rrd"))
    assert len(recordings) == 11  # 1 episode of each of 9 methods (both remedies) + 1 more of Figure 7's 2
    for path in recordings:
        result = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr


def test_snakemakes_report_of_the_smoke_run(smoke, tmp_path):
    """`snakemake --report`: the outputs marked report() (tables, figures, REPORT.md) with their captions."""
    report = tmp_path / "report.zip"
    result = _snakemake(smoke, "--configfile", str(smoke / "config" / "smoke.yaml"), "--report", str(report))
    assert result.returncode == 0, result.stdout + result.stderr
    with zipfile.ZipFile(report) as archive:
        names = {Path(name).name for name in archive.namelist()}
        html = archive.read("report/report.html").decode()
    figures = [
        "fig5_single_reward",
        "fig6_multi_reward",
        "fig7_sample_paths",
        "fig_success_rates",
        "fig_noise",
    ]
    tables = [f"table{n}.csv" for n in (3, 4, 5)]
    assert names == {"report.html", "REPORT.md", *tables, *(f"{figure}.png" for figure in figures)}
    assert "Figure 7: sample paths of region growing + policy reuse beside the chosen remedy" in html
