"""Training runs end to end (short): outputs, determinism, kill -9 and resume, evaluation, plots."""

import json
import lzma
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import torch

import paper_repro
from paper_repro.__main__ import main
from paper_repro.config import ConfigError, load_experiment
from paper_repro.learn.policy import load_model
from paper_repro.report.figures import load_episodes
from paper_repro.rules import frame_size
from paper_repro.run.evaluate import SUMMARY_KEYS, evaluate_conditions, evaluate_run, q_statistics
from paper_repro.run.train import (
    CHECKPOINT_FORMAT,
    EPISODE_COLUMNS,
    EVAL_COLUMNS,
    UPDATE_COLUMNS,
    stored_path,
    train,
)

SMALL = {
    "episodes": 12,
    "max_steps": 25,
    "iterations": 20,
    "num_envs": 3,
    "batch_size": 32,
    "eval_every": 4,
    "eval_episodes": 3,
    "checkpoint_every": 4,
}
FRAME = frame_size(load_experiment("config/extensions.yaml", "single_region").state)  # calibrated default
CLI_SETS = ("batch_size=32", "eval_every=4", "eval_episodes=2", "checkpoint_every=2")
CLI_SMALL = ["--episodes", "16", "--max-steps", "40", "--iterations", "20", "--num-envs", "2"] + [
    arg for key in CLI_SETS for arg in ("--set", key)
]


def _small(name="single_region", **changes):
    return load_experiment("config/extensions.yaml", name, {**SMALL, **changes})


def _weights(run):
    nets, _ = load_model(run)
    return [p.detach().clone() for net in nets for p in net.parameters()]


def _same_weights(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(_weights(a), _weights(b), strict=True))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return train(
        _small(), seed=0, out_dir=tmp_path_factory.mktemp("run"), device="cpu", quiet=True, nthread=1
    )


def test_a_run_writes_the_data_contract(run_dir):
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert tuple(episodes.columns) == EPISODE_COLUMNS
    assert sorted(episodes["episode"]) == list(range(12))
    assert episodes["steps"].between(1, 25).all() and episodes["success"].isin([0, 1]).all()
    assert episodes.set_index("episode")["stage"].sort_index().tolist() == [
        1,
        1,
        1,
        2,
        2,
        2,
        3,
        3,
        3,
        4,
        4,
        4,
    ]
    assert (episodes["psi"] == 0).all() and episodes["epsilon"].between(0.1, 1.0).all()
    updates = pd.read_csv(run_dir / "updates.csv")
    assert tuple(updates.columns) == UPDATE_COLUMNS
    assert updates["update"].tolist() == [100, 200]  # 12 episodes x L = 20 steps, a row every 100
    assert np.isfinite(updates[["td_loss", "q_mean", "q_max", "grad_norm"]].to_numpy()).all()
    assert (updates["action_gap"] >= 0).all() and (
        updates["action_gap"] <= 2 * updates["q_max"].abs().max()
    ).all()
    evals = pd.read_csv(run_dir / "evals.csv")
    # 3 envs of 25 steps finish together: the evaluations follow the steps that cross 4, 8 and 12 episodes.
    assert tuple(evals.columns) == EVAL_COLUMNS and evals["episode"].tolist() == [6, 9, 12]
    config = json.loads((run_dir / "config.json").read_text())
    assert config["seed"] == 0 and config["experiment"]["episodes"] == 12
    assert os.readlink(run_dir / "model.pt") == "model_last.pt"  # each network once: a relative symlink
    assert not (run_dir / "model.pt.tmp").exists()
    log = (run_dir / "train.log").read_text()
    assert "simulation" in log.splitlines()[-1] and "gradient updates" in log and "everything else" in log
    timing = json.loads((run_dir / "timing.json").read_text())
    assert timing["total"] >= timing["simulation"] + timing["updates"] > 0


def test_load_policy_maps_observations_to_actions(run_dir):
    policy = paper_repro.load_policy(run_dir)
    obs = np.random.default_rng(0).normal(size=(5, 1, FRAME))
    actions = policy(obs)
    assert actions.shape == (5, 1) and actions.dtype.kind == "i" and ((actions >= 0) & (actions < 6)).all()
    policy.reset(np.array([True, False, False, False, False]))
    np.testing.assert_array_equal(policy(obs), actions)  # one frame: history changes nothing
    with pytest.raises(ValueError, match="obs must have shape"):
        policy(np.zeros((5, 2, FRAME)))
    with pytest.raises(FileNotFoundError, match="no trained model"):
        paper_repro.load_policy(run_dir / "nowhere")


