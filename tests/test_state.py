"""What a robot's frame holds (``state``) and how a new episode's frame stack starts (``start_frames``):
the features on hand-built poses, the simulator's previous actions, and the keys through the learner,
the stored model, policy reuse, the evaluation and the envs."""

import numpy as np
import pytest
import torch

import paper_repro
from paper_repro import rules
from paper_repro.config import load_experiment
from paper_repro.envs import TransportEnv, TransportParallelEnv, TransportVectorEnv
from paper_repro.learn.dqn import DQNTraining
from paper_repro.learn.policy import FrameStack, QPolicy, greedy, load_model
from paper_repro.run.evaluate import evaluate_run, evaluation_setup
from paper_repro.run.train import load_q_single, train
from paper_repro.scene.settings import TWO_ROBOTS, SceneSettings
from paper_repro.sim import BatchedTransport

TINY = {"episodes": 4, "max_steps": 20, "iterations": 5, "num_envs": 2, "batch_size": 16}
TINY |= {"eval_every": 4, "eval_episodes": 2, "checkpoint_every": 4}


def _walls(x, y, yaw):
    return rules.wall_distances(np.array([[x, y, yaw]]))[0]


# --- the features -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("pose", "expected"),
    [
        # 0.5 m from the east wall (x = 6) facing east: ahead 0.5, left (north) 3, behind 7.0 -> 3.5, right 3
        ((5.5, 0.0, 0.0), (0.5, 3.0, 3.5, 3.0)),
        # 0.5 m from the north wall facing north: left is west (1.5 m), right east (6 m -> 3.5)
        ((0.0, 2.5, np.pi / 2), (0.5, 1.5, 3.5, 3.5)),
        # facing west at (-1, -2): ahead 0.5 to the west wall, left is south (1 m), right north (5 -> 3.5)
        ((-1.0, -2.0, np.pi), (0.5, 1.0, 3.5, 3.5)),
        # facing south, 0.2 m from the south wall, 0.3 m from the east one: left is east
        ((5.7, -2.8, -np.pi / 2), (0.2, 0.3, 3.5, 3.5)),
        # 45 degrees at the origin: ahead meets the north wall at 3 / sin 45 (clipped), left the west wall
        ((0.0, 0.0, np.pi / 4), (3.5, 1.5 * np.sqrt(2), 1.5 * np.sqrt(2), 3.5)),
    ],
)
def test_wall_distances_on_hand_built_poses(pose, expected):
    np.testing.assert_allclose(_walls(*pose), expected, atol=1e-12)


def test_wall_distances_clip_and_broadcast():
    assert _walls(6.01, 0.0, 0.0)[0] == 0.0  # a pose pushed into the wall: 0, never negative
    poses = np.random.default_rng(0).uniform([-1.5, -3.0, -np.pi], [6.0, 3.0, np.pi], (5, 2, 3))
    walls = rules.wall_distances(poses)
    assert walls.shape == (5, 2, 4) and walls.min() >= 0.0 and walls.max() <= rules.WALL_RANGE
    np.testing.assert_array_equal(walls[3, 1], rules.wall_distances(poses[3, 1][None])[0])


def test_frame_sizes_and_layout():
    assert [rules.frame_size(s) for s in rules.STATES] == [6, 12, 10, 16, 14, 17, 19]
    robots = np.array([[[5.5, 0.0, 0.0], [2.0, 1.0, 0.3]]])
    pallet = np.array([[3.0, 0.0, 0.2]])
    last = np.array([[2, rules.NO_ACTION]])
    eq5 = rules.observation(robots, pallet)
    np.testing.assert_array_equal(rules.frame(robots, pallet, last, "paper"), eq5)  # eq. 5 itself
    np.testing.assert_array_equal(rules.frame(robots, pallet), eq5)
    both = rules.frame(robots, pallet, last, "last_action_walls")
    assert both.shape == (1, 2, 16)
    np.testing.assert_array_equal(both[..., :6], eq5)
    np.testing.assert_array_equal(both[0, :, 6:12], [np.eye(6)[2], np.zeros(6)])  # no action yet: zeros
    np.testing.assert_array_equal(both[..., 12:], rules.wall_distances(robots))
    np.testing.assert_array_equal(rules.frame(robots, pallet, last, "last_action"), both[..., :12])
    walls = rules.frame(robots, pallet, None, "walls")
    np.testing.assert_array_equal(walls, np.concatenate([eq5, both[..., 12:]], axis=-1))
    with pytest.raises(ValueError, match="needs the robots' previous actions"):
        rules.frame(robots, pallet, None, "last_action")
    with pytest.raises(ValueError, match="state must be one of"):
        rules.frame_size("lidar")
    with pytest.raises(ValueError, match="start_frames must be one of"):
        FrameStack(1, 1, 3, start_frames="ones")


