"""The analyses of an evaluated network (paper_repro.analysis) on a tiny trained run and on hand-made
networks and poses; short runs only."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from paper_repro import rules
from paper_repro.__main__ import main
from paper_repro.analysis import write_json
from paper_repro.analysis.anatomy import anatomy, still_last_100
from paper_repro.analysis.cooperation import (
    RELATIONS,
    cooperation,
    episode_cooperation,
    episode_team,
    push_to_goal_angle,
    pushing_faces,
    relation,
    team_cooperation,
)
from paper_repro.analysis.pair_geometry import end_geometry, pair_geometry, robot_label
from paper_repro.analysis.prior_scale import prior_scale, td_errors
from paper_repro.analysis.q_bias import q_bias
from paper_repro.analysis.stuck_q import stuck_q, stuck_state
from paper_repro.config import load_experiment
from paper_repro.learn.networks import PRIORS, QNetwork
from paper_repro.learn.policy import save_model
from paper_repro.rules import GOAL, frame_size
from paper_repro.run.evaluate import evaluate_run
from paper_repro.run.train import train

SMOKE = {"max_steps": 20, "iterations": 10, "num_envs": 2, "batch_size": 16, "eval_every": 4}
EPISODES = 8  # fixed test starts of every analysis here
FORWARD_Q = [1.0, 0.5, 0.2, 0.1, 0.0, -0.1]  # Table 1's order: greedy forward, gap 0.5 to backward


def _experiment(name="single_region", **changes):
    return load_experiment(
        "config/extensions.yaml", name, {**SMOKE, "episodes": 4, "eval_episodes": 2, **changes}
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A tiny trained single_region run (its greedy network fails nearly every test start)."""
    return train(_experiment(), 0, tmp_path_factory.mktemp("run"), device="cpu", quiet=True, nthread=1)


def _constant_model(path, experiment, q):
    """A ``model.pt`` whose network answers ``q`` in every state."""
    inputs = experiment.num_robots * experiment.frames * frame_size(experiment.state)
    network = QNetwork(inputs, len(q), experiment.hidden)
    with torch.no_grad():
        for layer in network.layers:
            layer.weight.zero_()
            layer.bias.zero_()
        network.layers[-1].bias.copy_(torch.tensor(q))
    save_model(path, [network], experiment.to_dict(), seed=0)
    return path


@pytest.fixture(scope="module")
def forward(tmp_path_factory):
    """A one-robot network that always drives forward, for 150 steps: its robot ends pressed on a wall."""
    path = tmp_path_factory.mktemp("forward") / "model.pt"
    return _constant_model(path, _experiment(max_steps=150), FORWARD_Q)


def _failures(run, tmp_path, **pair):
    """The failed test episodes of ``evaluate`` (its per-episode CSV) and their rows."""
    evaluate_run(run, episodes=EPISODES, out=tmp_path / "eval.json", **pair)
    rows = pd.read_csv(tmp_path / "eval.csv")
    return rows[rows["success"] == 0].set_index("episode")


def test_still_last_100_looks_at_the_last_100_steps_only():
    poses = np.zeros((150, 3))
    assert still_last_100(poses)
    poses[:49, 0] = np.linspace(-2.0, 0.0, 49)  # drove 2 m, then 101 poses at rest
    assert still_last_100(poses)
    poses[49, 0] = 0.011  # moved 1.1 cm within the last 100 steps
    assert not still_last_100(poses)
    turned = np.zeros((150, 3))
    turned[:, 2] = np.pi - 0.001
    turned[-1, 2] = -np.pi + 0.001  # 0.002 rad across the wrap: still
    assert still_last_100(turned)
    turned[-50, 2] = np.pi - 0.02
    assert not still_last_100(turned)


def test_anatomy_counts_the_failures_of_the_evaluation(run, tmp_path):
    failures = _failures(run, tmp_path)
    result = anatomy(run, episodes=EPISODES, nthread=1)
    summary, rows = result["summary"], result["episodes"]
    assert summary["failed"] == len(rows) == len(failures) > 0
    assert [row["episode"] for row in rows] == failures.index.tolist()
    robots = [row["robots"][0] for row in rows]
    assert all(len(row["robots"]) == 1 for row in rows)
    for key in ("still_last_100", "robot_wall_end"):
        assert summary[key] == sum(r[key] for r in robots)
    assert summary["pallet_wall_end"] == sum(row["pallet_wall_end"] for row in rows)
    assert summary["still_and_robot_wall_end"] <= min(summary["still_last_100"], summary["robot_wall_end"])
    for row, robot in zip(rows, robots, strict=True):
        failure = failures.loc[row["episode"]]
        # one robot: its path length is the evaluation's robot_distance; a net move is at most the path
        assert robot["robot_travel"] == pytest.approx(failure["robot_distance"], rel=1e-9, abs=1e-12)
        assert row["pallet_moved"] <= failure["pallet_distance"] + 1e-9
        assert robot["robot_wall_steps"] <= failure["wall_hits"]
    assert summary["median_robot_travel"] == pytest.approx(np.median([r["robot_travel"] for r in robots]))
    assert "both_still" not in summary


