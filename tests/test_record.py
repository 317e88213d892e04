"""Recorded sample paths: traces replay the evaluation's episodes exactly; recordings are valid .rrd files."""

import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from paper_repro import rules
from paper_repro.config import load_experiment
from paper_repro.report import figures, report
from paper_repro.run.evaluate import TEST_SEED, evaluate_run, fixed_starts
from paper_repro.run.record import Trajectory, record, record_run, trace_episodes
from paper_repro.run.train import train

TINY = {
    "episodes": 4,
    "max_steps": 15,
    "iterations": 5,
    "num_envs": 2,
    "batch_size": 16,
    "eval_every": 4,
    "eval_episodes": 2,
    "checkpoint_every": 4,
}


def _train(tmp_path_factory, name):
    experiment = load_experiment("config/extensions.yaml", name, TINY)
    return train(experiment, 0, tmp_path_factory.mktemp(name), device="cpu", quiet=True, nthread=1)


@pytest.fixture(scope="module")
def single_run(tmp_path_factory):
    return _train(tmp_path_factory, "single_region")


@pytest.fixture(scope="module")
def multi_run(tmp_path_factory):
    return _train(tmp_path_factory, "multi_dqn")


def _evaluation_rows(run, tmp_path, total, noise, epsilon):
    out = tmp_path / "eval.json"
    evaluate_run(run, episodes=total, noise=noise, out=out, epsilon=epsilon, nthread=1)
    return pd.read_csv(out.with_suffix(".csv")).set_index("episode")


def _path_length(xy):
    return np.linalg.norm(np.diff(xy, axis=0), axis=-1).sum(axis=0)


@pytest.mark.parametrize(
    "which, total, noise, epsilon, nthread",
    [
        ("single_run", 200, 0.0, None, 1),
        ("single_run", 200, 0.2, 0.3, 2),  # noise and exploration streams; threads do not matter
        ("multi_run", 200, 0.1, 0.2, 1),
        ("multi_run", 7, 0.0, None, 1),  # a smaller evaluation has other starts: `total` selects them
    ],
)
def test_a_trace_is_the_evaluations_episode(request, tmp_path, which, total, noise, epsilon, nthread):
    run = request.getfixturevalue(which)
    rows = _evaluation_rows(run, tmp_path, total, noise, epsilon)
    episodes = [total - 1, 0, 3]
    traces = trace_episodes(run, episodes, noise=noise, epsilon=epsilon, total=total, nthread=nthread)
    assert [t.episode for t in traces] == episodes
    num_robots = 1 if which == "single_run" else 2
    starts = fixed_starts(num_robots, total, 4, 4, TEST_SEED)
    for t in traces:
        row = rows.loc[t.episode]
        assert t.experiment == ("single_region" if which == "single_run" else "multi_dqn") and t.seed == 0
        assert t.steps == row["steps"] and t.reward.shape == (t.steps,)
        assert t.robot_poses.shape == (t.steps + 1, num_robots, 3) and t.pallet_pose.shape == (t.steps + 1, 3)
        assert t.total_reward == pytest.approx(row["reward"], abs=1e-9)
        assert t.success == bool(row["success"]) == bool(rules.success(t.pallet_pose[-1]))
        assert _path_length(t.pallet_pose[:, :2]) == pytest.approx(row["pallet_distance"], abs=1e-9)
        robot_distance = _path_length(t.robot_poses[..., :2]).mean()
        assert robot_distance == pytest.approx(row["robot_distance"], abs=1e-9)
        np.testing.assert_array_equal(t.robot_poses[0], starts[0][t.episode])
        np.testing.assert_array_equal(t.pallet_pose[0], starts[1][t.episode])
        assert t.sim_time[-1] == pytest.approx(t.steps * t.control_period)


def test_a_trace_of_q_single_on_each_robot_is_that_evaluations_episode(single_run, tmp_path):
    out = tmp_path / "pair.json"
    evaluate_run(single_run, episodes=20, out=out, nthread=1, pallet_mass=0.3, num_robots=2)
    rows = pd.read_csv(out.with_suffix(".csv")).set_index("episode")
    traces = trace_episodes(single_run, [19, 4], total=20, nthread=1, pallet_mass=0.3, num_robots=2)
    for t in traces:
        assert t.robot_poses.shape == (t.steps + 1, 2, 3) and t.steps == rows.loc[t.episode, "steps"]
        assert t.total_reward == pytest.approx(rows.loc[t.episode, "reward"], abs=1e-9)
        assert _path_length(t.pallet_pose[:, :2]) == pytest.approx(
            rows.loc[t.episode, "pallet_distance"], abs=1e-9
        )


def test_a_recording_and_the_sample_paths_of_a_four_robot_team(single_run, tmp_path):
    """A one-robot run's Q_single on each of four robots and the four robots' pallet: recorded, and drawn
    with a path for each robot."""
    (path,) = record_run(single_run, [3], tmp_path, total=8, pallet_mass=1.0, num_robots=4)
    assert path == tmp_path / "single_region_4robots_seed0_ep3.rrd" and path.stat().st_size > 0
    (trace,) = trace_episodes(single_run, [3], total=8, pallet_mass=1.0, num_robots=4)
    assert trace.num_robots == 4 and trace.robot_poses.shape[1:] == (4, 3)
    drawn = figures.fig7_sample_paths([[trace]], tmp_path / "paths")
    assert all(p.is_file() and p.stat().st_size > 0 for p in drawn)
    _verify(path)


