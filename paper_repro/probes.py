"""One robot against the heavy pallet: the probes behind "a single robot cannot push a heavyweight
pallet" (Sec. 7.1, 7.3), which tests/test_drive.py holds the scene to; beyond the paper, teams of N - 1
robots against the pallet of N (tests/test_many_robots.py).

Each probe is a start (robots in or near contact with the pallet) and a fixed sequence of Table 1 actions
for each robot; all probes run side by side in one :class:`~paper_repro.sim.BatchedTransport` at the given
control period, and each reports how far the pallet's centre got from where it started: the largest
distance during the sequence and the net distance at its end. ``python -m paper_repro probe-pallet``
prints them. ``strongest_push`` is the bound behind each pallet's friction: the strongest wrench a team can
put on the pallet's floor contact.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from paper_repro import rules
from paper_repro.scene.pallet import DEFAULT_FLOOR_FRICTION
from paper_repro.scene.settings import SceneSettings
from paper_repro.scene.turtlebot import DRIVE_FORCE
from paper_repro.sim import BatchedTransport

FORWARD, BACKWARD, FORWARD_LEFT, FORWARD_RIGHT = (
    rules.ACTION_NAMES.index(name) for name in ("forward", "backward", "forward left", "forward right")
)  # Table 1 indices
BACKWARD_ACTIONS = np.flatnonzero(rules.ACTION_V < 0)  # backward, backward left / right
FORWARD_ACTIONS = np.flatnonzero(rules.ACTION_V > 0)  # forward, forward left / right
OPEN_FLOOR = np.array([2.0, 0.0, 0.0])  # pallet pose with >= 1.7 m of free floor on every side
PROBE_SECONDS = 60.0
SEARCH_SEQUENCES = 256
SEARCH_STEPS = 120
RAM_BACKOFFS = (1, 2, 4)
FRONT = rules.ROBOT_HALF[0] + rules.ROBOT_BOX_OFFSET  # from the robot's pose (axle) to its front face
CONTACT_GAP = 0.01  # m between the robot's front face and the pallet at a probe's start
SIDE_BY_SIDE = 2 * rules.ROBOT_HALF[1] + 0.01  # m between the centres of robots side by side at a face
FACES = ("-x", "+x", "-y", "+y")
LEAN = math.pi / 4  # the most a push leans from a face's normal: the robot-pallet contact's friction, 1
# A robot turned by LEAN: its footprint's corner reaches 0.143 m towards the face from its pose (0.069 m
# square-on), and its footprint spans 0.376 m along the face.
LEANING_GAP = 0.1
LEANING_SPACING = 0.39


@dataclass(frozen=True)
class Probe:
    """The robots' starts ``robots (K, 3)`` (x, y, yaw), the pallet's ``pallet (x, y, yaw)`` and each
    robot's actions ``actions (S, K)``."""

    name: str
    robots: np.ndarray
    pallet: np.ndarray
    actions: np.ndarray


def contact_pose(pallet: np.ndarray, face: str, offset: float, gap: float = CONTACT_GAP, turn: float = 0.0):
    """The pose of a robot facing ``face`` of the pallet (``"-x"``, ``"+x"``, ``"-y"``, ``"+y"`` in the
    pallet's frame), ``offset`` m along that face from its centre, its front face ``gap`` m away, its
    heading turned by ``turn`` rad from square-on."""
    hx, hy = rules.PALLET_HALF
    local = {
        "-x": (-hx - FRONT - gap, offset, 0.0),
        "+x": (hx + FRONT + gap, offset, np.pi),
        "-y": (offset, -hy - FRONT - gap, np.pi / 2),
        "+y": (offset, hy + FRONT + gap, -np.pi / 2),
    }[face]
    c, s = np.cos(pallet[2]), np.sin(pallet[2])
    x, y, yaw = local
    return np.array([pallet[0] + c * x - s * y, pallet[1] + s * x + c * y, pallet[2] + yaw + turn])


def _repeat(pattern: list[int], steps: int, num_robots: int = 1) -> np.ndarray:
    """``pattern`` repeated to ``steps`` actions ``(steps, num_robots)``, the same for every robot."""
    return np.repeat(np.resize(np.asarray(pattern, dtype=np.int64), steps)[:, None], num_robots, axis=1)


def face_half(face: str) -> float:
    """Half the length of ``face`` (``FACES``): 0.4 m for the x faces, 0.6 m for the y faces."""
    return float(rules.PALLET_HALF[1] if face in ("-x", "+x") else rules.PALLET_HALF[0])