def test_a_robot_driving_into_a_wall_is_still_and_stuck(forward, tmp_path):
    summary = anatomy(forward, episodes=EPISODES, nthread=1)["summary"]
    assert summary["failed"] == EPISODES
    assert summary["still_and_robot_wall_end"] > 0
    probe = stuck_q(forward, episodes=EPISODES, nthread=1)
    gamma = _experiment().gamma
    assert probe["summary"]["failed"] == EPISODES
    assert probe["summary"]["stuck"] == len(probe["episodes"]) == summary["still_last_100"] > 0
    assert probe["summary"]["greedy_actions"] == {"forward": probe["summary"]["stuck"]}
    for row in probe["episodes"]:
        assert row["q"] == pytest.approx(FORWARD_Q) and row["gap"] == pytest.approx(0.5)
        assert (row["way_out"], row["way_out_deficit"]) == ("backward", pytest.approx(0.5))
        assert row["value_of_staying"] == pytest.approx(row["reward_per_step"] / (1 - gamma))
        assert row["robot_at_wall"] and row["reward_per_step"] < 0  # eq. 7's wall penalty, every step


def test_stuck_state_of_a_hand_made_q():
    q = np.array([0.5, 0.2, 0.6, 0.1, 0.0, 0.3], np.float32)  # greedy forward left, a forward action
    probe = stuck_state(q, np.full(100, -0.01), gamma=0.9)
    assert (probe["greedy"], probe["way_out"]) == ("forward left", "backward")
    expected = {"gap": 0.1, "reward_per_step": -0.01, "value_of_staying": -0.1, "overestimate": 0.7}
    expected |= {"way_out_deficit": 0.4, "gap_needed": 0.1 * 0.6 + 0.01}
    assert {key: probe[key] for key in expected} == pytest.approx(expected, abs=1e-6)
    backward = stuck_state(np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0], np.float32), np.zeros(3), 0.9)
    assert (backward["greedy"], backward["way_out"], backward["value_of_staying"]) == (
        "backward left",
        "forward",
        0.0,
    )


def test_the_pair_anatomy_and_geometry_count_the_pair_failures(run, tmp_path):
    failures = _failures(run, tmp_path, pallet_mass=0.3, num_robots=2)
    result = anatomy(run, episodes=EPISODES, pair=True, nthread=1)
    summary = result["summary"]
    assert summary["failed"] == len(failures) > 0
    assert all(len(row["robots"]) == 2 for row in result["episodes"])
    assert summary["both_still"] <= summary["any_still"] <= summary["failed"]
    assert summary["still_last_100"] <= 2 * summary["failed"]
    geometry = pair_geometry(run, episodes=EPISODES, nthread=1)
    assert sum(geometry["categories"].values()) == len(geometry["rows"]) == len(failures)
    assert [row["episode"] for row in geometry["rows"]] == failures.index.tolist()
    for row, episode in zip(geometry["rows"], result["episodes"], strict=True):
        assert row["pallet_moved"] == episode["pallet_moved"]


def test_robot_labels_on_hand_built_poses():
    pallet = np.array([0.0, 0.0, 0.0])  # long side along x, the goal straight ahead (+x)
    assert robot_label(np.array([-0.8, 0.0, 0.0]), pallet) == "behind"
    assert robot_label(np.array([0.8, 0.1, 0.0]), pallet) == "front"
    assert robot_label(np.array([0.2, -0.5, 1.0]), pallet) == "side"
    assert robot_label(np.array([0.0, 0.8, 0.0]), pallet) == "away"  # 0.4 m from the footprint
    assert robot_label(np.array([0.0, 0.7, 0.0]), pallet) == "side"  # 0.3 m
    turned = np.array([0.0, 0.0, np.pi])  # the same faces seen from the pallet's other end
    assert robot_label(np.array([-0.8, 0.0, 0.0]), turned) == "behind"
    robots = np.array([[[-0.8, 0.1, 0.0], [-0.8, -0.1, 0.0]]])  # both behind, 0.2 m apart
    category, row = end_geometry(robots, np.array([pallet]))
    assert category == "behind+behind touching"
    assert row == {"labels": ["behind", "behind"], "d_rr": pytest.approx(0.2), "pallet_goal": GOAL[0],
                   "pallet_moved": 0.0}  # fmt: skip
    robots = np.array([[[0.8, 0.0, 0.0], [3.0, 0.0, 0.0]]])
    assert end_geometry(robots, np.array([pallet]))[0] == "away+front"


