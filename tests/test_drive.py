"""Drive calibration: the numbers the scene constants were chosen for (docs/modelling.md).

The heavy pallet against one robot (Sec. 7.1, 7.3: "a single robot ... cannot push a heavyweight pallet")
is checked over 60 s at the configured control period against every probe of ``paper_repro.probes``:
steady pushes, pivots, ramming, walls, corners and a random search. Net and largest displacement of the
pallet's centre stay under 0.10 m for each, on both floor frictions (measured worst: 0.067 m, ramming
back 1 / forward 2, on ``axes``; 0.068 m, the same ram at one end, and 0.093 m, a random sequence, on
``isotropic``).
"""

from pathlib import Path

import numpy as np
import pytest
from dm_control import mjcf

from paper_repro import probes, rules
from paper_repro.config import load_experiment
from paper_repro.scene import pallet, turtlebot
from paper_repro.scene.settings import SceneSettings
from paper_repro.scene.task import TransportTask
from paper_repro.scene.warehouse import PHYSICS_TIMESTEP
from paper_repro.sim import BatchedTransport

FREE_ROBOT = [[1.0, 0.0, 0.0]]  # 2.5 m of free floor in every direction
FAR_PALLET = [4.5, -2.2, 0.0]


def _world(num_robots: int, pallet_mass: float, floor_friction: str = "axes"):
    task = TransportTask(
        SceneSettings(num_robots=num_robots, pallet_mass=pallet_mass, floor_friction=floor_friction)
    )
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


def _push(
    num_robots: int,
    pallet_mass: float,
    floor_friction: str = "axes",
    heading: float = 0.0,
    seconds: float = 5.0,
) -> np.ndarray:
    """Robots side by side behind the pallet's 0.8 m face, 1 cm from it, driving forward for ``seconds``,
    the group turned by ``heading`` (rad) in the world: the pallet centre's displacement (x, y), m."""
    task, physics = _world(num_robots, pallet_mass, floor_friction)
    pallet = np.array([-0.4, 0.0])
    back = rules.PALLET_HALF[0] + (rules.ROBOT_HALF[0] + rules.ROBOT_BOX_OFFSET) + 0.01
    c, s = np.cos(heading), np.sin(heading)
    behind = [
        pallet + [c * -back - s * y, s * -back + c * y] for y in ([0.0] if num_robots == 1 else [-0.2, 0.2])
    ]
    task.set_poses(physics, [[*xy, heading] for xy in behind], [*pallet, heading])
    _run(task, physics, 1.0, 0.0, seconds)
    return task.poses(physics)[1][:2] - pallet


@pytest.mark.parametrize("floor_friction", ["axes", "isotropic"])
def test_one_robot_pushes_the_light_pallet_at_0_6_mps_or_more(floor_friction):
    assert _push(1, 0.1, floor_friction)[0] / 5.0 >= 0.6


@pytest.mark.parametrize("floor_friction", ["axes", "isotropic"])
def test_two_robots_push_the_heavy_pallet_a_metre_in_5_s(floor_friction):
    assert _push(2, 0.3, floor_friction)[0] >= 1.0


@pytest.mark.parametrize("degrees", [20, 30, 45])
def test_isotropic_friction_lets_two_robots_push_the_heavy_pallet_in_any_direction(degrees):
    """Coulomb's friction is a circle: the turned pair pushes the pallet as far, and where it heads."""
    heading = np.radians(degrees)
    moved = _push(2, 0.3, "isotropic", heading)
    assert np.linalg.norm(moved) >= 1.0
    assert np.degrees(np.arctan2(moved[1], moved[0])) == pytest.approx(degrees, abs=1.0)


def test_axes_friction_holds_the_heavy_pallet_against_two_robots_off_the_world_axes():
    """Per-joint friction is a square (every stored run): the pallet only slides along a world axis, and a
    push along the diagonal, which needs 1.41 times the friction, does not move it (docs/heavy_pallet.md)."""
    turned = {degrees: _push(2, 0.3, "axes", np.radians(degrees)) for degrees in (0, 20, 30, 45)}
    assert turned[0][0] >= 1.5
    assert abs(turned[20][1]) < 0.05 < turned[20][0] < 0.8  # along x, not where the robots head
    assert np.linalg.norm(turned[30]) < 0.1 and np.linalg.norm(turned[45]) < 0.02


# --- one robot and the heavy pallet, 60 s at the configured control period ------------------------------
HEAVY = load_experiment(Path(__file__).parents[1] / "config" / "paper.yaml", "multi_region_reuse")
LIMIT = 0.10  # m, net and largest displacement of the pallet's centre


@pytest.fixture(scope="module", params=["axes", "isotropic"])
def named_displacements(request) -> dict[str, tuple[float, float]]:
    """Every named probe's displacements, on each floor friction."""
    named = probes.named_probes(HEAVY.control_period)
    largest, net = probes.pallet_displacements(
        named, HEAVY.control_period, HEAVY.pallet_mass, floor_friction=request.param
    )
    return {p.name: (m, n) for p, m, n in zip(named, largest, net, strict=True)}


def _group(displacements: dict, prefix: str) -> dict:
    chosen = {name: d for name, d in displacements.items() if name.startswith(prefix)}
    assert chosen, prefix
    return chosen


