"""Failures' anatomy of a run's final network, greedy, on the 200 test starts (issue 25's screening).

    PYTHONPATH=. python data/reference/screening_state/anatomy.py RUN [OUT.json]         # one robot
    PYTHONPATH=. python data/reference/screening_state/anatomy.py --pair RUN [OUT.json]  # Q_single on each
                                                                                         # of two robots

The 200 test starts are played again exactly as ``evaluate`` plays them (the pair: as ``evaluate --robots 2
--pallet-mass 0.3``, the run's Q_single on each of two robots and the heavy pallet; the failures are those of
``eval_noise0.csv`` / ``q_single_each_noise0.csv``). Then, for each failed episode and each robot:

- ``still_last_100``: over its last 100 control steps the robot stays within 1 cm of its final position and
  0.01 rad of its final yaw;
- ``robot_wall_end`` / ``pallet_wall_end``: a footprint corner within 1 mm of a wall face at the last pose
  (``rules.wall_contacts``, eq. 7's test, here on the control-step poses only);
- ``robot_wall_steps``: control steps whose end pose has the robot touching a wall;
- ``robot_travel``: the robot's path length, m; ``pallet_moved``: the pallet centre's net displacement, m.
"""

import json
import sys

import numpy as np

from paper_repro import rules
from paper_repro.run.record import trace_episodes

EPISODES = 200


def _failed_traces(run: str, pair: bool) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(episode, robot poses (T + 1, R, 3), pallet poses (T + 1, 3)) of the failed test episodes, played
    exactly as ``evaluate`` plays them (the pair: ``evaluate --robots 2 --pallet-mass 0.3``)."""
    traces = trace_episodes(
        run, list(range(EPISODES)), total=EPISODES, nthread=1,
        pallet_mass=0.3 if pair else None, num_robots=2 if pair else None,
    )  # fmt: skip
    return [(t.episode, t.robot_poses, t.pallet_pose) for t in traces if not t.success]


def still_last_100(robot: np.ndarray) -> bool:
    """Whether one robot's control-step poses ``(T + 1, 3)`` stay within 1 cm of its final position and
    0.01 rad of its final yaw over the last 100 control steps."""
    last = robot[-101:]
    moved = np.linalg.norm(last[:, :2] - last[-1, :2], axis=1).max()
    turned = np.abs(np.angle(np.exp(1j * (last[:, 2] - last[-1, 2])))).max()
    return bool(moved < 0.01 and turned < 0.01)


def _episode_row(episode: int, robot_poses: np.ndarray, pallet_pose: np.ndarray) -> dict:
    pallet_wall, robot_wall = rules.wall_contacts(robot_poses, pallet_pose)
    row = {"episode": episode, "pallet_wall_end": bool(pallet_wall[-1])}
    row["pallet_moved"] = float(np.linalg.norm(pallet_pose[-1, :2] - pallet_pose[0, :2]))
    row["robots"] = []
    for i in range(robot_poses.shape[1]):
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


def anatomy(run: str, pair: bool = False) -> dict:
    rows = [_episode_row(*t) for t in _failed_traces(run, pair)]
    robots = [r for row in rows for r in row["robots"]]
    summary = {
        "failed": len(rows),
        "still_last_100": sum(r["still_last_100"] for r in robots),
        "robot_wall_end": sum(r["robot_wall_end"] for r in robots),
        "pallet_wall_end": sum(row["pallet_wall_end"] for row in rows),
        "still_and_robot_wall_end": sum(r["still_last_100"] and r["robot_wall_end"] for r in robots),
        "median_robot_wall_steps": float(np.median([r["robot_wall_steps"] for r in robots]))
        if rows
        else None,
        "median_robot_travel": float(np.median([r["robot_travel"] for r in robots])) if rows else None,
        "median_pallet_moved": float(np.median([row["pallet_moved"] for row in rows])) if rows else None,
    }
    if pair:
        summary["both_still"] = sum(all(r["still_last_100"] for r in row["robots"]) for row in rows)
        summary["any_still"] = sum(any(r["still_last_100"] for r in row["robots"]) for row in rows)
    return {"summary": summary, "episodes": rows}


if __name__ == "__main__":
    args = sys.argv[1:]
    pair = args[:1] == ["--pair"]
    run = args[1] if pair else args[0]
    result = anatomy(run, pair)
    default = f"{run}/anatomy_q_single_each_noise0.json" if pair else f"{run}/anatomy_noise0.json"
    out = args[2 if pair else 1] if len(args) > (2 if pair else 1) else default
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    print(json.dumps(result["summary"]))