def side_by_side(pallet: np.ndarray, face: str, num_robots: int, shift: float = 0.0) -> np.ndarray:
    """``num_robots`` robots side by side at ``face`` (``SIDE_BY_SIDE`` apart, facing it), their middle
    ``shift`` m along it from its centre: ``(num_robots, 3)``."""
    offsets = (np.arange(num_robots) - (num_robots - 1) / 2) * SIDE_BY_SIDE + shift
    return np.stack([contact_pose(pallet, face, offset) for offset in offsets])


def ram_actions(backoff: int, forward: int, steps: int, num_robots: int = 1) -> np.ndarray:
    """``backoff`` steps backward, ``forward`` steps forward, repeated (``(steps, num_robots)``, every robot
    in step): driving into the pallet again and again with the momentum of a run-up."""
    return _repeat([BACKWARD] * backoff + [FORWARD] * forward, steps, num_robots)


def named_probes(control_period: float, seconds: float = PROBE_SECONDS, num_robots: int = 1) -> list[Probe]:
    """Steady pushes (centred and at either end of both faces), pivots (pushing at one end while
    turning), ramming with back-offs of 1, 2 and 4 steps (each with every forward run from as long as the
    back-off to two steps more than twice it, centred and at one end), and pushes and rams along a wall and
    into a corner; ``seconds`` long each. ``num_robots`` > 1: the same by a team side by side
    (``side_by_side``, every robot acting alike), then what only a team can do: a couple (robots at
    opposite ends of the two long faces), pushes on adjacent faces, and pushes leaning 45 degrees at
    either end of a long face (where ``strongest_push`` finds the strongest)."""
    steps = round(seconds / control_period)
    k = num_robots
    out: list[Probe] = []

    def add(name: str, robots: np.ndarray, pallet: np.ndarray, actions: np.ndarray) -> None:
        out.append(Probe(name, robots, pallet, actions))

    def end(face: str) -> float:
        """The team's shift along ``face`` that puts its last robot flush with a corner."""
        return face_half(face) - rules.ROBOT_HALF[1] - (k - 1) / 2 * SIDE_BY_SIDE

    for face in ("-x", "-y"):
        for where, shift in (("centred", 0.0), ("at one end", end(face)), ("at the other end", -end(face))):
            add(f"push {face} face {where}", side_by_side(OPEN_FLOOR, face, k, shift), OPEN_FLOOR,
                _repeat([FORWARD], steps, k))  # fmt: skip
    for where, shift in (("one end", end("-x")), ("the other end", -end("-x"))):
        for turn_name, action in (("left", FORWARD_LEFT), ("right", FORWARD_RIGHT)):
            add(f"pivot: push at {where}, turning {turn_name}", side_by_side(OPEN_FLOOR, "-x", k, shift),
                OPEN_FLOOR, _repeat([action], steps, k))  # fmt: skip
    for backoff in RAM_BACKOFFS:
        for forward in range(backoff, 2 * backoff + 3):
            for where, shift in (("centred", 0.0), ("at one end", end("-x"))):
                robots = side_by_side(OPEN_FLOOR, "-x", k, shift)
                add(f"ram: back {backoff} / forward {forward}, {where}", robots, OPEN_FLOOR,
                    ram_actions(backoff, forward, steps, k))  # fmt: skip
    # Against the south wall (1 cm away), pushed along it, or into the south-east corner.
    wall_y = rules.ARENA_Y[0] + rules.PALLET_HALF[1] + CONTACT_GAP
    along = np.array([1.0, wall_y, 0.0])
    corner = np.array([rules.ARENA_X[1] - rules.PALLET_HALF[0] - 0.3, wall_y, 0.0])
    for name, pallet, shift, actions in (
        ("along the wall: push", along, -end("-x"), _repeat([FORWARD], steps, k)),
        ("along the wall: push turning into it", along, -end("-x"), _repeat([FORWARD_RIGHT], steps, k)),
        ("along the wall: ram back 1 / forward 2", along, -end("-x"), ram_actions(1, 2, steps, k)),
        ("into the corner: push", corner, 0.0, _repeat([FORWARD], steps, k)),
        ("into the corner: ram back 1 / forward 2", corner, 0.0, ram_actions(1, 2, steps, k)),
        ("into the corner: ram back 2 / forward 3", corner, -end("-x"), ram_actions(2, 3, steps, k)),
    ):
        add(name, side_by_side(pallet, "-x", k, shift), pallet, actions)
    if k == 1:
        return out
    # What only a team can do: turn the pallet by a couple (the long faces' opposite ends: each face's
    # offsets run the same way in the pallet's frame), push it from two sides, and lean at one end of a
    # long face (where ``strongest_push`` puts them).
    south, north = (k + 1) // 2, k // 2
    shift = end("-y") + (k - south) / 2 * SIDE_BY_SIDE, end("-y") + (k - north) / 2 * SIDE_BY_SIDE
    couple = np.concatenate(
        [side_by_side(OPEN_FLOOR, "-y", south, shift[0]), side_by_side(OPEN_FLOOR, "+y", north, -shift[1])]
    )
    adjacent = np.concatenate([side_by_side(OPEN_FLOOR, "-x", 1), side_by_side(OPEN_FLOOR, "-y", k - 1)])
    for name, robots in (("couple at opposite ends of the long faces", couple), ("adjacent faces", adjacent)):
        add(f"{name}: push", robots, OPEN_FLOOR, _repeat([FORWARD], steps, k))
        add(f"{name}: ram back 1 / forward 2", robots, OPEN_FLOOR, ram_actions(1, 2, steps, k))
    spacing = LEANING_SPACING
    lean_end = face_half("-y") - spacing / 2 - (k - 1) / 2 * spacing
    for turn_name, turn in (("left", LEAN), ("right", -LEAN)):
        for where, sign in (("one end", 1.0), ("the other end", -1.0)):
            offsets = sign * lean_end + (np.arange(k) - (k - 1) / 2) * spacing
            robots = np.stack(
                [contact_pose(OPEN_FLOOR, "-y", o, gap=LEANING_GAP, turn=turn) for o in offsets]
            )
            add(f"leaning {turn_name} at {where} of the -y face: push", robots, OPEN_FLOOR,
                _repeat([FORWARD], steps, k))  # fmt: skip
    return out