def test_same_seed_same_bytes_and_weights(run_dir, tmp_path):
    again = train(_small(), seed=0, out_dir=tmp_path / "again", device="cpu", quiet=True, nthread=2)
    assert (again / "episodes.csv").read_bytes() == (run_dir / "episodes.csv").read_bytes()
    assert (again / "updates.csv").read_bytes() == (run_dir / "updates.csv").read_bytes()
    for a, b in zip(_weights(again), _weights(run_dir), strict=True):
        assert torch.equal(a, b)
    other = train(_small(), seed=1, out_dir=tmp_path / "other", device="cpu", quiet=True, nthread=1)
    assert (other / "episodes.csv").read_bytes() != (run_dir / "episodes.csv").read_bytes()


def test_a_finished_run_is_left_alone_and_a_foreign_one_refused(run_dir):
    before = (run_dir / "model.pt").stat().st_mtime_ns
    train(_small(), seed=0, out_dir=run_dir, device="cpu", quiet=True)
    assert (run_dir / "model.pt").stat().st_mtime_ns == before
    with pytest.raises(ConfigError, match="finished run of another config"):
        train(_small(lr=0.01), seed=0, out_dir=run_dir, device="cpu", quiet=True)


def _cli_train(out, *extra):
    cmd = [sys.executable, "-m", "paper_repro", "train", "--experiment", "single_region", "--seed", "3"]
    return [*cmd, "--out", str(out), "--quiet", "--threads", "1", "--device", "cpu", *CLI_SMALL, *extra]


