"""Three and four robots (beyond the paper): the scene for N = 1-4 and, for each N, a pallet that N - 1
robots cannot move and N robots side by side can (scene/pallet.py, docs/many_robots.md)."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from pettingzoo.test import parallel_api_test

from paper_repro import probes, rules, scene
from paper_repro.config import load_experiment
from paper_repro.envs import TransportEnv, TransportParallelEnv
from paper_repro.envs.render import COLORS
from paper_repro.learn.networks import PairPrior, QNetwork
from paper_repro.learn.policy import decode_joint_actions, encode_joint_actions, load_model
from paper_repro.report.figures import MANY_ROBOT_COLOURS, fig_many_robots
from paper_repro.report.report import FEWER_UPDATES, MANY_ROBOT_METHODS, many_robots_points
from paper_repro.run.evaluate import evaluate_run
from paper_repro.run.train import train
from paper_repro.scene import pallet
from paper_repro.scene.settings import SceneSettings
from paper_repro.scene.turtlebot import DRIVE_FORCE
from paper_repro.sim import BatchedTransport

CONTROL_PERIOD = 0.5  # s, config/paper.yaml's
LIMIT = 0.10  # m, as for one robot and the heavy pallet (tests/test_drive.py)
TEAM_PALLETS = [(pallet.pallet_for(n), n) for n in (3, 4)]  # (label, robots it is built for)


def _scene(num_robots: int, label: float, **changes) -> SceneSettings:
    return SceneSettings(num_robots=num_robots, pallet_mass=label, floor_friction="isotropic", **changes)


def test_each_number_of_robots_has_its_pallet_and_five_or_none_is_an_error():
    assert [pallet.pallet_for(n) for n in (1, 2, 3, 4)] == [0.1, 0.3, 0.6, 1.0]
    assert [pallet.PALLETS[pallet.pallet_for(n)].num_robots for n in (1, 2, 3, 4)] == [1, 2, 3, 4]
    for bad in (0, 5):
        with pytest.raises(ValueError, match="num_robots must be one of"):
            SceneSettings(num_robots=bad)
        with pytest.raises(ValueError, match="num_robots must be one of"):
            pallet.pallet_for(bad)
    with pytest.raises(ValueError, match="isotropic floor only, got floor_friction 'axes'"):
        SceneSettings(num_robots=3, pallet_mass=0.6, floor_friction="axes")


def test_the_team_pallets_friction_is_the_strongest_push_of_one_robot_fewer():
    """``TEAM_HOLD``: a fresh search finds no push of two (three) robots above it and one within 0.1 N;
    ``ONE_ROBOT_HOLD``, the heavy pallet's, is the same bound for one robot on the blocks' radius. On that
    radius two robots leaning at the corners would beat three side by side: the team pallets rest on their
    corners."""
    assert probes.strongest_push(1, pallet.BLOCK_RADIUS, starts=4) == pytest.approx(
        pallet.ONE_ROBOT_HOLD, abs=0.01
    )
    for k, starts in ((2, 6), (3, 2)):
        found = probes.strongest_push(k, pallet.CORNER_RADIUS, starts=starts, seed=7)
        assert pallet.TEAM_HOLD[k] - 0.1 <= found <= pallet.TEAM_HOLD[k], k
    assert probes.strongest_push(2, pallet.BLOCK_RADIUS, starts=4) > 3 * DRIVE_FORCE
    for label, n in TEAM_PALLETS:
        physics = pallet.PALLETS[label]
        assert physics.sliding_friction("isotropic") == pallet.TEAM_HOLD[n - 1] < n * DRIVE_FORCE
        assert physics.turning_radius == pallet.CORNER_RADIUS


@pytest.mark.parametrize(("label", "num_robots"), TEAM_PALLETS)
def test_n_robots_side_by_side_push_their_pallet_and_one_fewer_do_not(label, num_robots):
    """10 s of forward from contact at the 1.2 m face: N robots move it (1.2 m three, 0.54 m four, the
    pallets being heavier), N - 1 leave it still."""
    moved = {}
    for k in (num_robots - 1, num_robots):
        with BatchedTransport(1, _scene(k, label, max_steps=100), nthread=1) as sim:
            sim.set_poses(probes.side_by_side(probes.OPEN_FLOOR, "-y", k)[None], probes.OPEN_FLOOR[None])
            for _ in range(20):
                sim.step(np.zeros((1, k), dtype=np.int64))
            moved[k] = np.linalg.norm(sim.poses()[1][0, :2] - probes.OPEN_FLOOR[:2])
    assert moved[num_robots] > 0.4 and moved[num_robots - 1] < 0.01, moved


@pytest.mark.parametrize(("label", "num_robots"), TEAM_PALLETS)
def test_no_probe_of_one_robot_fewer_moves_the_team_pallet(label, num_robots):
    """Every named probe of the N - 1 team (pushes, pivots, rams in step, walls, couples, adjacent faces,
    leaning at the corners) and 256 random sequences leave the pallet within ``LIMIT``."""
    team = num_robots - 1
    named = probes.named_probes(CONTROL_PERIOD, num_robots=team)
    search = probes.search_probes(num_robots=team)
    assert {p.robots.shape for p in named + search} == {(team, 3)}
    for chosen in (named, search):
        largest, net = probes.pallet_displacements(chosen, CONTROL_PERIOD, label, floor_friction="isotropic")
        worst = int(np.argmax(largest))
        assert largest[worst] < LIMIT and net.max() < LIMIT, (chosen[worst].name, largest[worst])


def test_one_robot_probes_are_the_team_probes_of_one():
    """The team probes with one robot are the one-robot probes: the same names, starts and actions."""
    named = probes.named_probes(CONTROL_PERIOD)
    assert len(named) == len({p.name for p in named}) and {p.actions.shape[1] for p in named} == {1}
    team = probes.named_probes(CONTROL_PERIOD, num_robots=2)
    assert [p.name for p in team[: len(named)]] == [p.name for p in named]
    assert {"couple at opposite ends of the long faces: push", "adjacent faces: push"} <= {
        p.name for p in team
    }


@pytest.mark.parametrize("num_robots", [3, 4])
def test_spawns_of_many_robots_are_valid_in_every_stage(num_robots):
    rng = np.random.default_rng(0)
    for stage in range(1, rules.NUM_STAGES + 1):
        robots, pallet_pose = rules.sample_spawn(rng, 64, num_robots, stage)
        assert robots.shape == (64, num_robots, 3)
        assert rules.spawn_is_valid(robots, pallet_pose).all()


@pytest.mark.parametrize("num_robots", [3, 4])
def test_the_composer_task_and_the_partner_state_for_many_robots(num_robots):
    """Each robot's partner is its nearest other robot; the composer task observes N frames."""
    settings = _scene(num_robots, pallet.pallet_for(num_robots), state="last_action_pallet_yaw_partner")
    env = scene.load(settings)
    step = env.reset()
    assert step.observation["state"].shape == (num_robots, rules.frame_size(settings.state))
    robots = np.array([[1.0, 0.0, 0.0], [1.5, 0.0, np.pi], [2.5, 0.5, 0.0], [4.0, 2.0, 0.0]])[:num_robots]
    np.testing.assert_array_equal(rules.partner_index(robots), [1, 0, 1, 2][:num_robots])
    env.task.set_poses(env.physics, robots, [3.0, -1.5, 0.0])
    frames = env.task.observation(env.physics)
    np.testing.assert_allclose(frames[0, -5:], [0.5, 1.0, 0.0, -1.0, 0.0], atol=1e-12)  # ahead, facing it
    step = env.step(np.zeros(num_robots, dtype=np.int64))
    assert np.isfinite(step.reward) and step.observation["state"].shape[0] == num_robots