def test_traces_are_deterministic_and_read_only(single_run):
    a, b = trace_episodes(single_run, [5], total=10, nthread=1), trace_episodes(single_run, [5], total=10)
    np.testing.assert_array_equal(a[0].robot_poses, b[0].robot_poses)
    np.testing.assert_array_equal(a[0].reward, b[0].reward)
    with pytest.raises(ValueError):
        a[0].pallet_pose[0, 0] = 1.0
    with pytest.raises(AttributeError):
        a[0].success = True


def _verify(path):
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("the rerun CLI is not on PATH")
    result = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.parametrize("which", ["single_run", "multi_run"])
def test_record_run_writes_valid_recordings(request, tmp_path, which):
    run = request.getfixturevalue(which)
    out_dir = tmp_path / "recordings"
    paths = record_run(run, [0, 2], out_dir, total=20, noise=0.05)
    name = "single_region" if which == "single_run" else "multi_dqn"
    assert paths == [out_dir / f"{name}_seed0_ep0.rrd", out_dir / f"{name}_seed0_ep2.rrd"]
    for path in paths:
        assert path.is_file() and path.stat().st_size > 0
        _verify(path)


def _same_recording(a, b, tmp_path) -> bool:
    """The same data in two .rrd files: compacted first (how rows are split into chunks depends on timing),
    then compared in any order (rerun ignores log_time)."""
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("the rerun CLI is not on PATH")
    compacted = [tmp_path / f"compacted_{i}.rrd" for i in range(2)]
    for path, out in zip((a, b), compacted, strict=True):
        optimize = [rerun, "rrd", "optimize", "--max-rows", "1000000", "--max-size", "1GiB", str(path)]
        subprocess.run([*optimize, "-o", str(out)], capture_output=True, check=True, timeout=60)
    compare = [rerun, "rrd", "compare", "--unordered", *map(str, compacted)]
    return subprocess.run(compare, capture_output=True, timeout=60).returncode == 0


def test_fig7_records_its_episodes_as_record_run_does(multi_run, single_run, tmp_path):
    """The workflow's Figure 7 job draws the same episodes of each run, a row each, and also writes the
    recordings of every run, from the same traces."""
    out_dir = tmp_path / "with_fig7"
    paths = report.build(
        "fig7", [], tmp_path / "fig7", runs=[str(multi_run), str(single_run)], episodes=[2, 0], total=20,
        record_dir=out_dir, record_episodes=[0, 1],
    )  # fmt: skip
    assert paths == [tmp_path / "fig7.png", tmp_path / "fig7.pdf"] + [
        out_dir / f"{name}_seed0_ep{k}.rrd" for name in ("multi_dqn", "single_region") for k in (0, 1)
    ]
    for run, recorded in ((multi_run, paths[2:4]), (single_run, paths[4:])):
        alone = record_run(run, [1, 0], tmp_path / "alone", total=20)
        for path in recorded:
            assert _same_recording(path, tmp_path / "alone" / path.name, tmp_path)
    assert not _same_recording(*alone, tmp_path)  # two episodes differ
    with pytest.raises(ValueError, match="--record needs --record-dir"):
        report.build("fig7", [], tmp_path / "x", runs=[str(multi_run)], total=20, record_episodes=[0])
    with pytest.raises(ValueError, match="needs --run"):
        report.build("fig7", [], tmp_path / "x", total=20)


def test_record_writes_any_trajectory(tmp_path):
    steps = 4
    poses = np.zeros((steps + 1, 2, 3))
    poses[:, :, 0] = np.linspace(0, 1, steps + 1)[:, None]
    trajectory = Trajectory(
        "multi_dqn", 3, 11, 0.2, poses, np.tile([1.0, 0.0, 0.3], (steps + 1, 1)), np.full(steps, 0.01), False
    )
    assert trajectory.name == "multi_dqn_seed3_ep11"
    path = record(trajectory, tmp_path / "sub" / "x.rrd")
    assert path.stat().st_size > 0
    _verify(path)


def test_trajectory_checks_shapes():
    with pytest.raises(ValueError, match="robot_poses"):
        Trajectory("e", 0, 0, 0.2, np.zeros((3, 1, 3)), np.zeros((4, 3)), np.zeros(3), False)
    with pytest.raises(ValueError, match="pallet_pose"):
        Trajectory("e", 0, 0, 0.2, np.zeros((4, 1, 3)), np.zeros((3, 3)), np.zeros(3), False)
    with pytest.raises(ValueError, match="reward"):
        Trajectory("e", 0, 0, 0.2, np.zeros((1, 1, 3)), np.zeros((1, 3)), np.zeros(0), False)


def test_bad_inputs_are_refused(single_run, tmp_path):
    for episodes in ([200], [-1], [1.5], [True], [], 3):
        with pytest.raises(ValueError, match="episodes"):
            trace_episodes(single_run, episodes)
    with pytest.raises(ValueError, match="episodes"):
        trace_episodes(single_run, [5], total=5)
    for total in (0, -3, 2.0):
        with pytest.raises(ValueError, match="total"):
            trace_episodes(single_run, [0], total=total)
    with pytest.raises(ValueError, match="noise"):
        trace_episodes(single_run, [0], noise=-0.1)
    with pytest.raises(ValueError, match="epsilon"):
        trace_episodes(single_run, [0], epsilon=-0.5)
    with pytest.raises(FileNotFoundError, match="run"):
        trace_episodes(tmp_path, [0])
    with pytest.raises(FileNotFoundError, match="run"):
        record_run(tmp_path / "missing", [0], tmp_path / "out")
    with pytest.raises(ValueError, match="noise"):
        record_run(single_run, [0], tmp_path / "out", noise=-1.0)
    assert not (tmp_path / "out").exists()
