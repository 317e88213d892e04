"""The composer task: specs, spawn, eq. 7 through the environment, episode ends, bad input."""

import dataclasses

import numpy as np
import pytest
from dm_control import composer

from paper_repro import rules, scene
from paper_repro.scene.settings import SceneSettings


def test_load_returns_a_composer_environment_with_the_paper_specs():
    env = scene.load(SceneSettings(num_robots=2, pallet_mass=0.3), seed=0)
    assert isinstance(env, composer.Environment)
    spec = env.action_spec()
    assert spec.shape == (2,) and spec.minimum == 0 and spec.maximum == 5
    ts = env.reset()
    assert ts.observation["state"].shape == (2, 6)
    robots, pallet = env.task.poses(env.physics)
    np.testing.assert_allclose(ts.observation["state"], rules.observation(robots, pallet))
    # The paper's 0.3 kg pallet is the heavy one: 60 kg, 22.9 N of floor friction (scene/pallet.py).
    assert env.physics.model.body("pallet/body").mass[0] == pytest.approx(60.0)
    assert env.physics.model.joint("pallet/x").frictionloss[0] == pytest.approx(22.86, abs=0.01)
    light_env = scene.load(SceneSettings(num_robots=1, pallet_mass=0.1), seed=0)
    light = light_env.physics.model
    assert light.body("pallet/body").mass[0] == pytest.approx(0.1)
    assert light.joint("pallet/x").frictionloss[0] == pytest.approx(1.962)


def test_reset_spawns_in_the_stage_region():
    env = scene.load(stage=1, seed=1)
    x0, x1, y0, y1 = rules.region(1)
    for _ in range(10):
        env.reset()
        robots, pallet = env.task.poses(env.physics)
        for x, y, _ in (*robots, pallet):
            assert x0 <= x <= x1 and y0 <= y <= y1
        assert rules.spawn_is_valid(robots, pallet)


def test_same_seed_same_spawn():
    a, b = scene.load(seed=7), scene.load(seed=7)
    a.reset(), b.reset()
    for x, y in zip(a.task.poses(a.physics), b.task.poses(b.physics), strict=True):
        np.testing.assert_array_equal(x, y)


def test_success_terminates_with_discount_zero():
    env = scene.load(seed=0)
    env.reset()
    # The pallet 0.35 m west of the goal, the robot right behind it: a few forward steps push it in.
    env.task.set_poses(env.physics, [[5.0 - 0.35 - 0.6 - 0.08, 0.0, 0.0]], [5.0 - 0.35, 0.0, 0.0])
    for _ in range(10):
        ts = env.step(np.array([0]))
        if ts.last():
            break
    assert ts.last() and ts.reward == 1.0 and ts.discount == 0.0
    assert rules.success(env.task.poses(env.physics)[1])


def test_truncation_after_max_steps_with_discount_one():
    env = scene.load(SceneSettings(max_steps=4), seed=0)
    env.reset()
    steps = [env.step(np.array([1])) for _ in range(4)]
    assert [ts.last() for ts in steps] == [False, False, False, True]
    assert steps[-1].discount == 1.0


def test_wall_contact_inside_the_control_step_is_penalised():
    """The robot starts with its back pressed 3 mm into the west wall and drives away: it touches the wall
    only at the first substep, yet the step earns eq. 7's robot-wall penalty."""
    env = scene.load(SceneSettings(control_period=0.5), seed=0)
    env.reset()
    back = rules.ROBOT_HALF[0] - rules.ROBOT_BOX_OFFSET
    env.task.set_poses(env.physics, [[rules.ARENA_X[0] + back - 0.003, 0.0, 0.0]], [3.0, 0.0, 0.0])
    ts = env.step(np.array([0]))
    robots, pallet = env.task.poses(env.physics)
    assert not rules.wall_contacts(robots, pallet)[1].any()  # clear of the wall at the end of the step
    assert ts.reward == pytest.approx(rules.REWARD_ROBOT_WALL)