def search_probes(
    sequences: int = SEARCH_SEQUENCES, steps: int = SEARCH_STEPS, seed: int = 0, num_robots: int = 1
) -> list[Probe]:
    """Random starts around the pallet (each robot at any face, any offset along it, 1-30 cm away, heading
    within 0.5 rad of square-on, no two robots overlapping; the pallet at a random yaw): half with
    uniformly random actions, half with random ram cycles (back 1-4 steps, forward 1-6 steps, each step
    turning or not at random), each robot its own; with a team, every other ram sequence has all robots
    ram in step."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(sequences):
        pallet = np.array([OPEN_FLOOR[0], OPEN_FLOOR[1], rng.uniform(-np.pi, np.pi)])
        robots: list[np.ndarray] = []
        faces: list[str] = []
        while len(robots) < num_robots:
            face = FACES[rng.integers(4)]
            half = face_half(face)
            robot = contact_pose(
                pallet,
                face,
                rng.uniform(-half, half),
                gap=rng.uniform(0.01, 0.3),
                turn=rng.uniform(-0.5, 0.5),
            )
            corners = rules.robot_corners(robot)
            if not any(rules.rectangles_overlap(corners, rules.robot_corners(other)) for other in robots):
                robots.append(robot)
                faces.append(face)
        in_step = num_robots > 1 and i % 4 == 3
        if i % 2 == 0:
            actions, kind = rng.integers(0, rules.NUM_ACTIONS, (steps, num_robots)), "random actions"
        else:
            columns = [_ram_cycles(rng, steps) for _ in range(1 if in_step else num_robots)]
            actions = np.stack(columns * num_robots if in_step else columns, axis=1)
            kind = "random rams in step" if in_step else "random rams"
        out.append(Probe(f"search {i}: {kind}, face {' '.join(faces)}", np.stack(robots), pallet, actions))
    return out


def _ram_cycles(rng: np.random.Generator, steps: int) -> np.ndarray:
    """``steps`` actions of random ram cycles: back 1-4 steps, forward 1-6 steps, each turning or not."""
    cycles = []
    while len(cycles) < steps:
        back = rng.choice(BACKWARD_ACTIONS, rng.integers(1, 5))
        ahead = rng.choice(FORWARD_ACTIONS, rng.integers(1, 7))
        cycles.extend([*back, *ahead])
    return np.asarray(cycles[:steps], dtype=np.int64)


def pallet_displacements(
    probes: list[Probe],
    control_period: float,
    pallet_mass: float = 0.3,
    nthread: int = 1,
    floor_friction: str = DEFAULT_FLOOR_FRICTION,
) -> tuple[np.ndarray, np.ndarray]:
    """Run every probe (all of the same length and team size) and return the pallet centre's largest and
    final distance from its start, ``(max (P,), net (P,))`` in m; ``floor_friction``: the scene's."""
    steps = {p.actions.shape for p in probes}
    if len(steps) != 1:
        raise ValueError(f"probes must all have the same actions' shape (steps, robots), got {sorted(steps)}")
    actions = np.stack([p.actions for p in probes])
    settings = SceneSettings(
        num_robots=actions.shape[2],
        pallet_mass=pallet_mass,
        control_period=control_period,
        max_steps=actions.shape[1] + 1,
        floor_friction=floor_friction,
    )
    with BatchedTransport(len(probes), settings, nthread=nthread) as sim:
        sim.set_poses(np.stack([p.robots for p in probes]), np.stack([p.pallet for p in probes]))
        start = sim.poses()[1][:, :2].copy()
        largest = np.zeros(len(probes))
        for t in range(actions.shape[1]):
            sim.step(actions[:, t])
            distance = np.linalg.norm(sim.poses()[1][:, :2] - start, axis=1)
            largest = np.maximum(largest, distance)
    return largest, distance