def test_td_errors_of_a_hand_made_episode():
    best, rewards = np.array([4.0, 2.0, 8.0]), np.array([1.0, 0.0, 2.0])
    # n = 2: delta_0 = 1 + 0.5 * 0 + 0.25 * 8 - 4, delta_1 = 0 + 0.5 * 2 - 2 (the success ends the
    # bootstrap), delta_2 = 2 - 8
    np.testing.assert_allclose(td_errors(best, rewards, True, 0.5, 2), [-1.0, -1.0, -6.0])
    np.testing.assert_allclose(td_errors(best, rewards, False, 0.5, 2), [-1.0])  # cut off: S_3 unseen
    np.testing.assert_allclose(td_errors(best, rewards, True, 0.5, 1), [-2.0, 2.0, -6.0])
    assert td_errors(best, rewards, False, 0.5, 5).shape == (0,)


def test_prior_scale_of_each_kind(run, tmp_path):
    failures = _failures(run, tmp_path, pallet_mass=0.3, num_robots=2)
    result = prior_scale(run, episodes=EPISODES, nthread=1)
    experiment = _experiment()
    assert (result["gamma"], result["n_step"]) == (experiment.gamma, experiment.n_step)
    assert result["success_rate"] == 1 - len(failures) / EPISODES
    steps = pd.read_csv(tmp_path / "eval.csv")
    known = np.where(steps["success"] == 1, steps["steps"], np.maximum(steps["steps"] - experiment.n_step, 0))
    priors = result["priors"]
    assert list(priors) == list(PRIORS)
    assert {p["transitions"] for p in priors.values()} == {int(known.sum())}
    assert priors["mean"]["max_p_mean"] == pytest.approx(priors["sum"]["max_p_mean"] / 2, rel=1e-5)
    for key in ("max_p_mean", "td_error_mean", "td_error_rms"):  # the same greedy values: mean V_k
        assert priors["mean_advantages"][key] == pytest.approx(priors["mean"][key], rel=1e-5)
    assert priors["advantages"]["max_p_mean"] == 0.0  # the greedy joint action's advantages are zero


def test_q_bias_of_a_network_of_one_value_shifted(tmp_path):
    """A network answering FORWARD_Q everywhere, and one answering it plus 1 (the same greedy path, its
    robot pressed on a wall): the greedy value is the constant, every n-step target of a cut-off episode
    bootstraps, so the TD error moves by gamma^n - 1 exactly."""
    experiment = _experiment(max_steps=150)
    probes = [
        q_bias(
            _constant_model(tmp_path / f"{shift}.pt", experiment, [q + shift for q in FORWARD_Q]), EPISODES, 1
        )
        for shift in (0.0, 1.0)
    ]
    for shift, result in zip((0.0, 1.0), probes, strict=True):
        assert result["success_rate"] == 0.0 and result["summary"]["successes"] is None
        failures = result["summary"]["failures"]
        assert failures == result["summary"]["all"] and failures["episodes"] == EPISODES
        assert failures["transitions"] == EPISODES * (150 - experiment.n_step)
        assert failures["max_q_mean"] == pytest.approx(1.0 + shift) == failures["max_q_start_mean"]
    low, high = (result["summary"]["all"]["td_error_mean"] for result in probes)
    assert high - low == pytest.approx(experiment.gamma**experiment.n_step - 1.0, abs=1e-5)
    iql = _experiment("multi_iql")
    inputs = iql.frames * frame_size(iql.state)
    save_model(
        tmp_path / "iql.pt", [QNetwork(inputs, 6, iql.hidden) for _ in range(2)], iql.to_dict(), seed=0
    )
    with pytest.raises(ValueError, match="one joint network, this run has 2"):
        q_bias(tmp_path / "iql.pt", EPISODES, 1)


