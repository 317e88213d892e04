"""Drive calibration (issue: 'Drive and calibration'): the numbers the scene constants were chosen for."""

import numpy as np
import pytest
from dm_control import mjcf

from paper_repro import rules
from paper_repro.scene import turtlebot
from paper_repro.scene.task import TransportTask
from paper_repro.scene.warehouse import PHYSICS_TIMESTEP

FREE_ROBOT = [[1.0, 0.0, 0.0]]  # 2.5 m of free floor in every direction
FAR_PALLET = [4.5, -2.2, 0.0]


def _world(num_robots: int, pallet_mass: float):
    task = TransportTask(num_robots=num_robots, pallet_mass=pallet_mass)
    return task, mjcf.Physics.from_mjcf_model(task.root_entity.mjcf_model)


def _run(task, physics, v, w, seconds):
    drive, turn = task.actuator_indices(physics)
    physics.data.ctrl[drive] = v
    physics.data.ctrl[turn] = w
    speeds, yaw_rates = [], []
    for _ in range(round(seconds / PHYSICS_TIMESTEP)):
        physics.step()
        robot = physics.named.data.qvel
        speeds.append(np.hypot(robot["robot_0/x"][0], robot["robot_0/y"][0]))
        yaw_rates.append(robot["robot_0/yaw"][0])
    return np.array(speeds), np.array(yaw_rates)


def test_free_robot_reaches_95_percent_of_1_mps_within_half_a_second():
    task, physics = _world(1, 0.1)
    task.set_poses(physics, FREE_ROBOT, FAR_PALLET)
    speeds, _ = _run(task, physics, 1.0, 0.0, 0.5)
    assert speeds[-1] >= 0.95
    assert speeds.max() <= 1.0 + 1e-6  # tracks without overshoot


@pytest.mark.parametrize("v", [1.0, -1.0])
def test_free_robot_turns_at_0_3_rad_per_s(v):
    task, physics = _world(1, 0.1)
    task.set_poses(physics, FREE_ROBOT, FAR_PALLET)
    speeds, yaw_rates = _run(task, physics, v, 0.3, 2.0)
    assert yaw_rates[-1] == pytest.approx(0.3, rel=0.02)
    assert speeds[-1] == pytest.approx(1.0, rel=0.02)


def test_robot_does_not_slide_sideways_below_the_tyre_friction_limit():
    limit = turtlebot.TYRE_FRICTION * turtlebot.MASS * turtlebot.GRAVITY
    for force, slides in ((0.8 * limit, False), (1.5 * limit, True)):
        task, physics = _world(1, 0.1)
        task.set_poses(physics, FREE_ROBOT, FAR_PALLET)
        # A sideways (+y) force through the wheel axle, where the tyres hold the robot: xfrc_applied
        # acts at the centre of mass, 0.064 m behind the axle, so add the torque that moves it there.
        physics.named.data.xfrc_applied["robot_0/base", 1] = force
        physics.named.data.xfrc_applied["robot_0/base", 5] = -rules.ROBOT_BOX_OFFSET * force
        for _ in range(100):
            physics.step()
        moved = physics.named.data.qpos["robot_0/y"][0] - FREE_ROBOT[0][1]
        assert (moved > 0.05) == slides, (force, moved)


def _push(num_robots: int, pallet_mass: float, seconds: float = 5.0) -> float:
    """Robots side by side behind the pallet's 0.8 m face, 1 cm from it, driving forward for ``seconds``."""
    task, physics = _world(num_robots, pallet_mass)
    pallet_x = -0.4
    robot_x = pallet_x - rules.PALLET_HALF[0] - (rules.ROBOT_HALF[0] + rules.ROBOT_BOX_OFFSET) - 0.01
    ys = [0.0] if num_robots == 1 else [-0.2, 0.2]
    task.set_poses(physics, [[robot_x, y, 0.0] for y in ys], [pallet_x, 0.0, 0.0])
    _run(task, physics, 1.0, 0.0, seconds)
    return task.poses(physics)[1][0] - pallet_x


def test_one_robot_pushes_the_light_pallet_at_0_6_mps_or_more():
    assert _push(1, 0.1) / 5.0 >= 0.6


def test_one_robot_cannot_push_the_heavy_pallet():
    assert abs(_push(1, 0.3)) < 0.05


def test_two_robots_push_the_heavy_pallet_a_metre_in_5_s():
    assert _push(2, 0.3) >= 1.0