def test_pallet_yaw_and_partner_on_hand_built_poses():
    # robot 0 at the origin facing east, robot 1 at (1, 1) facing north; the pallet turned by 45 degrees
    robots = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, np.pi / 2]])
    half = np.sqrt(0.5)
    np.testing.assert_allclose(
        rules.pallet_yaw(robots, np.array([3.0, 0.0, np.pi / 4])), [[0.0, 1.0], [0.0, -1.0]], atol=1e-12
    )  # 2 x 45 degrees from robot 0; 2 x (45 - 90) from robot 1
    np.testing.assert_allclose(  # the footprint turned by 180 degrees is the same footprint
        rules.pallet_yaw(robots, np.array([3.0, 0.0, np.pi])),
        rules.pallet_yaw(robots, np.zeros(3)),
        atol=1e-12,
    )
    seen = rules.partner(robots)
    # robot 0 sees robot 1 sqrt(2) away at 45 degrees to its left, turned by +90 degrees
    np.testing.assert_allclose(seen[0], [np.sqrt(2), half, half, 0.0, 1.0], atol=1e-12)
    # robot 1 (facing north) sees robot 0 behind it to its left (at 135 degrees), turned by -90 degrees
    np.testing.assert_allclose(seen[1], [np.sqrt(2), -half, half, 0.0, -1.0], atol=1e-12)
    three = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.5, 0.0, np.pi]])
    np.testing.assert_array_equal(rules.partner_index(three), [2, 2, 0])  # the nearest other robot
    assert rules.partner(three)[1, 0] == pytest.approx(2.5)
    with pytest.raises(ValueError, match="needs two or more robots"):
        rules.partner(robots[:1])


def test_the_cooperation_parts_come_after_the_robots_own():
    robots = np.array([[[5.5, 0.0, 0.0], [2.0, 1.0, 0.3]]])
    pallet = np.array([[3.0, 0.0, 0.2]])
    last = np.array([[2, 4]])
    full = rules.frame(robots, pallet, last, "last_action_pallet_yaw_partner")
    assert full.shape == (1, 2, 19)
    np.testing.assert_array_equal(full[..., :12], rules.frame(robots, pallet, last, "last_action"))
    np.testing.assert_array_equal(full[..., 12:14], rules.pallet_yaw(robots, pallet))
    np.testing.assert_array_equal(full[..., 14:], rules.partner(robots))
    np.testing.assert_array_equal(
        rules.frame(robots, pallet, last, "last_action_partner")[..., 12:], full[..., 14:]
    )
    assert rules.reads_prefix("last_action", "last_action_pallet_yaw_partner")
    assert rules.reads_prefix("paper", "walls") and rules.reads_prefix("walls", "walls")
    assert not rules.reads_prefix("walls", "last_action_partner")
    assert not rules.reads_prefix("last_action_partner", "last_action")
    with pytest.raises(ValueError, match="num_robots must be >= 2"):
        SceneSettings(state="last_action_partner")


@pytest.mark.parametrize("state", rules.STATES)
def test_frames_lie_in_their_bounds(state):
    rng = np.random.default_rng(1)
    robots, pallet = rules.sample_spawn(rng, 50, 2, rules.NUM_STAGES)
    last = rng.integers(-1, 6, (50, 2))
    frame = rules.frame(robots, pallet, last, state)
    low, high = rules.frame_bounds(state)
    assert low.shape == high.shape == (rules.frame_size(state),)
    assert (frame >= low).all() and (frame <= high).all()


