"""Whether two robots push the pallet together: where each robot is over every greedy test episode of a
two-robot run (or of a one-robot run's Q_single on each robot, the heavy pallet), played as ``evaluate``
plays them.

At each control step a robot is *at* the face of the pallet it is nearest to when within ``rules.AT_FACE``
of the pallet's footprint (else ``away``; ``rules.pallet_faces``); at a face it pushes along that face's
inward normal. The two robots' *relation* at a step: ``one_face`` (both at the same face), ``adjacent``
(at faces at right angles: their pushes add to 1.41 robots' push at most, below the heavy pallet's
sliding friction), ``opposite`` (their pushes cancel), ``alone`` (one at the pallet, the other away) or
``none`` (both away). Per episode: the fraction of its steps in each relation, its last step's relation,
the mean angle between a push and the direction from the pallet to the goal (eq. 7's Delta d^{o,g}
rewards pushing along it) over the steps with both at one face, the pallet's net move; summarised
separately over the failures and the successes.

python -m paper_repro cooperation --run RUN --episodes 200 [--pair] --out RUN/cooperation_noise0.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_repro import rules
from paper_repro.analysis.anatomy import PAIR_PALLET_MASS, median
from paper_repro.run.record import trace_episodes

RELATIONS = ("one_face", "adjacent", "opposite", "alone", "none")


def relation(faces: tuple[int, int]) -> str:
    """The two robots' relation (module docstring) from their faces (-1: away)."""
    a, b = faces
    if a < 0 and b < 0:
        return "none"
    if a < 0 or b < 0:
        return "alone"
    if a == b:
        return "one_face"
    return "opposite" if a // 2 == b // 2 else "adjacent"


def push_to_goal_angle(face: int, pallet: np.ndarray) -> float:
    """The angle, degrees, between the push of a robot at ``face`` (its inward normal) and the direction
    from the pallet to the goal (``rules.push_to_goal``)."""
    cosine = float(rules.push_to_goal(np.array([face]), pallet)[0])
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


def episode_cooperation(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> dict:
    """One episode's row from its control-step poses ``(T + 1, 2, 3)`` and ``(T + 1, 3)``: the fraction of
    steps (after the start; an episode has at least one) in each relation, the last step's relation, the
    mean push-to-goal angle with both robots at one face (None if never), the pallet's net move."""
    steps = range(1, len(pallet_pose))
    faces = [tuple(int(f) for f in rules.pallet_faces(robot_poses[t], pallet_pose[t])) for t in steps]
    relations = [relation(f) for f in faces]
    together = [
        push_to_goal_angle(f[0], pallet_pose[t])
        for t, f, r in zip(steps, faces, relations, strict=True)
        if r == "one_face"
    ]
    return {
        **{f"time_{r}": relations.count(r) / len(relations) for r in RELATIONS},
        "end": relations[-1],
        "angle_to_goal_together": float(np.mean(together)) if together else None,
        "pallet_moved": float(np.linalg.norm(pallet_pose[-1, :2] - pallet_pose[0, :2])),
    }


def summarize_cooperation(rows: list[dict]) -> dict:
    """Over a set of episodes (the failures, or the successes): their number, how many end in each
    relation, the median fraction of time in each, the median push-to-goal angle together, the median
    pallet move."""
    angles = [r["angle_to_goal_together"] for r in rows if r["angle_to_goal_together"] is not None]
    return {
        "episodes": len(rows),
        "end": {r: sum(row["end"] == r for row in rows) for r in RELATIONS},
        "median_time": {r: median([row[f"time_{r}"] for row in rows]) for r in RELATIONS},
        "median_angle_to_goal_together": median(angles),
        "median_pallet_moved": median([row["pallet_moved"] for row in rows]),
    }


def cooperation(run: str | Path, episodes: int = 200, pair: bool = False, nthread: int | None = None) -> dict:
    """Where the two robots of ``run`` (a two-robot run directory or model file; ``pair``: a one-robot
    run's Q_single on each robot, the heavy pallet) push over the ``episodes`` fixed greedy test starts:
    ``{"failures": summary, "successes": summary, "episodes": [{"episode", "success", **row}, ...]}``."""
    traces = trace_episodes(
        run, list(range(episodes)), total=episodes, nthread=nthread,
        pallet_mass=PAIR_PALLET_MASS if pair else None, num_robots=2 if pair else None,
    )  # fmt: skip
    if traces and traces[0].robot_poses.shape[1] != 2:
        raise ValueError(
            f"{run}: cooperation needs two robots (a two-robot run, or --pair on a one-robot run)"
        )
    rows = [
        {"episode": t.episode, "success": t.success, **episode_cooperation(t.robot_poses, t.pallet_pose)}
        for t in traces
    ]
    return {
        "failures": summarize_cooperation([r for r in rows if not r["success"]]),
        "successes": summarize_cooperation([r for r in rows if r["success"]]),
        "episodes": rows,
    }