def probe_report(
    control_period: float,
    pallet_mass: float = 0.3,
    nthread: int = 1,
    floor_friction: str = DEFAULT_FLOOR_FRICTION,
    num_robots: int = 1,
) -> list[dict]:
    """Every named probe of ``num_robots`` robots and the worst of the search, as rows
    ``{probe, max_m, net_m}``."""
    rows = []
    named = named_probes(control_period, num_robots=num_robots)
    largest, net = pallet_displacements(named, control_period, pallet_mass, nthread, floor_friction)
    rows += [
        {"probe": p.name, "max_m": float(m), "net_m": float(n)}
        for p, m, n in zip(named, largest, net, strict=True)
    ]
    search = search_probes(num_robots=num_robots)
    largest, net = pallet_displacements(search, control_period, pallet_mass, nthread, floor_friction)
    rows.append({
        "probe": f"worst of {len(search)} random sequences of {SEARCH_STEPS} steps "
        f"({search[int(np.argmax(largest))].name})",
        "max_m": float(largest.max()),
        "net_m": float(net.max()),
    })  # fmt: skip
    return rows


def _push_wrench(faces: tuple[int, ...], where: np.ndarray, lean: np.ndarray) -> np.ndarray:
    """The force (x, y) and torque about the centre ``(3,)`` of robots pushing ``DRIVE_FORCE`` each at
    ``FACES[faces]``, ``where`` m along each face from its centre, leaning ``lean`` rad from its normal."""
    wrench = np.zeros(3)
    for face, offset, angle in zip(faces, where, lean, strict=True):
        point = contact_pose(np.zeros(3), FACES[face], offset, gap=-FRONT)[:2]  # on the face itself
        normal = -np.asarray(rules.FACE_NORMALS[[1, 0, 3, 2][face]])  # inward, pushing the pallet
        along = np.array([-normal[1], normal[0]])
        force = DRIVE_FORCE * (np.cos(angle) * normal + np.sin(angle) * along)
        wrench += [force[0], force[1], point[0] * force[1] - point[1] * force[0]]
    return wrench


def strongest_push(num_robots: int, turning_radius: float, starts: int = 8, seed: int = 0) -> float:
    """The strongest push of ``num_robots`` robots on a pallet of the isotropic floor, in N of sliding
    friction: the largest ``|(F, M / turning_radius)|`` (the limit surface, ``scene/pallet.py``) over
    where each pushes (any face, any point of it, no two robots closer than a robot's width on one face)
    and how it leans (at most ``LEAN`` from the normal), each push ``DRIVE_FORCE``. A pallet whose sliding
    friction is at least this does not move under them. Found by L-BFGS-B from ``starts`` random points
    for every choice of faces."""
    rng = np.random.default_rng(seed)
    k = int(num_robots)
    best = 0.0
    for faces in itertools.combinations_with_replacement(range(len(FACES)), k):
        for _ in range(starts):
            found = minimize(
                _weakness, rng.uniform(-1, 1, 2 * k), args=(faces, turning_radius), method="L-BFGS-B",
                bounds=[(-1, 1)] * (2 * k),
            )  # fmt: skip
            if _overlap(found.x, faces) < 1e-9:
                best = max(best, -found.fun)
    return best


def _overlap(x: np.ndarray, faces: tuple[int, ...]) -> float:
    """How far (m, summed) robots at ``x[:k]`` (each a share of its face's half length) overlap on a face."""
    half = np.array([face_half(FACES[f]) for f in faces])
    return sum(
        max(0.0, 2 * rules.ROBOT_HALF[1] - abs(x[i] - x[j]) * half[i])
        for i, j in itertools.combinations(range(len(faces)), 2)
        if faces[i] == faces[j]
    )


def _weakness(x: np.ndarray, faces: tuple[int, ...], turning_radius: float) -> float:
    """Minus the push of robots at ``x[:k]`` leaning ``x[k:]`` (shares of ``LEAN``), plus a penalty where
    they overlap: what ``strongest_push`` minimises."""
    k = len(faces)
    half = np.array([face_half(FACES[f]) for f in faces])
    wrench = _push_wrench(faces, x[:k] * half, x[k:] * LEAN)
    return -math.hypot(wrench[0], wrench[1], wrench[2] / turning_radius) + 1e3 * _overlap(x, faces)