# --- the simulator's previous actions -----------------------------------------------------------------
def test_the_next_frame_holds_the_action_taken_and_a_new_episode_none():
    settings = SceneSettings(num_robots=2, pallet_mass=0.3, max_steps=3, state="last_action_walls")
    with BatchedTransport(3, settings, seed=0, nthread=1) as sim:
        first = sim.reset()
        assert first.shape == (3, 2, 16) and not first[..., 6:12].any()  # first frame: zeros
        actions = np.array([[0, 5], [3, 1], [4, 2]])
        obs, *_ = sim.step(actions)
        np.testing.assert_array_equal(obs[..., 6:12], np.eye(6)[actions])
        np.testing.assert_array_equal(sim.last_actions, actions)
        np.testing.assert_array_equal(obs, sim.observe())
        np.testing.assert_allclose(obs[..., 12:], rules.wall_distances(sim.poses()[0]))
        sim.reset(mask=np.array([False, True, False]))  # a spawn clears that env's previous actions only
        assert not sim.observe()[1, :, 6:12].any()
        np.testing.assert_array_equal(sim.observe()[[0, 2], :, 6:12], np.eye(6)[actions[[0, 2]]])
        saved = sim.state_dict()
        for _ in range(2):
            obs, _, _, truncated, info = sim.step(actions)
        assert truncated[[0, 2]].all()  # T = 3 ...
        obs, _, _, _, info = sim.step(actions)
        assert info["reset"][[0, 2]].all() and not obs[[0, 2], :, 6:12].any()  # ... the autoreset: none
        np.testing.assert_array_equal(obs[1, :, 6:12], np.eye(6)[actions[1]])
        sim.load_state_dict(saved)
        np.testing.assert_array_equal(sim.observe()[1, :, 6:12], np.zeros((2, 6)))
        np.testing.assert_array_equal(sim.last_actions[[0, 2]], actions[[0, 2]])


def test_start_frames_zeros_leaves_only_the_first_frame():
    obs = np.arange(12, dtype=np.float32).reshape(2, 1, 6) + 1
    repeat, zeros = FrameStack(2, 1, 3), FrameStack(2, 1, 3, start_frames="zeros")
    for stack in (repeat, zeros):
        stack.reset(obs)
    np.testing.assert_array_equal(repeat.history, np.repeat(obs[:, :, None], 3, axis=2))
    np.testing.assert_array_equal(zeros.history[:, :, :2], 0.0)
    np.testing.assert_array_equal(zeros.history[:, :, 2], obs)
    zeros.push(obs + 100)
    zeros.reset(obs + 200, np.array([False, True]))
    np.testing.assert_array_equal(zeros.history[0, 0], [np.zeros(6), obs[0, 0], obs[0, 0] + 100])
    np.testing.assert_array_equal(zeros.history[1, 0], [np.zeros(6), np.zeros(6), obs[1, 0] + 200])
    assert FrameStack(1, 2, 3, state="walls").history.shape == (1, 2, 3, 10)


# --- through training, the stored model, reuse and the evaluation -------------------------------------
@pytest.fixture(scope="module")
def last_action_run(tmp_path_factory):
    experiment = load_experiment("config/extensions.yaml", "single_region_last_action_zeros", TINY)
    return train(experiment, 0, tmp_path_factory.mktemp("la"), device="cpu", quiet=True, nthread=1)


def test_a_run_stores_its_state_and_its_policy_reads_it(last_action_run):
    (net,), stored = load_model(last_action_run)
    assert (stored["experiment"]["state"], stored["experiment"]["start_frames"]) == ("last_action", "zeros")
    assert stored["n_inputs"] == net.layers[0].in_features == 3 * 12
    policy = paper_repro.load_policy(last_action_run)
    assert (policy.state, policy.start_frames, policy.frame_size) == ("last_action", "zeros", 12)
    with pytest.raises(ValueError, match=r"shape \(E, 1, 12\) \(state 'last_action'\)"):
        policy(np.zeros((2, 1, 6)))
    obs = np.random.default_rng(0).normal(size=(2, 1, 12)).astype(np.float32)
    policy(obs)
    np.testing.assert_array_equal(policy.joint_frames(), np.concatenate([np.zeros((2, 24)), obs[:, 0]], 1))