def test_the_commands_write_their_json_and_name_bad_input(run, tmp_path, capsys):
    out = tmp_path / "deep" / "anatomy.json"
    assert (
        main(["anatomy", "--run", str(run), "--episodes", str(EPISODES), "--threads", "2", "--out", str(out)])
        == 0
    )
    written = json.loads(out.read_text())
    assert written == anatomy(run, episodes=EPISODES, nthread=1)  # whatever the simulator's threads
    assert json.loads(capsys.readouterr().out) == {"summary": written["summary"]}
    assert not list(out.parent.glob("*.tmp"))
    assert main(["stuck-q", "--run", str(tmp_path / "nowhere"), "--out", str(tmp_path / "s.json")]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(["pair-geometry", "--run", str(run), "--out", str(tmp_path)]) == 2
    assert "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["prior-scale", "--run", str(run), "--episodes", "0", "--out", str(tmp_path / "p.json")])
    assert "--episodes" in capsys.readouterr().err
    two = _constant_model(tmp_path / "two.pt", _experiment("multi_dqn"), [0.0] * 36)
    for command in ("stuck-q", "prior-scale"):
        assert main([command, "--run", str(two), "--episodes", "2", "--out", str(tmp_path / "x.json")]) == 2
        assert "two.pt" in capsys.readouterr().err and not (tmp_path / "x.json").exists()


def test_write_json_replaces_the_file_whole(tmp_path):
    path = write_json(tmp_path / "a" / "b.json", {"x": 1})
    write_json(path, {"y": [1, 2]})
    assert path.read_text() == '{\n  "y": [\n    1,\n    2\n  ]\n}\n'
    assert [p.name for p in path.parent.iterdir()] == ["b.json"]
    result = {
        "summary": {"failed": 2, "angles": [1.5]},
        "episodes": [{"episode": 0, "ends": "none"}, {"episode": 1}],
    }
    write_json(path, result)
    assert json.loads(path.read_text()) == result
    assert path.read_text().splitlines()[7:11] == [
        '  "episodes": [',
        '    {"episode": 0, "ends": "none"},',
        '    {"episode": 1}',
        "  ]",
    ]  # one line per episode


def test_cooperation_labels_faces_and_relations_on_hand_built_poses():
    """The pallet at the origin, yaw 0 (its 1.2 m side along x), the goal at (5, 0): a robot 0.2 m behind
    the -x face pushes along +x, straight at the goal (0 degrees); 0.5 m off any face it is away."""
    pallet = np.array([0.0, 0.0, 0.0])
    behind, front, side = np.array([-0.8, 0.0]), np.array([0.8, 0.0]), np.array([0.0, -0.6])
    robots = np.array([[*xy, 0.0] for xy in (front, behind, side, (-1.1, 0.0))])
    assert rules.pallet_faces(robots, pallet).tolist() == [0, 1, 3, -1]
    assert push_to_goal_angle(1, pallet) == pytest.approx(0.0)
    assert push_to_goal_angle(3, pallet) == pytest.approx(90.0)
    assert push_to_goal_angle(0, pallet) == pytest.approx(180.0)
    turned = np.array([0.0, 0.0, np.pi / 2])  # the pallet turned: its -x face now looks along -y
    assert rules.pallet_faces(np.array([[0.0, -0.8, 0.0]]), turned).tolist() == [1]
    assert [relation(f) for f in ((1, 1), (1, 3), (1, 0), (2, -1), (-1, -1))] == list(RELATIONS)


def test_an_episodes_cooperation_counts_its_steps():
    """Two robots behind the pallet for 3 steps, then one leaves for 1 step: 3 / 4 at one face, 1 / 4 alone,
    the last step alone, the pushes together straight at the goal."""
    pallet_pose = np.zeros((5, 3))
    pallet_pose[:, 0] = np.linspace(0.0, 0.4, 5)  # it moves 0.4 m towards the goal
    robot_poses = np.zeros((5, 2, 3))
    robot_poses[:, :, 0] = pallet_pose[:, :1] - 0.8
    robot_poses[:, 0, 1], robot_poses[:, 1, 1] = 0.2, -0.2
    robot_poses[4, 1, :2] = [-3.0, 2.0]  # the second robot leaves at the last step
    row = episode_cooperation(robot_poses, pallet_pose)
    assert row["time_one_face"] == pytest.approx(0.75) and row["time_alone"] == pytest.approx(0.25)
    assert row["end"] == "alone" and row["angle_to_goal_together"] == pytest.approx(0.0)
    assert row["pallet_moved"] == pytest.approx(0.4)


def test_a_team_episode_counts_its_robots_at_one_face_and_in_line():
    """Three robots behind the pallet (its -x face) for 2 steps; then the third backs off 0.35 m behind
    the second for 1 step (it pushes through it), then it goes to a side face, then it leaves: all three at
    one face 2 / 5, all three pushing it 3 / 5, 2.6 at the pallet on average, and at the end two pushing
    the face that the most push."""
    pallet_pose = np.zeros((6, 3))
    robot_poses = np.zeros((6, 3, 3))
    robot_poses[:, :, 0] = -0.8
    robot_poses[:, :, 1] = [0.3, 0.0, -0.3]
    robot_poses[3, 2, :2] = [-1.15, 0.0]  # 0.35 m behind the second robot, 0.55 m from the face
    robot_poses[4, 2, :2] = [0.0, -0.6]  # at the -y face
    robot_poses[5, 2, :2] = [-3.0, 2.0]  # away
    assert pushing_faces(robot_poses[3:4], pallet_pose[3:4]).tolist() == [[1, 1, 1]]
    assert rules.pallet_faces(robot_poses[3], pallet_pose[3]).tolist() == [1, 1, -1]
    row = episode_team(robot_poses, pallet_pose)
    assert row["time_all_one_face"] == pytest.approx(0.4)
    assert row["time_all_pushing_one_face"] == pytest.approx(0.6)
    assert row["mean_at_pallet"] == pytest.approx(2.6) and row["end_most_pushing_one_face"] == 2
    assert row["pallet_moved"] == pytest.approx(0.0)


def test_a_line_of_robots_pushes_through_each_robot_in_front():
    """Four robots in a line behind the -x face, 0.35 m apart: the first is at the face, all four push it;
    with a gap of 0.5 m after the second, the last two push nothing."""
    pallet_pose = np.zeros((1, 3))
    line = np.zeros((1, 4, 3))
    line[0, :, 0] = -0.8 - 0.35 * np.arange(4)
    assert pushing_faces(line, pallet_pose).tolist() == [[1, 1, 1, 1]]
    line[0, 2:, 0] -= 0.15
    assert pushing_faces(line, pallet_pose).tolist() == [[1, 1, -1, -1]]


def test_a_pair_episode_as_a_team_is_its_relations():
    """With two robots, all at one face is the pair's one_face; the robots at the pallet are two in its
    one_face, adjacent and opposite steps and one in its alone steps."""
    rng = np.random.default_rng(3)
    pallet_pose = np.zeros((41, 3))
    robot_poses = np.concatenate([rng.uniform(-1.2, 1.2, (41, 2, 2)), np.zeros((41, 2, 1))], axis=2)
    pair, team = episode_cooperation(robot_poses, pallet_pose), episode_team(robot_poses, pallet_pose)
    assert 0 < team["time_all_one_face"] == pytest.approx(pair["time_one_face"])
    assert team["time_all_pushing_one_face"] >= team["time_all_one_face"]
    at_pallet = pair["time_one_face"] + pair["time_adjacent"] + pair["time_opposite"]
    assert team["mean_at_pallet"] == pytest.approx(2 * at_pallet + pair["time_alone"])


def test_team_cooperation_of_three_robots_counts_the_evaluations_failures(run, tmp_path):
    failures = _failures(run, tmp_path, pallet_mass=0.6, num_robots=3)
    result = team_cooperation(run, EPISODES, robots=3, nthread=1)
    assert result["num_robots"] == 3 and result["failures"]["episodes"] == len(failures)
    assert sum(result["failures"]["end_most_pushing_one_face"]) == len(failures)
    assert len(result["failures"]["end_most_pushing_one_face"]) == 4  # 0, 1, 2 or 3 robots
    assert result["success_rate"] == pytest.approx(1 - len(failures) / EPISODES)
    with pytest.raises(ValueError, match="team-cooperation needs two robots or more"):
        team_cooperation(run, 2, nthread=1)
    with pytest.raises(ValueError, match="--robots must be at least 2"):
        team_cooperation(run, 2, robots=1, nthread=1)


def test_cooperation_of_the_pair_counts_the_evaluations_failures(run, tmp_path):
    failures = _failures(run, tmp_path, pallet_mass=0.3, num_robots=2)
    result = cooperation(run, EPISODES, pair=True, nthread=1)
    assert result["failures"]["episodes"] == len(failures) == sum(result["failures"]["end"].values())
    assert [r["episode"] for r in result["episodes"]] == list(range(EPISODES))
    for r in result["episodes"]:
        assert sum(r[f"time_{k}"] for k in RELATIONS) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="cooperation needs two robots"):
        cooperation(run, 2, nthread=1)