@pytest.mark.parametrize("num_robots", [3, 4])
def test_gymnasium_and_pettingzoo_envs_of_many_robots(num_robots):
    settings = _scene(num_robots, pallet.pallet_for(num_robots), max_steps=15)
    joint = TransportEnv(settings)
    assert joint.action_space.n == 6**num_robots
    assert joint.reset(seed=0)[0].shape == (num_robots * 3 * 6,)
    assert list(TransportEnv(settings, joint_action="multi_discrete").action_space.nvec) == [6] * num_robots
    env = TransportParallelEnv(settings, render_mode="rgb_array")
    parallel_api_test(env, num_cycles=20)
    observations, _ = env.reset(seed=0)
    assert list(observations) == [f"robot_{i}" for i in range(num_robots)]
    np.testing.assert_array_equal(env.state(), np.concatenate(list(observations.values())))
    _, rewards, *_ = env.step({agent: 0 for agent in observations})
    assert len(set(rewards.values())) == 1
    colours = {tuple(c) for c in env.render().reshape(-1, 3)}
    assert set(COLORS["robots"][:num_robots]) <= colours  # each robot drawn in its own colour


def test_the_team_prior_of_three_robots_is_the_sum_of_each_robots_advantages():
    """P(S, a1 * 36 + a2 * 6 + a3) on a hand-built Q_single (Q_k(a) = the robot's last frame's a-th
    number): the sum of the three robots' advantages, greedy where each robot is."""
    q_single = QNetwork(6, 6, ())
    with torch.no_grad():
        q_single.layers[0].weight.copy_(torch.eye(6)), q_single.layers[0].bias.zero_()
    q = torch.tensor(
        [[0.1, 0.5, 0.2, 0.0, 0.3, 0.4], [0.6, 0.1, 0.0, 0.7, 0.2, 0.3], [0.0, 0.0, 0.9, 0.1, 0.2, 0.3]]
    )
    obs = torch.cat([torch.cat([torch.zeros(12), q[k]]) for k in range(3)])[None]  # each robot's 3 frames
    prior = PairPrior(q_single, num_robots=3, frames=3, frame_size=6, kind="advantages")
    p = prior(obs)[0]
    advantages = q - q.max(dim=1, keepdim=True).values
    for actions in ((1, 3, 2), (0, 0, 0), (5, 4, 3)):
        index = int(encode_joint_actions(np.array(actions)))
        assert index == actions[0] * 36 + actions[1] * 6 + actions[2]
        assert p[index] == pytest.approx(float(sum(advantages[k, a] for k, a in enumerate(actions))))
    assert decode_joint_actions(int(p.argmax()), 3).tolist() == [1, 3, 2] and p.shape == (216,)