def test_q_single_on_each_robot_reads_each_robots_own_previous_action(last_action_run, tmp_path):
    setup = evaluation_setup(last_action_run, 3, pallet_mass=0.3, num_robots=2)
    assert setup.scene.state == "last_action" and setup.policy.state == "last_action"
    out = tmp_path / "e.json"
    summary = evaluate_run(last_action_run, episodes=3, pallet_mass=0.3, num_robots=2, out=out)
    assert summary["episodes"] == 3


def test_policy_reuse_refuses_a_q_single_of_another_state(last_action_run):
    multi = load_experiment("config/extensions.yaml", "multi_reuse", TINY | {"state": "paper"})
    with pytest.raises(ValueError, match="state 'last_action', this experiment multi_reuse has state 'paper"):
        load_q_single(last_action_run, multi)
    same_state = multi.replace(state="last_action")
    with pytest.raises(ValueError, match="start_frames 'zeros', .* has start_frames 'repeat'"):
        load_q_single(last_action_run, same_state)
    net, frames = load_q_single(last_action_run, same_state.replace(start_frames="zeros"))
    assert frames == 3 and net.layers[0].in_features == 36


def test_qpolicy_defaults_are_eq5():
    policy = QPolicy([], 1, 3)
    assert (policy.state, policy.start_frames, policy.frame_size) == ("paper", "repeat", 6)


# --- the envs -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("state", rules.STATES)
def test_env_observation_spaces_follow_the_state(state):
    size = rules.frame_size(state)
    # one robot, or (a state that shows the partner) two whose joint action 3 is (0, 3) and 1 is (0, 1)
    one = SceneSettings(state=state) if not rules.has_partner(state) else TWO_ROBOTS.replace(state=state)
    robots = one.num_robots
    env = TransportEnv(one, frames=3, start_frames="zeros")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (robots * 3 * size,) and env.observation_space.contains(obs)
    assert not obs[: 2 * size].any()  # zeros before the first frame
    for action in (3, 1):
        obs, *_ = env.step(action)
        assert env.observation_space.contains(obs)
    if rules.has_last_action(state):
        frames = obs.reshape(robots, 3, size)[-1]  # oldest first: the first frame, after 3, after 1
        np.testing.assert_array_equal(frames[:, 6:12], [np.zeros(6), np.eye(6)[3], np.eye(6)[1]])
    env.close()
    vec = TransportVectorEnv(2, one, frames=2, nthread=1)
    assert vec.single_observation_space.shape == (robots * 2 * size,)
    vec.close()
    two = TransportParallelEnv(SceneSettings(num_robots=2, pallet_mass=0.3, state=state))
    observations, _ = two.reset(seed=0)
    assert two.observation_space("robot_0").shape == (3 * size,)
    assert two.state_space.shape == (6 * size,)
    assert all(two.observation_space(a).contains(o) for a, o in observations.items())
    two.close()


# --- state: paper is today's eq. 5, number for number --------------------------------------------------
def test_a_stored_eq5_run_reproduces_its_committed_test_episodes():
    """The committed single_region_paper_state seed 0 network (today's default with eq. 5's state) on the
    first test starts: every episode as its committed per-episode evaluation has it (17 digits)."""
    from pathlib import Path

    import pandas as pd

    from paper_repro.run.evaluate import evaluate_policy
    from paper_repro.run.files import run_file

    root = Path(__file__).resolve().parent.parent
    run = root / "data" / "reference" / "single_region_paper_state" / "seed0"
    setup = evaluation_setup(run, 200)
    assert setup.scene.state == "paper" and setup.policy.start_frames == "repeat"
    n = 6
    starts = (setup.starts[0][:n], setup.starts[1][:n])
    rows = evaluate_policy(setup.policy, setup.scene, starts, nthread=1)
    committed = pd.read_csv(run_file(run, "eval_noise0.csv"), dtype=str).head(n).to_dict("records")
    for row, stored in zip(rows, committed, strict=True):
        assert (int(row["steps"]), int(row["success"])) == (int(stored["steps"]), int(stored["success"]))
        for key in ("reward", "pallet_distance", "robot_distance"):
            assert float(row[key]) == float(stored[key]), key


