"""The anatomy of an evaluated network's failures: why its greedy test episodes fail.

The fixed test starts are played again exactly as ``evaluate`` plays them (``run.record.trace_episodes``;
``pair``: as ``evaluate --robots 2 --pallet-mass 0.3``, a one-robot run's Q_single on each of two robots
and the heavy pallet), so the failures are those of the evaluation's per-episode CSV. For each failed
episode and each robot:

- ``still_last_100``: over its last 100 control steps the robot stays within 1 cm of its final position
  and 0.01 rad of its final yaw (:func:`still_last_100`);
- ``robot_wall_end`` / ``pallet_wall_end``: a footprint corner within 1 mm of a wall face at the last pose
  (``rules.wall_contacts``, eq. 7's wall events, here on the control-step poses only);
- ``robot_wall_steps``: the control steps whose end pose has the robot touching a wall;
- ``robot_travel``: the robot's path length, m; ``pallet_moved``: the pallet centre's net displacement, m.

python -m paper_repro anatomy --run RUN --episodes 200 [--pair] --out RUN/anatomy_noise0.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_repro import rules
from paper_repro.run.record import Trajectory, trace_episodes

STILL_STEPS = 100  # control steps over which a robot counts as still
STILL_DISTANCE = 0.01  # m
STILL_ANGLE = 0.01  # rad
PAIR_PALLET_MASS = 0.3  # the two-robot experiments' heavy pallet (paper kg, Sec. 7.3)


def still_last_100(robot: np.ndarray) -> bool:
    """Whether one robot's control-step poses ``(T + 1, 3)`` stay within :data:`STILL_DISTANCE` of its final
    position and :data:`STILL_ANGLE` of its final yaw over the last :data:`STILL_STEPS` control steps (all
    of them in a shorter episode)."""
    last = robot[-(STILL_STEPS + 1) :]
    moved = np.linalg.norm(last[:, :2] - last[-1, :2], axis=1).max()
    turned = np.abs(np.angle(np.exp(1j * (last[:, 2] - last[-1, 2])))).max()
    return bool(moved < STILL_DISTANCE and turned < STILL_ANGLE)


def failed_traces(
    run: str | Path, episodes: int = 200, pair: bool = False, nthread: int | None = None
) -> list[Trajectory]:
    """The failed episodes among the ``episodes`` fixed test starts, played as ``evaluate`` plays them
    (``pair``: ``evaluate --robots 2 --pallet-mass 0.3``)."""
    traces = trace_episodes(
        run, list(range(episodes)), total=episodes, nthread=nthread,
        pallet_mass=PAIR_PALLET_MASS if pair else None, num_robots=2 if pair else None,
    )  # fmt: skip
    return [t for t in traces if not t.success]


def episode_anatomy(trace: Trajectory) -> dict:
    """One failed episode: the pallet's wall contact at the end and net move, and each robot's row."""
    robot_poses, pallet_pose = trace.robot_poses, trace.pallet_pose
    pallet_wall, robot_wall = rules.wall_contacts(robot_poses, pallet_pose)
    row = {"episode": trace.episode, "pallet_wall_end": bool(pallet_wall[-1])}
    row["pallet_moved"] = float(np.linalg.norm(pallet_pose[-1, :2] - pallet_pose[0, :2]))
    row["robots"] = []
    for i in range(trace.num_robots):
        robot = robot_poses[:, i]
        row["robots"].append(
            {
                "still_last_100": still_last_100(robot),
                "robot_wall_end": bool(robot_wall[-1, i]),
                "robot_wall_steps": int(robot_wall[1:, i].sum()),
                "robot_travel": float(np.linalg.norm(np.diff(robot[:, :2], axis=0), axis=1).sum()),
            }
        )
    return row


def median(values: list[float]) -> float | None:
    """The median of ``values``, None when there are none."""
    return float(np.median(values)) if values else None


def summarize_anatomy(rows: list[dict], pair: bool = False) -> dict:
    """The counts over the failed episodes' rows (``still_last_100``, ``robot_wall_end`` and their
    conjunction count robot-episodes; ``pallet_wall_end`` episodes) and the medians (None without a
    failure); ``pair``: also the episodes with both robots still and with either."""
    robots = [r for row in rows for r in row["robots"]]
    summary = {
        "failed": len(rows),
        "still_last_100": sum(r["still_last_100"] for r in robots),
        "robot_wall_end": sum(r["robot_wall_end"] for r in robots),
        "pallet_wall_end": sum(row["pallet_wall_end"] for row in rows),
        "still_and_robot_wall_end": sum(r["still_last_100"] and r["robot_wall_end"] for r in robots),
        "median_robot_wall_steps": median([r["robot_wall_steps"] for r in robots]),
        "median_robot_travel": median([r["robot_travel"] for r in robots]),
        "median_pallet_moved": median([row["pallet_moved"] for row in rows]),
    }
    if pair:
        summary["both_still"] = sum(all(r["still_last_100"] for r in row["robots"]) for row in rows)
        summary["any_still"] = sum(any(r["still_last_100"] for r in row["robots"]) for row in rows)
    return summary


def anatomy(run: str | Path, episodes: int = 200, pair: bool = False, nthread: int | None = None) -> dict:
    """The failures' anatomy of ``run`` (a run directory or a model file) on the ``episodes`` fixed test
    starts, greedy: ``{"summary": summarize_anatomy(...), "episodes": [episode_anatomy(...), ...]}``, the
    failed episodes in test-start order. ``pair``: a one-robot run's Q_single on each of two robots, the
    heavy pallet. ``nthread``: the simulator's threads (the result does not depend on them)."""
    rows = [episode_anatomy(t) for t in failed_traces(run, episodes, pair, nthread)]
    return {"summary": summarize_anatomy(rows, pair), "episodes": rows}
