"""BatchedTransport: equal to the composer environment, deterministic, resets, bad input."""

import numpy as np
import pytest

from paper_repro import rules, scene
from paper_repro.scene.settings import DEFAULT_CONTROL_PERIOD, SceneSettings
from paper_repro.sim import BatchedTransport

# (num_robots, pallet_mass, robots, pallet): the robots first push the pallet into a wall.
PUSH_INTO_WALL = {
    "one robot, south wall": (1, 0.1, [[3.0, -2.4 + 0.4 + 0.08, -np.pi / 2]], [3.0, -2.4, 0.0]),
    "two robots, east wall": (2, 0.3, [[4.22, 0.6, 0.0], [4.22, 1.0, 0.0]], [4.9, 0.8, 0.0]),
    "three robots, east wall": (3, 0.3, [[4.22, y, 0.0] for y in (0.52, 0.8, 1.08)], [4.9, 0.8, 0.0]),
    "four robots, north wall": (
        4,
        1.0,
        [[x, 1.82, np.pi / 2] for x in (1.58, 1.86, 2.14, 2.42)],
        [2.0, 2.3, 0.0],
    ),
}


# (wall_penalty, wall_penalty_scale, together_weight, state, floor_friction): every wall penalty with eq. 5
# (the added one scaled, with the together term), every state with the printed penalty, and the isotropic
# floor friction
SCENE_VARIANTS = (
    [("replace", 1.0, 0.0, "paper", "axes"), ("add", 10.0, 0.2, "paper", "axes")]
    + [("replace", 1.0, 0.0, s, "axes") for s in rules.STATES if s != "paper"]
    + [("replace", 1.0, 0.0, "paper", "isotropic")]
)


@pytest.mark.parametrize(
    ("wall_penalty", "wall_penalty_scale", "together_weight", "state", "floor_friction"), SCENE_VARIANTS
)
@pytest.mark.parametrize("case", PUSH_INTO_WALL)
def test_batched_equals_composer_over_300_steps_with_contacts(
    case, wall_penalty, wall_penalty_scale, together_weight, state, floor_friction
):
    num_robots, mass, robots, pallet = PUSH_INTO_WALL[case]
    if rules.has_partner(state) and num_robots == 1:
        pytest.skip("a state that shows the partner needs two robots")
    if floor_friction == "axes" and mass == 1.0:
        pytest.skip("the four robots' pallet is defined on the isotropic floor only")
    actions = np.random.default_rng(3).integers(0, 6, (300, num_robots))  # one that also hits a wall
    actions[:40] = 0  # push straight into the wall first
    settings = SceneSettings(
        num_robots=num_robots, pallet_mass=mass, max_steps=1000, wall_penalty=wall_penalty,
        wall_penalty_scale=wall_penalty_scale, together_weight=together_weight, state=state,
        floor_friction=floor_friction,
    )  # fmt: skip
    env = scene.load(settings)
    env.reset()
    env.task.set_poses(env.physics, robots, pallet)
    sim = BatchedTransport(1, settings, nthread=1)
    sim.set_poses(np.array([robots]), np.array([pallet]))
    first = sim.observe()[0]
    np.testing.assert_allclose(first, env.task.observation(env.physics), atol=1e-6, rtol=0)
    assert first.shape == (num_robots, rules.frame_size(state))
    if rules.has_last_action(state):  # no previous action yet
        assert not first[:, 6:12].any()
    pallet_walls = robot_walls = 0
    together = {float(rules.together(np.array(robots), np.array(pallet)))}
    for a in actions:
        ts = env.step(a)
        obs, reward, terminated, truncated, info = sim.step(a[None])
        robot_pose, pallet_pose = env.task.poses(env.physics)
        np.testing.assert_allclose(info["robot_poses"][0], robot_pose, atol=1e-6, rtol=0)
        np.testing.assert_allclose(info["pallet_pose"][0], pallet_pose, atol=1e-6, rtol=0)
        np.testing.assert_allclose(obs[0], ts.observation["state"], atol=1e-6, rtol=0)
        if state == "paper":
            np.testing.assert_array_equal(obs[0], rules.observation(*sim.poses())[0])
        if rules.has_last_action(state):
            np.testing.assert_array_equal(obs[0][:, 6:12], np.eye(6)[a])
        assert reward[0] == pytest.approx(ts.reward, abs=1e-9)
        assert not terminated[0] and not truncated[0] and not ts.last()
        pallet_walls += info["pallet_wall"][0]
        robot_walls += info["robot_wall"][0].any()
        together.add(float(rules.together(robot_pose, pallet_pose)))
    assert pallet_walls > 10  # the pallet was pushed against the wall ...
    assert np.abs(np.array(pallet_pose) - pallet).max() > 0.2  # ... so the robots moved it
    if num_robots == 2:
        assert robot_walls > 0
        assert len(together) > 2  # the robots pushed side by side, and at other angles, and apart