TINY = {
    "episodes": 4, "max_steps": 15, "iterations": 5, "num_envs": 2, "batch_size": 16, "eval_every": 4,
    "eval_episodes": 2, "checkpoint_every": 4,
}  # fmt: skip


@pytest.fixture(scope="module")
def q_single_run(tmp_path_factory):
    experiment = load_experiment("config/extensions.yaml", "single_region", TINY)
    return train(experiment, 0, tmp_path_factory.mktemp("q_single"), device="cpu", quiet=True, nthread=1)


MANY_ROBOT_EXPERIMENTS = [
    "three_robots_residual_pairs", "three_robots_vdn", "three_robots_iql", "three_robots_joint",
    "four_robots_residual_pairs_jump_start", "four_robots_vdn", "four_robots_iql",
]  # fmt: skip


@pytest.mark.parametrize("name", MANY_ROBOT_EXPERIMENTS)
def test_each_method_trains_and_evaluates_with_many_robots(q_single_run, tmp_path, name):
    """The config's experiments of three and four robots (the residual over pairs, VDN, IQL, the paper's
    joint Q_multi of 6^N outputs), tiny: each trains, evaluates on its own pallet and loads back."""
    experiment = load_experiment("config/extensions.yaml", name, TINY)
    num_robots = experiment.num_robots
    assert experiment.pallet_mass == pallet.pallet_for(num_robots)
    reuse = q_single_run if experiment.policy_reuse else None
    run = train(experiment, 0, tmp_path / "run", device="cpu", quiet=True, nthread=1, reuse_from=reuse)
    summary = evaluate_run(run, episodes=3, nthread=1)
    assert (summary["num_robots"], summary["pallet_mass"], summary["episodes"]) == (
        num_robots, pallet.pallet_for(num_robots), 3
    )  # fmt: skip
    nets, _ = load_model(run)
    outputs = 6 if experiment.learner == "iql" else 6**num_robots
    assert len(nets) == (num_robots if experiment.learner == "iql" else 1) and nets[0].n_actions == outputs
    if experiment.residual_over != "team":  # R shared by the groups: the pairs', or each robot's
        groups = {"pairs": num_robots * (num_robots - 1) // 2, "robots": num_robots}
        assert len(nets[0].residual.groups) == groups[experiment.residual_over]


def test_the_figure_of_success_against_n_has_a_line_per_method(tmp_path):
    """fig-many-robots: each greedy evaluation becomes a point of its method (a one-robot experiment on N
    robots is the team of its Q_single; a team's run with fewer updates than Table 2's its own line of its
    kind), those at epsilon 0.05 are left out, and the figure is written."""
    reference = Path("data/reference")
    inputs = [
        reference / "single_region/seed0/eval_noise0.json",
        reference / "q_single_each/seed0_noise0.json",
        reference / "multi_region_reuse_residual_centred_l2/seed0/eval_noise0.json",
        reference / "multi_region_reuse_residual_centred_l2_jump_start/seed0/eval_noise0.json",
        reference / "multi_iql/seed0/eval_noise0.json",
        reference / "multi_region_reuse/seed0/eval_noise0.json",
        reference / "many_robots/q_single_team/3robots_pallet_for3/seed0_noise0.json",
        reference / "many_robots/q_single_team/3robots_pallet_for3/seed0_noise0_eps0.05.json",
    ]
    for name in (  # N robots, by hand
        "three_robots_vdn", "four_robots_residual_pairs", "four_robots_iql",
        "three_robots_residual_pairs_low_epsilon", "three_robots_residual_pairs_jump_start_m2000_l50",
        "four_robots_vdn_m2000_l50", "three_robots_iql_m2000_l50",
        "three_robots_residual_pairs_jump_start_strong_m2000_l50",
    ):  # fmt: skip
        summary = {**json.loads(inputs[2].read_text()), "experiment": name}
        summary["num_robots"] = load_experiment("config/extensions.yaml", name).num_robots
        inputs.append(tmp_path / f"{name}.json")
        inputs[-1].write_text(json.dumps(summary))
    points = many_robots_points([str(path) for path in inputs], "config/extensions.yaml")
    kinds, fewer = MANY_ROBOT_METHODS, FEWER_UPDATES
    assert list(zip(points["method"], points["num_robots"], strict=True)) == [
        (kinds["q_single"], 1), (kinds["q_single"], 2), (kinds["q_single"], 3), (kinds["residual"], 2),
        (kinds["residual"], 4), (kinds["residual_jump_start"], 2),
        (kinds["residual_jump_start"] + fewer, 3), (kinds["residual_low_epsilon"], 3),
        (kinds["residual_jump_start_strong"] + fewer, 3),
        (kinds["vdn_jump_start"], 3), (kinds["vdn_jump_start"] + fewer, 4), (kinds["joint"], 2),
        (kinds["iql"], 2), (kinds["iql"], 4), (kinds["iql"] + fewer, 3),
    ]  # fmt: skip
    assert len(set(MANY_ROBOT_COLOURS)) >= len(MANY_ROBOT_METHODS)  # every kind its own colour
    png, pdf = fig_many_robots(points, tmp_path / "many_robots")
    assert png.read_bytes().startswith(b"\x89PNG") and pdf.read_bytes().startswith(b"%PDF")
    with pytest.raises(ValueError, match="no greedy evaluation"):
        many_robots_points([str(inputs[7])], "config/extensions.yaml")