def test_q_multi_iql_and_policy_reuse_read_the_bigger_frames(last_action_run, tmp_path):
    multi = load_experiment("config/extensions.yaml", "multi_dqn", TINY | {"state": "walls"})
    assert DQNTraining(multi, 0, nthread=1).learners[0].online.n_inputs == 2 * 3 * 10
    iql = DQNTraining(multi.replace(learner="iql"), 0, nthread=1)
    assert [learner.online.n_inputs for learner in iql.learners] == [3 * 10, 3 * 10]
    reuse = load_experiment(
        "config/extensions.yaml", "multi_reuse", TINY | {"state": "last_action", "start_frames": "zeros"}
    )
    q_single = load_q_single(last_action_run, reuse)
    training = DQNTraining(reuse, 0, nthread=1, q_single=q_single)
    training.start_episodes()
    assert training.frames.history.shape == (2, 2, 3, 12) and not training.frames.history[:, :, :2].any()
    actions, _ = training.act(np.zeros(2), np.ones(2))  # psi 1: Q_single on each robot's own frames
    own = training.frames.history.reshape(4, -1)
    np.testing.assert_array_equal(actions.reshape(-1), greedy(q_single[0], own, "cpu"))
    obs, *_ = training.sim.step(actions)
    np.testing.assert_array_equal(obs[..., 6:12], np.eye(6)[actions])
    run = train(reuse, 0, tmp_path / "reuse", device="cpu", quiet=True, nthread=1, reuse_from=last_action_run)
    assert load_model(run)[1]["n_inputs"] == 2 * 3 * 12


def test_a_residual_q_multi_sees_the_partner_where_its_pair_reads_its_own_frames(last_action_run, tmp_path):
    state = "last_action_pallet_yaw_partner"
    reuse = load_experiment(
        "config/extensions.yaml", "multi_region_reuse_residual_centred_l2",
        TINY | {"state": state, "start_frames": "zeros"},
    )  # fmt: skip
    q_single = load_q_single(last_action_run, reuse)  # a Q_single of eq. 5 and its previous action
    training = DQNTraining(reuse, 0, nthread=1, q_single=q_single)
    training.start_episodes()
    training.sim.step(np.zeros((2, 2), dtype=int))
    obs = training.sim.observe()
    training.frames.push(obs)
    assert training.frames.history.shape == (2, 2, 3, 19)
    own = training.frames.history[..., :12].reshape(4, -1)  # each robot's frames as Q_single saw them
    actions, _ = training.act(np.zeros(2), np.ones(2))  # psi 1: Q_single acts on its own part
    np.testing.assert_array_equal(actions.reshape(-1), greedy(q_single[0], own, "cpu"))
    (learner,) = training.learners
    joint = torch.from_numpy(training.frames.joint())
    with torch.no_grad():
        single = q_single[0](torch.from_numpy(own)).reshape(2, 12)
        np.testing.assert_allclose(training.pair.robot_values(joint), single, rtol=1e-6)
        assert learner.online.n_inputs == 2 * 3 * 19  # R reads every frame whole
    run = train(
        reuse, 0, tmp_path / "partner", device="cpu", quiet=True, nthread=1, reuse_from=last_action_run
    )
    (net,), stored = load_model(run)
    assert stored["experiment"]["state"] == state and net.prior.single_frame_size == 12
    summary = evaluate_run(run, episodes=2, out=tmp_path / "e.json", nthread=1)
    assert summary["episodes"] == 2
    walls = reuse.replace(state="walls")
    with pytest.raises(ValueError, match="Q_single was trained with state 'last_action'"):
        load_q_single(last_action_run, walls)