@pytest.mark.parametrize(
    "prefix", ["push -x face", "push -y face", "pivot", "along the wall", "into the corner"]
)
def test_one_robot_cannot_move_the_heavy_pallet(named_displacements, prefix):
    for name, (largest, net) in _group(named_displacements, prefix).items():
        assert largest < LIMIT and net < LIMIT, (name, largest, net)


@pytest.mark.parametrize("backoff", probes.RAM_BACKOFFS)
def test_ramming_does_not_move_the_heavy_pallet(named_displacements, backoff):
    rams = _group(named_displacements, f"ram: back {backoff} /")
    assert len(rams) == 2 * (backoff + 3)  # forward runs backoff .. 2 * backoff + 2, centred and at one end
    for name, (largest, net) in rams.items():
        assert largest < LIMIT and net < LIMIT, (name, largest, net)


@pytest.mark.parametrize("floor_friction", ["axes", "isotropic"])
def test_no_random_sequence_moves_the_heavy_pallet(floor_friction):
    search = probes.search_probes()
    assert len(search) >= 256 and all(len(p.actions) == 120 for p in search)
    largest, net = probes.pallet_displacements(
        search, HEAVY.control_period, HEAVY.pallet_mass, floor_friction=floor_friction
    )
    worst = int(np.argmax(largest))
    assert largest[worst] < LIMIT and net.max() < LIMIT, (search[worst].name, largest[worst])


def test_the_probes_do_move_the_light_pallet():
    """The probes would notice a pallet that moves: the same starts move the light pallet by metres."""
    named = probes.named_probes(HEAVY.control_period)
    push = [p for p in named if p.name == "push -x face centred"]
    largest, _ = probes.pallet_displacements(push, HEAVY.control_period, pallet_mass=0.1)
    assert largest[0] > 1.0


def test_one_robot_steers_while_pushing_the_light_pallet():
    """Forward left / right for 3 s from contact: the robot turns with the pallet, 0.80 rad (0.9 rad free).
    A light pallet of 7.6 N friction held it to 0.32 rad, and to 0.001 rad with a 0.576 N m yaw limit."""
    pallet = probes.OPEN_FLOOR
    start = probes.contact_pose(pallet, "-x", 0.0)
    with BatchedTransport(2, SceneSettings(pallet_mass=0.1, control_period=0.5), nthread=1) as sim:
        sim.set_poses(np.stack([start, start])[:, None], np.stack([pallet, pallet]))
        for _ in range(6):
            sim.step(np.array([[probes.FORWARD_LEFT], [probes.FORWARD_RIGHT]]))
        robots, pallets = sim.poses()
    assert robots[0, 0, 2] > 0.6 and robots[1, 0, 2] < -0.6, robots[:, 0, 2]
    assert np.all(pallets[:, 0] - pallet[0] > 1.0)  # ... while pushing the pallet along


def _heavy_pallet_under(force: np.ndarray, torque: float) -> np.ndarray:
    """The isotropic heavy pallet's pose change (x, y, yaw) after 2 s of ``force`` (N, x and y) and
    ``torque`` (N m) through its centre."""
    task, physics = _world(1, 0.3, "isotropic")
    task.set_poses(physics, FREE_ROBOT, [3.0, 0.0, 0.0])
    physics.named.data.xfrc_applied["pallet/body", :2] = force
    physics.named.data.xfrc_applied["pallet/body", 5] = torque
    for _ in range(100):
        physics.step()
    return task.poses(physics)[1] - [3.0, 0.0, 0.0]


@pytest.mark.parametrize("degrees", [0, 30, 45])
def test_isotropic_friction_holds_below_mu_m_g_and_slides_above_it_in_every_direction(degrees):
    """The floor contact is Coulomb's circle: a force through the heavy pallet's centre moves it, along
    itself, exactly when it exceeds mu m g (``sliding_friction``: 25.4 N), whatever its direction; a torque
    turns it exactly when it exceeds mu m g r_blocks."""
    friction = pallet.PALLETS[0.3].sliding_friction("isotropic")
    phi = np.radians(degrees)
    for share, moves in ((0.9, False), (1.1, True)):
        moved = _heavy_pallet_under(share * friction * np.array([np.cos(phi), np.sin(phi)]), 0.0)[:2]
        assert (np.linalg.norm(moved) > 0.01) == moves, (share, moved)
        if moves:
            assert np.degrees(np.arctan2(moved[1], moved[0])) == pytest.approx(degrees, abs=0.5)
    for share, turns in ((0.9, False), (1.1, True)):
        turned = _heavy_pallet_under(np.zeros(2), share * friction * pallet.BLOCK_RADIUS)[2]
        assert (abs(turned) > 0.01) == turns, share


def test_one_robot_cannot_move_the_isotropic_heavy_pallet_pushing_anywhere():
    """``ONE_ROBOT_HOLD``: one robot's largest push put at a corner, square to the radius (the most torque
    with the force), sits on the edge of the isotropic heavy pallet's cone: 90% of it leaves the pallet
    still, 115% moves it (at 100% the soft contact creeps 4 mm and 0.009 rad in 2 s)."""
    corner = np.array([0.6, 0.4])
    direction = np.array([-corner[1], corner[0]]) / np.linalg.norm(corner)  # square to the radius
    for share, moves in ((0.9, False), (1.15, True)):
        force = share * turtlebot.DRIVE_FORCE
        change = _heavy_pallet_under(force * direction, force * pallet.CORNER_RADIUS)
        assert (np.linalg.norm(change[:2]) + abs(change[2]) > 0.01) == moves, share