@pytest.mark.parametrize(
    "learner", [(), ("--set", "n_step=3", "--set", "dueling=true", "--set", "advantage_alpha=0.5")]
)
def test_killed_run_resumes_to_the_same_result(tmp_path, learner):
    """Also with the n-step windows of the envs (in the checkpoint), the dueling head and the AL target."""
    reference = tmp_path / "reference"
    subprocess.run(_cli_train(reference, *learner), check=True, capture_output=True)

    killed = tmp_path / "killed"
    process = subprocess.Popen(
        _cli_train(killed, *learner), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    checkpoint = killed / "checkpoint" / "state.pt"
    deadline = time.time() + 120
    while not checkpoint.exists() and process.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    assert process.poll() is None, "the run ended before it could be killed"
    time.sleep(0.3)  # let it run past the checkpoint: the resumed run must drop what follows it
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not (killed / "model.pt").exists()

    subprocess.run(_cli_train(killed, *learner), check=True, capture_output=True)
    assert "resume single_region seed 3 at episode" in (killed / "train.log").read_text()
    for name in ("episodes.csv", "updates.csv", "evals.csv"):
        assert (killed / name).read_bytes() == (reference / name).read_bytes(), name
    for a, b in zip(_weights(killed), _weights(reference), strict=True):
        assert torch.equal(a, b)


def test_a_bad_checkpoint_is_an_error_not_a_restart(tmp_path):
    out = tmp_path / "run"
    (out / "checkpoint").mkdir(parents=True)
    (out / "checkpoint" / "state.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="is corrupt"):
        train(_small(), seed=0, out_dir=out, device="cpu", quiet=True)
    # A checkpoint of another config is refused too.
    out2 = tmp_path / "run2"
    process = subprocess.run(
        _cli_train(out2, "--set", "checkpoint_every=1", "--episodes", "40", "--keep-checkpoint"),
        capture_output=True,
    )
    assert process.returncode == 0
    (out2 / "model.pt").unlink()
    result = subprocess.run(_cli_train(out2, "--set", "lr=0.5"), capture_output=True, text=True)
    assert result.returncode == 2 and "was written for another config (differs in:" in result.stderr
    # So is one whose replay chunk files are gone; superseded chunk files were removed at each save.
    chunks = sorted((out2 / "checkpoint").glob("*.npy"))
    assert len(chunks) == 1 and chunks[0].name.startswith("replay0.0.")  # one chunk, its latest version
    chunks[0].unlink()
    result = subprocess.run(
        _cli_train(out2, "--set", "checkpoint_every=1", "--episodes", "40"), capture_output=True, text=True
    )
    assert result.returncode == 2 and "is damaged" in result.stderr and chunks[0].name in result.stderr


def test_evaluate_writes_table3_rows_and_is_reproducible(run_dir, tmp_path):
    first = evaluate_run(run_dir, episodes=6, out=tmp_path / "eval.json")
    second = evaluate_run(run_dir, episodes=6)
    assert set(SUMMARY_KEYS) <= set(first) and first["episodes"] == 6
    assert {k: first[k] for k in SUMMARY_KEYS} == {k: second[k] for k in SUMMARY_KEYS}
    stored = json.loads((tmp_path / "eval.json").read_text())
    assert stored["success_rate"] == first["success_rate"] and stored["noise"] == 0.0
    rows = pd.read_csv(tmp_path / "eval.csv")
    assert len(rows) == 6 and rows["success"].mean() == pytest.approx(first["success_rate"])
    q_stats = stored["q_statistics"]  # over every state an action was taken in
    assert q_stats["visited_states"] == rows["steps"].sum() and q_stats == second["q_statistics"]
    assert q_stats["action_gap_median"] >= 0 and 0 <= q_stats["small_gap_fraction"] <= 1
    noisy = evaluate_run(run_dir, episodes=6, noise=2.0)
    assert noisy["mean_robot_distance"] != first["mean_robot_distance"]
    with pytest.raises(ValueError, match="noise must be"):
        evaluate_run(run_dir, episodes=6, noise=-1.0)


@pytest.mark.parametrize("robots", [None, 2])  # the run's own, and its Q_single on each of two robots
def test_conditions_on_one_simulator_write_the_one_condition_files(run_dir, tmp_path, robots):
    """The workflow's one evaluation job per network: each (noise, epsilon) condition played on the one
    simulator writes, byte for byte, what evaluate_run of that condition alone writes (a noisy and an
    epsilon-greedy condition before a greedy one: the streams are re-seeded, the noise reset)."""
    conditions = [(1.5, None), (0.0, 0.3), (0.0, None), (0.5, 0.2)]
    pallet = None if robots is None else 0.3
    outs = [tmp_path / "together" / f"c{i}.json" for i in range(len(conditions))]
    together = evaluate_conditions(
        run_dir, conditions, episodes=6, outs=outs, pallet_mass=pallet, num_robots=robots, name="x"
    )
    assert together[0] != together[2] != together[1]  # the conditions differ
    for (noise, epsilon), out, summary in zip(conditions, outs, together, strict=True):
        alone = tmp_path / "alone" / out.name
        assert summary == evaluate_run(
            run_dir, 6, noise, alone, epsilon, pallet_mass=pallet, num_robots=robots, name="x"
        )
        for suffix in (".json", ".csv"):
            assert out.with_suffix(suffix).read_bytes() == alone.with_suffix(suffix).read_bytes()


def test_evaluate_cli_takes_several_conditions_and_names_a_bad_one(run_dir, tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    run = ["evaluate", "--run", str(run_dir), "--episodes", "4"]
    assert main([*run, "--condition", "0", str(a), "--condition", "0.5:0.1", str(b)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert [(s["noise"], s["epsilon"]) for s in printed] == [(0.0, 0.0), (0.5, 0.1)]
    assert printed == [json.loads(a.read_text()), json.loads(b.read_text())]
    assert b.with_suffix(".csv").read_text().startswith("episode,")
    for args, message in (
        (["--condition", "x", str(a)], "--condition 'x': the noise sigma 'x' is not a number"),
        (["--condition", "0:-1", str(a)], "--condition '0:-1': the epsilon must be a finite number >= 0"),
        (["--condition", "nan", str(a)], "--condition 'nan': the noise sigma must be a finite number"),
        (["--condition", "0", str(a), "--noise", "1"], "drop --noise"),
        (["--condition", "0", str(a), "--condition", "1", str(a)], f"{a} more than once"),
    ):
        assert main([*run, *args]) == 2
        assert message in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: a condition without its output file
        main([*run, "--condition", "0"])
    assert "expected 2 arguments" in capsys.readouterr().err


def test_q_statistics_by_hand():
    q = np.array([[1.0, 3.0, 2.5], [0.0, 0.0, 1.0], [2.0, 2.0, 2.0]])  # gaps 0.5, 1, 0
    stats = q_statistics(q)
    assert stats["q_best_mean"] == pytest.approx(2.0)
    assert stats["action_gap_median"] == pytest.approx(0.5)
    assert stats["best_minus_mean_median"] == pytest.approx(2 / 3)  # of 3 - 6.5 / 3, 1 - 1 / 3, 0
    assert stats["small_gap_fraction"] == pytest.approx(1 / 3) and stats["visited_states"] == 3


def test_plot_run_draws_the_curves(run_dir):
    result = subprocess.run(
        [sys.executable, "-m", "paper_repro", "plot-run", str(run_dir)], capture_output=True
    )
    assert result.returncode == 0
    png = run_dir / "curves.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_two_robot_runs_use_three_frames_and_36_joint_actions(tmp_path):
    experiment = _small("single_region", num_robots=2, pallet_mass=0.3, frames=3, episodes=4, eval_every=4)
    run = train(experiment, seed=0, out_dir=tmp_path / "multi", device="cpu", quiet=True, nthread=1)
    (net,), _ = load_model(run)
    assert (net.layers[0].in_features, net.layers[-1].out_features) == (2 * 3 * FRAME, 36)
    policy = paper_repro.load_policy(run)
    assert policy(np.zeros((3, 2, FRAME))).shape == (3, 2)


def test_train_cli_rejects_bad_input_with_one_line(tmp_path):
    result = subprocess.run(_cli_train(tmp_path / "x", "--set", "loss=l1"), capture_output=True, text=True)
    assert result.returncode == 2 and "loss" in result.stderr and "Traceback" not in result.stderr


def test_select_best_keeps_the_best_validated_network(tmp_path):
    best = _small(select_best=True)
    run = train(best, seed=0, out_dir=tmp_path / "best", device="cpu", quiet=True, nthread=1)
    evals = pd.read_csv(run / "evals.csv")
    best_episode = int(evals["episode"][evals["whole_success"] == evals["whole_success"].max()].iloc[-1])
    log = (run / "train.log").read_text()
    assert f"model.pt = model_best.pt; model_best.pt: the network of episode {best_episode}" in log
    assert os.readlink(run / "model.pt") == "model_best.pt"
    last = train(_small(), seed=0, out_dir=tmp_path / "last", device="cpu", quiet=True, nthread=1)
    same = _same_weights  # selection only picks what model.pt is: training and the kept networks are the same
    assert same(run / "model_last.pt", last) and same(last / "model_last.pt", last)
    assert same(run / "model.pt", run / "model_best.pt") and same(last / "model_best.pt", run / "model.pt")


def test_validation_episodes_stop_at_eval_max_steps(tmp_path):
    """A validation episode that has not succeeded by eval_max_steps counts as failed; the training
    episodes (and so the network) are those of a run with full-length validations."""
    short = _small(eval_max_steps=4, episodes=4, eval_every=4)
    run = train(short, seed=0, out_dir=tmp_path / "short", device="cpu", quiet=True, nthread=1)
    evals = pd.read_csv(run / "evals.csv")
    assert evals["whole_mean_steps"].between(1, 4).all() and evals["stage_mean_steps"].between(1, 4).all()
    full_length = _small(episodes=4, eval_every=4)
    full = train(full_length, seed=0, out_dir=tmp_path / "full", device="cpu", quiet=True, nthread=1)
    assert pd.read_csv(full / "evals.csv")["whole_mean_steps"].max() > 4
    assert _same_weights(run, full)


def test_a_finished_run_deletes_its_checkpoint_unless_asked_to_keep_it(tmp_path):
    out = train(_small(), seed=0, out_dir=tmp_path / "run", device="cpu", quiet=True, nthread=1)
    assert (out / "model.pt").exists() and not (out / "checkpoint").exists()
    kept = train(_small(), 0, tmp_path / "kept", device="cpu", quiet=True, nthread=1, keep_checkpoint=True)
    state = torch.load(kept / "checkpoint" / "state.pt", weights_only=True)  # tensors and plain data only
    assert state["format"] == CHECKPOINT_FORMAT and list((kept / "checkpoint").glob("replay0.*.npy"))


def test_reference_update_trains_the_same_run_as_the_fast_one(tmp_path):
    """update: reference (autograd) and update: fast (hand-written) give the same run: the same episodes
    and, to float32 round-off, the same weights."""
    runs = {
        kind: train(_small(update=kind), 0, tmp_path / kind, device="cpu", quiet=True, nthread=1)
        for kind in ("fast", "reference")
    }
    episodes = [pd.read_csv(run / "episodes.csv") for run in runs.values()]
    pd.testing.assert_frame_equal(*episodes)
    for a, b in zip(*(_weights(run) for run in runs.values()), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def test_stored_paths_are_relative_to_the_project_root(tmp_path, monkeypatch):
    project = tmp_path / "project"
    (project / "data" / "runs").mkdir(parents=True)
    monkeypatch.chdir(project)
    assert stored_path(project / "data" / "runs") == "data/runs" == stored_path("data/runs")
    assert stored_path(tmp_path / "elsewhere") == str(tmp_path / "elsewhere")  # outside: absolute
    (project / "data" / "runs" / "model.pt").symlink_to("model_last.pt")  # a run's model.pt: as given
    assert stored_path("data/runs/model.pt") == "data/runs/model.pt"


def test_resume_refuses_a_log_shorter_than_its_checkpoint(tmp_path):
    out = train(
        _small(), seed=0, out_dir=tmp_path / "run", device="cpu", quiet=True, nthread=1, keep_checkpoint=True
    )
    (out / "model.pt").unlink()  # as if it died after its last checkpoint
    (out / "episodes.csv").unlink()  # and its log was removed
    with pytest.raises(ConfigError, match="episodes.csv is shorter than its checkpoint says"):
        train(_small(), seed=0, out_dir=out, device="cpu", quiet=True, nthread=1)


def test_store_copies_a_finished_run_into_the_stored_form(run_dir, tmp_path):
    """`store`: the per-episode tables xz-compressed (the same bytes each time), model.pt a symlink,
    model_best.pt one where it is the final network, no checkpoint, the run's workflow evaluations added;
    the readers take the stored run as they take the run."""
    run = tmp_path / "run"
    shutil.copytree(run_dir, run, symlinks=True)
    (run / "checkpoint").mkdir()
    (run / "checkpoint" / "state.pt").write_bytes(b"a checkpoint")
    with open(run / "train.log", "a") as log:  # a resume of a run trained with an absolute --out
        log.write(f"resume single_region seed 0 at episode 4 from {run.resolve()}/checkpoint/state.pt\n")
    evaluations = tmp_path / "eval"
    evaluate_run(run, episodes=3, out=evaluations / "single_region" / "seed0_noise0.json")
    (evaluations / "single_region" / "seed0_anatomy_noise0.json").write_text('{"summary": {}}\n')
    stored, again = tmp_path / "stored", tmp_path / "again"
    for dest in (stored, again, stored):  # the last: an existing copy of the same is left as it is
        assert main(["store", str(run), str(dest), "--evaluations", str(evaluations)]) == 0
    names = {path.name for path in stored.iterdir()}
    assert {"episodes.csv.xz", "updates.csv.xz", "evals.csv", "eval_noise0.csv.xz"} <= names
    assert not names & {"checkpoint", "episodes.csv", "updates.csv"}
    for name in ("episodes.csv", "updates.csv"):
        assert lzma.decompress((stored / f"{name}.xz").read_bytes()) == (run / name).read_bytes()
    summary = evaluations / "single_region" / "seed0_noise0.json"
    assert (stored / "eval_noise0.json").read_bytes() == summary.read_bytes()
    assert (stored / "anatomy_noise0.json").read_text() == '{"summary": {}}\n'  # as reference mode reads it
    logged = (run / "train.log").read_text().replace(str(run.resolve()), "<run>")
    assert (stored / "train.log").read_text() == logged and "from <run>/checkpoint/state.pt" in logged
    assert os.readlink(stored / "model.pt") == "model_last.pt" and _same_weights(stored, run)
    best_is_last = _same_weights(run / "model_best.pt", run / "model_last.pt")
    assert (stored / "model_best.pt").is_symlink() == best_is_last
    for path in stored.iterdir():
        twin = again / path.name
        assert twin.read_bytes() == path.read_bytes() and twin.is_symlink() == path.is_symlink(), path.name
    pd.testing.assert_frame_equal(load_episodes(stored), load_episodes(run))
    assert main(["plot-run", str(stored)]) == 0 and (stored / "curves.png").exists()


def test_store_refuses_an_unfinished_run_and_a_destination_that_differs(run_dir, tmp_path, capsys):
    unfinished = tmp_path / "unfinished"
    shutil.copytree(run_dir, unfinished, symlinks=True)
    (unfinished / "model.pt").unlink()
    assert main(["store", str(unfinished), str(tmp_path / "nowhere")]) == 2
    assert f"{unfinished} is not a finished run" in capsys.readouterr().err
    assert not (tmp_path / "nowhere").exists()
    dest = tmp_path / "dest"
    assert main(["store", str(run_dir), str(dest)]) == 0
    (dest / "evals.csv").write_text("episode\n")
    assert main(["store", str(run_dir), str(dest)]) == 2
    error = capsys.readouterr().err
    assert f"{dest} exists and differs from the stored form of {run_dir} in evals.csv" in error
