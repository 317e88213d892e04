"""Where the two robots stand at the end of the pair's failed episodes (a run's Q_single on each robot, the
heavy pallet, greedy, the 200 test starts played as ``evaluate --robots 2 --pallet-mass 0.3`` plays them).

    PYTHONPATH=. python data/reference/screening_state/floor_friction/pair_geometry.py RUN OUT.json

Each robot's last pose, in the pallet's frame: ``away`` (more than 0.35 m from the pallet's footprint), or at
the face it is nearest to: ``behind`` (the face's outward normal points away from the goal, cosine below
-0.5), ``front`` (towards the goal, above 0.5) or ``side``; `` touching`` when the two robots' poses are
closer than 0.4 m. Prints the counts of the failures by the two labels and writes every failure's row.
"""

import json
import sys
from collections import Counter

import numpy as np

from paper_repro import rules
from paper_repro.run.record import trace_episodes


def _label(robot: np.ndarray, rotation: np.ndarray, pallet: np.ndarray, goal_direction: np.ndarray) -> str:
    p = rotation @ (robot[:2] - pallet[:2])
    if np.linalg.norm(np.maximum(np.abs(p) - rules.PALLET_HALF, 0.0)) > 0.35:
        return "away"
    along_x = abs(p[0]) / rules.PALLET_HALF[0] > abs(p[1]) / rules.PALLET_HALF[1]
    normal = np.array([np.sign(p[0]), 0.0]) if along_x else np.array([0.0, np.sign(p[1])])
    cosine = float(normal @ goal_direction)
    return "behind" if cosine < -0.5 else ("front" if cosine > 0.5 else "side")


def main(run: str, out: str) -> None:
    traces = trace_episodes(run, list(range(200)), total=200, nthread=1, pallet_mass=0.3, num_robots=2)
    counts, rows = Counter(), []
    for t in traces:
        if t.success:
            continue
        pallet = t.pallet_pose[-1]
        c, s = np.cos(pallet[2]), np.sin(pallet[2])
        rotation = np.array([[c, s], [-s, c]])  # world -> pallet frame
        to_goal = rotation @ (rules.GOAL - pallet[:2])
        labels = [_label(r, rotation, pallet, to_goal / np.linalg.norm(to_goal)) for r in t.robot_poses[-1]]
        between = float(np.linalg.norm(t.robot_poses[-1][0, :2] - t.robot_poses[-1][1, :2]))
        counts["+".join(sorted(labels)) + (" touching" if between < 0.4 else "")] += 1
        moved = float(np.linalg.norm(t.pallet_pose[-1][:2] - t.pallet_pose[0][:2]))
        rows.append({"episode": t.episode, "labels": labels, "d_rr": between,
                     "pallet_goal": float(np.linalg.norm(to_goal)), "pallet_moved": moved})  # fmt: skip
    print(run, sum(counts.values()), "failures")
    for key, n in counts.most_common():
        print(f"  {n:4d}  {key}")
    with open(out, "w") as f:
        json.dump({"categories": dict(counts), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main(*sys.argv[1:3])
