"""Failures' anatomy of a run's final network, greedy, on the 200 test starts (issue 25's screening).

    PYTHONPATH=. python data/reference/screening_state/anatomy.py RUN [OUT.json]

Each failed test episode of ``RUN/eval_noise0.csv`` is replayed with ``paper_repro.run.record.trace_episodes``
(exactly the evaluation), then:

- ``still_last_100``: over its last 100 control steps the robot stays within 1 cm of its final position and
  0.01 rad of its final yaw;
- ``robot_wall_end`` / ``pallet_wall_end``: a footprint corner within 1 mm of a wall face at the last pose
  (``rules.wall_contacts``, eq. 7's test, here on the control-step poses only);
- ``robot_wall_steps``: control steps whose end pose has the robot touching a wall;
- ``robot_travel``: the robot's path length, m.
"""

import csv
import json
import sys

import numpy as np

from paper_repro import rules
from paper_repro.run.record import trace_episodes


def anatomy(run: str) -> dict:
    with open(f"{run}/eval_noise0.csv") as f:
        failed = [int(r["episode"]) for r in csv.DictReader(f) if not int(r["success"])]
    rows = []
    for t in trace_episodes(run, failed, total=200, nthread=1):
        robot = t.robot_poses[:, 0]
        last = robot[-101:]
        moved = np.linalg.norm(last[:, :2] - last[-1, :2], axis=1).max()
        turned = np.abs(np.angle(np.exp(1j * (last[:, 2] - last[-1, 2])))).max()
        pallet_wall, robot_wall = rules.wall_contacts(t.robot_poses, t.pallet_pose)
        rows.append(
            {
                "episode": t.episode,
                "still_last_100": bool(moved < 0.01 and turned < 0.01),
                "robot_wall_end": bool(robot_wall[-1, 0]),
                "pallet_wall_end": bool(pallet_wall[-1]),
                "robot_wall_steps": int(robot_wall[1:, 0].sum()),
                "pallet_wall_steps": int(pallet_wall[1:].sum()),
                "robot_travel": float(np.linalg.norm(np.diff(robot[:, :2], axis=0), axis=1).sum()),
            }
        )
    count = {k: sum(r[k] for r in rows) for k in ("still_last_100", "robot_wall_end", "pallet_wall_end")}
    summary = {
        "failed": len(rows),
        **count,
        "still_and_robot_wall_end": sum(r["still_last_100"] and r["robot_wall_end"] for r in rows),
        "median_robot_wall_steps": float(np.median([r["robot_wall_steps"] for r in rows])) if rows else None,
        "median_robot_travel": float(np.median([r["robot_travel"] for r in rows])) if rows else None,
    }
    return {"summary": summary, "episodes": rows}


if __name__ == "__main__":
    run = sys.argv[1]
    result = anatomy(run)
    out = sys.argv[2] if len(sys.argv) > 2 else f"{run}/anatomy_noise0.json"
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    print(json.dumps(result["summary"]))
