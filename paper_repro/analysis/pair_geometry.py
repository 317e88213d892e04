"""Where the two robots stand at the end of the pair's failed episodes: a one-robot run's Q_single on each
robot, the heavy pallet, greedy, the fixed test starts played as ``evaluate --robots 2 --pallet-mass 0.3``
plays them.

Each robot's last pose, in the pallet's frame: ``away`` (more than 0.35 m from the pallet's footprint), or
at the face it is nearest to: ``behind`` (the face's outward normal points away from the goal, cosine
below -0.5), ``front`` (towards the goal, above 0.5) or ``side``; `` touching`` is added to an episode's
category when the two robots' centres are closer than 0.4 m.

python -m paper_repro pair-geometry --run RUN --episodes 200 --out OUT.json
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from paper_repro import rules
from paper_repro.analysis.anatomy import failed_traces

AWAY = 0.35  # m from the pallet's footprint
TOUCHING = 0.4  # m between the robots' centres
FACING = 0.5  # cosine between a face's outward normal and the direction to the goal


def robot_label(robot: np.ndarray, pallet: np.ndarray) -> str:
    """``away``, ``behind``, ``front`` or ``side`` (the module docstring) of a robot pose ``(3,)`` beside a
    pallet pose ``(3,)``, the goal being ``rules.GOAL``."""
    face = rules.pallet_faces(robot[None], pallet, at=AWAY)
    if face[0] < 0:
        return "away"
    cosine = -float(rules.push_to_goal(face, pallet)[0])  # the outward normal's, against the push's
    return "behind" if cosine < -FACING else ("front" if cosine > FACING else "side")


def end_geometry(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> tuple[str, dict]:
    """The category (both labels sorted, joined by ``+``, `` touching`` where it applies) and the row
    (``labels`` in robot order, ``d_rr`` the robots' distance, ``pallet_goal`` the pallet's distance to
    the goal and ``pallet_moved`` its net displacement, m) of one episode's poses ``(T + 1, 2, 3)`` and
    ``(T + 1, 3)``."""
    pallet = pallet_pose[-1]
    labels = [robot_label(robot, pallet) for robot in robot_poses[-1]]
    between = float(np.linalg.norm(robot_poses[-1, 0, :2] - robot_poses[-1, 1, :2]))
    category = "+".join(sorted(labels)) + (" touching" if between < TOUCHING else "")
    row = {
        "labels": labels,
        "d_rr": between,
        "pallet_goal": float(np.linalg.norm(rules.in_pallet_frame(rules.GOAL - pallet[:2], pallet))),
        "pallet_moved": float(np.linalg.norm(pallet_pose[-1, :2] - pallet_pose[0, :2])),
    }
    return category, row


def pair_geometry(run: str | Path, episodes: int = 200, nthread: int | None = None) -> dict:
    """The pair's failures of the one-robot ``run`` (a two-robot run: its own robots) on the ``episodes``
    fixed test starts: ``{"categories": {category: failures, ...} (in order of first appearance), "rows":
    [{"episode", **row}, ...]}`` (:func:`end_geometry`)."""
    counts: Counter[str] = Counter()
    rows = []
    for trace in failed_traces(run, episodes, pair=True, nthread=nthread):
        category, row = end_geometry(trace.robot_poses, trace.pallet_pose)
        counts[category] += 1
        rows.append({"episode": trace.episode, **row})
    return {"categories": dict(counts), "rows": rows}
