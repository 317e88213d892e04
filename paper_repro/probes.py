"""One robot against the heavy pallet: the probes behind "a single robot cannot push a heavyweight
pallet" (Sec. 7.1, 7.3), which tests/test_drive.py holds the scene to.

Each probe is a start (one robot in or near contact with the pallet) and a fixed sequence of Table 1
actions; all probes run side by side in one :class:`~paper_repro.sim.BatchedTransport` at the given control
period, and each reports how far the pallet's centre got from where it started: the largest distance
during the sequence and the net distance at its end. ``python -m paper_repro probe-pallet`` prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paper_repro import rules
from paper_repro.scene.pallet import DEFAULT_FLOOR_FRICTION
from paper_repro.scene.settings import SceneSettings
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
# Offset along the 0.8 m face at which the robot's footprint is flush with the pallet's corner.
END_OFFSET = float(rules.PALLET_HALF[1] - rules.ROBOT_HALF[1])


@dataclass(frozen=True)
class Probe:
    """One robot's start ``robot (x, y, yaw)``, the pallet's ``pallet (x, y, yaw)`` and ``actions (S,)``."""

    name: str
    robot: np.ndarray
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


def _repeat(pattern: list[int], steps: int) -> np.ndarray:
    return np.resize(np.asarray(pattern, dtype=np.int64), steps)


def ram_actions(backoff: int, forward: int, steps: int) -> np.ndarray:
    """``backoff`` steps backward, ``forward`` steps forward, repeated: driving into the pallet again
    and again with the momentum of a run-up."""
    return _repeat([BACKWARD] * backoff + [FORWARD] * forward, steps)


def named_probes(control_period: float, seconds: float = PROBE_SECONDS) -> list[Probe]:
    """Steady pushes (centred and at either end of both faces), pivots (pushing at one end while
    turning), ramming with back-offs of 1, 2 and 4 steps (each with every forward run from as long as the
    back-off to two steps more than twice it, centred and at one end), and pushes and rams along a wall and
    into a corner; ``seconds`` long each."""
    steps = round(seconds / control_period)
    out: list[Probe] = []
    for face, half in (("-x", END_OFFSET), ("-y", float(rules.PALLET_HALF[0] - rules.ROBOT_HALF[1]))):
        for where, offset in (("centred", 0.0), ("at one end", half), ("at the other end", -half)):
            robot = contact_pose(OPEN_FLOOR, face, offset)
            out.append(Probe(f"push {face} face {where}", robot, OPEN_FLOOR, _repeat([FORWARD], steps)))
    for where, offset in (("one end", END_OFFSET), ("the other end", -END_OFFSET)):
        for turn_name, action in (("left", FORWARD_LEFT), ("right", FORWARD_RIGHT)):
            robot = contact_pose(OPEN_FLOOR, "-x", offset)
            out.append(Probe(f"pivot: push at {where}, turning {turn_name}", robot, OPEN_FLOOR,
                             _repeat([action], steps)))  # fmt: skip
    for backoff in RAM_BACKOFFS:
        for forward in range(backoff, 2 * backoff + 3):
            for where, offset in (("centred", 0.0), ("at one end", END_OFFSET)):
                robot = contact_pose(OPEN_FLOOR, "-x", offset)
                out.append(Probe(f"ram: back {backoff} / forward {forward}, {where}", robot, OPEN_FLOOR,
                                 ram_actions(backoff, forward, steps)))  # fmt: skip
    # Against the south wall (1 cm away), pushed along it, or into the south-east corner.
    wall_y = rules.ARENA_Y[0] + rules.PALLET_HALF[1] + CONTACT_GAP
    along = np.array([1.0, wall_y, 0.0])
    corner = np.array([rules.ARENA_X[1] - rules.PALLET_HALF[0] - 0.3, wall_y, 0.0])
    for name, pallet, offset, actions in (
        ("along the wall: push", along, -END_OFFSET, _repeat([FORWARD], steps)),
        ("along the wall: push turning into it", along, -END_OFFSET, _repeat([FORWARD_RIGHT], steps)),
        ("along the wall: ram back 1 / forward 2", along, -END_OFFSET, ram_actions(1, 2, steps)),
        ("into the corner: push", corner, 0.0, _repeat([FORWARD], steps)),
        ("into the corner: ram back 1 / forward 2", corner, 0.0, ram_actions(1, 2, steps)),
        ("into the corner: ram back 2 / forward 3", corner, -END_OFFSET, ram_actions(2, 3, steps)),
    ):
        out.append(Probe(name, contact_pose(pallet, "-x", offset), pallet, actions))
    return out


def search_probes(sequences: int = SEARCH_SEQUENCES, steps: int = SEARCH_STEPS, seed: int = 0) -> list[Probe]:
    """Random starts around the pallet (any face, any offset along it, 1-30 cm away, heading within
    0.5 rad of square-on, the pallet at a random yaw): half with uniformly random actions, half with random
    ram cycles (back 1-4 steps, forward 1-6 steps, each step turning or not at random)."""
    rng = np.random.default_rng(seed)
    faces = ("-x", "+x", "-y", "+y")
    out = []
    for i in range(sequences):
        pallet = np.array([OPEN_FLOOR[0], OPEN_FLOOR[1], rng.uniform(-np.pi, np.pi)])
        face = faces[rng.integers(4)]
        half = rules.PALLET_HALF[1] if face in ("-x", "+x") else rules.PALLET_HALF[0]
        robot = contact_pose(
            pallet, face, rng.uniform(-half, half), gap=rng.uniform(0.01, 0.3), turn=rng.uniform(-0.5, 0.5)
        )
        if i % 2 == 0:
            actions, kind = rng.integers(0, rules.NUM_ACTIONS, steps), "random actions"
        else:
            cycles = []
            while len(cycles) < steps:
                back = rng.choice(BACKWARD_ACTIONS, rng.integers(1, 5))
                ahead = rng.choice(FORWARD_ACTIONS, rng.integers(1, 7))
                cycles.extend([*back, *ahead])
            actions, kind = np.asarray(cycles[:steps], dtype=np.int64), "random rams"
        out.append(Probe(f"search {i}: {kind}, face {face}", robot, pallet, actions))
    return out


def pallet_displacements(
    probes: list[Probe],
    control_period: float,
    pallet_mass: float = 0.3,
    nthread: int = 1,
    floor_friction: str = DEFAULT_FLOOR_FRICTION,
) -> tuple[np.ndarray, np.ndarray]:
    """Run every probe (one robot each, all of the same length) and return the pallet centre's largest
    and final distance from its start, ``(max (P,), net (P,))`` in m; ``floor_friction``: the scene's."""
    steps = {len(p.actions) for p in probes}
    if len(steps) != 1:
        raise ValueError(f"probes must all have the same number of actions, got lengths {sorted(steps)}")
    actions = np.stack([p.actions for p in probes])
    settings = SceneSettings(
        pallet_mass=pallet_mass,
        control_period=control_period,
        max_steps=actions.shape[1] + 1,
        floor_friction=floor_friction,
    )
    with BatchedTransport(len(probes), settings, nthread=nthread) as sim:
        sim.set_poses(np.stack([p.robot for p in probes])[:, None], np.stack([p.pallet for p in probes]))
        start = sim.poses()[1][:, :2].copy()
        largest = np.zeros(len(probes))
        for t in range(actions.shape[1]):
            sim.step(actions[:, t : t + 1])
            distance = np.linalg.norm(sim.poses()[1][:, :2] - start, axis=1)
            largest = np.maximum(largest, distance)
    return largest, distance


def probe_report(
    control_period: float,
    pallet_mass: float = 0.3,
    nthread: int = 1,
    floor_friction: str = DEFAULT_FLOOR_FRICTION,
) -> list[dict]:
    """Every named probe and the worst of the search, as rows ``{probe, max_m, net_m}``."""
    rows = []
    named = named_probes(control_period)
    largest, net = pallet_displacements(named, control_period, pallet_mass, nthread, floor_friction)
    rows += [
        {"probe": p.name, "max_m": float(m), "net_m": float(n)}
        for p, m, n in zip(named, largest, net, strict=True)
    ]
    search = search_probes()
    largest, net = pallet_displacements(search, control_period, pallet_mass, nthread, floor_friction)
    rows.append({
        "probe": f"worst of {len(search)} random sequences of {SEARCH_STEPS} steps "
        f"({search[int(np.argmax(largest))].name})",
        "max_m": float(largest.max()),
        "net_m": float(net.max()),
    })  # fmt: skip
    return rows