def _random_rollout(sim: BatchedTransport, steps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = [sim.reset(stage=2)]
    for _ in range(steps):
        obs, reward, *_ = sim.step(rng.integers(0, 6, (sim.num_envs, sim.num_robots)))
        out += [obs, reward]
    return out


def test_same_seed_same_spawns_and_trajectories_whatever_the_thread_count():
    a = _random_rollout(
        BatchedTransport(6, SceneSettings(num_robots=2, pallet_mass=0.3), seed=3, nthread=0), 40
    )
    b = _random_rollout(
        BatchedTransport(6, SceneSettings(num_robots=2, pallet_mass=0.3), seed=3, nthread=2), 40
    )
    c = _random_rollout(
        BatchedTransport(6, SceneSettings(num_robots=2, pallet_mass=0.3), seed=4, nthread=2), 40
    )
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_action_noise_is_seeded():
    a = _random_rollout(BatchedTransport(3, SceneSettings(action_noise=1.0), seed=1), 10)
    b = _random_rollout(BatchedTransport(3, SceneSettings(action_noise=1.0), seed=1), 10)
    quiet = _random_rollout(BatchedTransport(3, SceneSettings(action_noise=0.0), seed=1), 10)
    np.testing.assert_array_equal(a[-1], b[-1])
    np.testing.assert_array_equal(a[0], quiet[0])  # noise draws do not shift the spawns
    assert not np.allclose(a[-2], quiet[-2])


def test_finished_envs_reset_at_the_next_step_with_the_set_stage():
    sim = BatchedTransport(5, SceneSettings(max_steps=3), seed=0)
    sim.reset(stage=4)
    zeros = np.zeros((5, 1), dtype=int)
    for _ in range(2):
        *_, truncated, info = sim.step(zeros)
        assert not truncated.any()
    obs, reward, terminated, truncated, info = sim.step(zeros)
    assert truncated.all() and not terminated.any()
    np.testing.assert_array_equal(info["final_observation"], obs)
    sim.set_stage(np.array([1, 1, 1, 1, 1]))
    obs, reward, terminated, truncated, info = sim.step(zeros)
    assert info["reset"].all() and (reward == 0).all() and (info["steps"] == 0).all()
    robots, pallet = sim.poses()
    x0, x1, y0, y1 = rules.region(1)
    assert ((pallet[:, 0] >= x0) & (pallet[:, 0] <= x1) & (pallet[:, 1] >= y0) & (pallet[:, 1] <= y1)).all()
    np.testing.assert_allclose(obs, rules.observation(robots, pallet))
    *_, info = sim.step(zeros)
    assert not info["reset"].any() and (info["steps"] == 1).all()


def test_success_terminates_and_explicit_reset_of_some_envs():
    sim = BatchedTransport(2, seed=0)
    sim.reset()
    near_goal = [5.0 - 0.35, 0.0, 0.0]
    sim.set_poses(
        np.array([[[near_goal[0] - 0.68, 0.0, 0.0]], [[1.0, 0.0, 0.0]]]), np.array([near_goal, [3.0, 2.0, 0]])
    )
    for _ in range(10):
        obs, reward, terminated, truncated, info = sim.step(np.zeros((2, 1), dtype=int))
        if terminated[0]:
            break
    assert terminated.tolist() == [True, False] and reward[0] == 1.0
    before = sim.poses()[0][1].copy()
    sim.reset(stage=1, mask=np.array([True, False]))
    np.testing.assert_array_equal(sim.poses()[0][1], before)  # env 1 untouched
    *_, info = sim.step(np.zeros((2, 1), dtype=int))
    assert not info["reset"].any()


def test_bad_input_raises_value_errors():
    sim = BatchedTransport(2, SceneSettings(num_robots=2, pallet_mass=0.3))
    sim.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 2\)"):
        sim.step(np.zeros((2, 1), dtype=int))
    with pytest.raises(ValueError, match="actions must be integers in 0..5"):
        sim.step(np.full((2, 2), -1))
    with pytest.raises(ValueError, match="stage must be an integer in 1..4"):
        sim.set_stage(0)
    with pytest.raises(ValueError, match="robot_poses must have shape"):
        sim.set_poses(np.zeros((2, 1, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        BatchedTransport(0)
    with pytest.raises(ValueError, match="num_robots must be one of"):
        BatchedTransport(1, SceneSettings(num_robots=5))
    with pytest.raises(ValueError, match="pallet_mass must be"):
        BatchedTransport(1, SceneSettings(pallet_mass=-1.0))
    with pytest.raises(ValueError, match="action_noise must be"):
        BatchedTransport(1, SceneSettings(action_noise=-1.0))


def test_model_is_the_composer_scene():
    sim = BatchedTransport(1, SceneSettings(num_robots=2))
    env = scene.load(SceneSettings(num_robots=2))
    assert sim.model.nq == env.physics.model.nq == 9
    assert sim.n_substeps == round(DEFAULT_CONTROL_PERIOD / sim.model.opt.timestep) == 25
    names = [sim.model.body(i).name for i in range(sim.model.nbody)]
    assert names == [env.physics.model.body(i).name for i in range(env.physics.model.nbody)]


def test_inactive_envs_stay_frozen():
    sim = BatchedTransport(3, seed=0)
    sim.reset()
    before = [p.copy() for p in sim.poses()]
    active = np.array([True, False, True])
    obs, reward, terminated, truncated, info = sim.step(np.zeros((3, 1), dtype=int), active=active)
    after = sim.poses()
    np.testing.assert_array_equal(after[0][1], before[0][1])
    np.testing.assert_array_equal(after[1][1], before[1][1])
    assert not np.array_equal(after[0][0], before[0][0])
    assert reward[1] == 0 and info["steps"].tolist() == [1, 0, 1]
    with pytest.raises(ValueError, match="active must have shape"):
        sim.step(np.zeros((3, 1), dtype=int), active=np.ones(2, dtype=bool))


def test_each_episode_draws_its_sigma_from_several():
    settings = SceneSettings(num_robots=2, pallet_mass=0.3, max_steps=4, action_noise=(0.0, 1.0))
    sim = BatchedTransport(12, settings, seed=5, nthread=1)
    quiet = BatchedTransport(12, settings.replace(action_noise=0.0), seed=5, nthread=1)
    np.testing.assert_array_equal(sim.reset(stage=2), quiet.reset(stage=2))  # the same spawns
    sigma = sim.action_noise
    assert set(sigma) == {0.0, 1.0}
    actions = np.zeros((12, 2), dtype=int)
    for _ in range(3):
        sim.step(actions)
        quiet.step(actions)
    still = sigma == 0.0  # an episode of sigma 0 moves as without noise, the others do not
    np.testing.assert_array_equal(sim.poses()[0][still], quiet.poses()[0][still])
    assert not np.isclose(sim.poses()[0][~still], quiet.poses()[0][~still]).all(axis=(1, 2)).any()
    saved = sim.state_dict()
    sim.step(actions)  # the episodes end (T = 4) ...
    sim.step(actions)  # ... and the next ones draw their sigma again
    assert not np.array_equal(sim.action_noise, sigma)
    sim.load_state_dict(saved)
    np.testing.assert_array_equal(sim.action_noise, sigma)
    sim.set_action_noise(0.5)  # one value: every env at once (an evaluation's sweep)
    np.testing.assert_array_equal(sim.action_noise, np.full(12, 0.5))