def test_pallet_wall_contact_penalty():
    env = scene.load(seed=0)
    env.reset()
    # Push the pallet north into the wall: robot south of it, facing north.
    pallet_y = rules.ARENA_Y[1] - 0.4 - 0.05
    env.task.set_poses(env.physics, [[2.0, pallet_y - 0.4 - 0.08, np.pi / 2]], [2.0, pallet_y, 0.0])
    rewards = [env.step(np.array([0])).reward for _ in range(5)]
    assert rewards[-1] == pytest.approx(rules.REWARD_PALLET_WALL)


def test_action_noise_changes_the_motion():
    quiet, noisy = scene.load(seed=0), scene.load(SceneSettings(action_noise=1.0), seed=0)
    for env in (quiet, noisy):
        env.reset()
        env.task.set_poses(env.physics, [[1.0, 0.0, 0.0]], [4.0, -2.0, 0.0])
        for _ in range(5):
            env.step(np.array([0]))
    assert not np.allclose(quiet.task.poses(quiet.physics)[0], noisy.task.poses(noisy.physics)[0])
    assert quiet.task.poses(quiet.physics)[0][0, 1] == pytest.approx(0.0, abs=1e-9)  # straight line


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_robots": 5}, "num_robots must be one of"),
        ({"pallet_mass": -0.1}, "pallet_mass must be"),
        ({"action_noise": -1.0}, "action_noise must be"),
        ({"stage": 5}, "stage must be an integer in 1..4"),
        ({"control_period": 0.015}, "control_period must be a positive multiple"),
        ({"max_steps": 0}, "max_steps must be a positive integer"),
        ({"wall_penalty_scale": -1.0}, "wall_penalty_scale must be"),
        ({"together_weight": -1.0}, "together_weight must be"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_them(kwargs, message):
    stage = kwargs.pop("stage", 4)
    with pytest.raises(ValueError, match=message):
        scene.load(SceneSettings(**kwargs), stage=stage)


def test_bad_actions_raise_value_errors():
    env = scene.load(SceneSettings(num_robots=2), seed=0)
    env.reset()
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(np.array([0]))
    with pytest.raises(ValueError, match="actions must be integers in 0..5"):
        env.step(np.array([0, 7]))


def test_scene_settings_of_every_experiment_are_its_scene_keys():
    """One place turns an experiment into a scene; the task, the simulator and the envs keep that object."""
    from paper_repro.config import load_config, resolve
    from paper_repro.envs import TransportEnv
    from paper_repro.sim import BatchedTransport

    config = load_config("config/extensions.yaml")
    for name in config["experiments"]:
        e = resolve(config, name)
        settings = SceneSettings.of(e)
        assert dataclasses.asdict(settings) == {k: getattr(e, k) for k in dataclasses.asdict(settings)}
    settings = SceneSettings(num_robots=2, pallet_mass=0.3, max_steps=7)
    sim = BatchedTransport(1, settings, nthread=1)
    assert sim.settings is settings and sim.task.settings is settings and sim.max_steps == 7
    assert TransportEnv(settings)._core.sim.settings is settings
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.max_steps = 8  # type: ignore[misc]
    with pytest.raises(ValueError, match="max_steps must be a positive integer"):
        settings.replace(max_steps=0)
    sim.set_action_noise(0.5)  # the one setting that changes on a built simulator
    assert sim.settings == settings.replace(action_noise=0.5)


def test_each_composer_episode_draws_its_sigma_from_several():
    env = scene.load(SceneSettings(action_noise=(0.0, 2.0)), seed=0)
    drawn = set()
    for _ in range(12):
        env.reset()
        drawn.add(env.task.action_noise)
    assert drawn == {0.0, 2.0}
    env = scene.load(SceneSettings(action_noise=(0.0,)), seed=0)  # sigma 0 drawn: a straight line
    env.reset()
    env.task.set_poses(env.physics, [[1.0, 0.0, 0.0]], [4.0, -2.0, 0.0])
    for _ in range(5):
        env.step(np.array([0]))
    assert env.task.poses(env.physics)[0][0, 1] == pytest.approx(0.0, abs=1e-9)
