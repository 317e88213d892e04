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

For N robots (``team_cooperation``, any N from 2), at each step: how many robots are at the pallet, and
for each face the robots that push it, at it or through the robot in front of them: a robot away from
the pallet within ``TOUCHING`` (centre to centre) of a robot that pushes a face pushes that face too (a
line, as in the paper's Fig. 7). The pallet built for N moves only under the push of N robots (N - 1
robots' strongest push does not move it: docs/many_robots.md). Per episode: the fraction of steps with
all N at one face, with all N pushing one face, the mean number at the pallet, and the last step's
largest number pushing one face.

python -m paper_repro cooperation --run RUN --episodes 200 [--pair] --out RUN/cooperation_noise0.json
python -m paper_repro team-cooperation --run RUN --episodes 200 [--robots N] --out OUT.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_repro import rules
from paper_repro.analysis.anatomy import PAIR_PALLET_MASS, median
from paper_repro.analysis.pair_geometry import TOUCHING  # the one behind pushes through the other
from paper_repro.run.record import trace_episodes
from paper_repro.scene.pallet import pallet_for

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


def pushing_faces(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """The face each robot pushes ``(T, N)`` at each of ``T`` steps (poses ``(T, N, 3)`` and ``(T, 3)``):
    the face it is at (``rules.pallet_faces``), else that of the nearest robot within :data:`TOUCHING`
    that pushes one, through a line of robots; -1 for a robot that pushes none."""
    faces = rules.pallet_faces(robot_poses, pallet_pose)
    xy = robot_poses[..., :2]
    between = np.linalg.norm(xy[:, :, None] - xy[:, None, :], axis=-1)  # (T, N, N)
    for _ in range(faces.shape[1] - 1):  # a line of N robots is N - 1 links long
        to_pushing = np.where(faces[:, None, :] >= 0, between, np.inf)  # to each robot that pushes a face
        nearest = to_pushing.argmin(axis=2)
        behind = (faces < 0) & (to_pushing.min(axis=2) < TOUCHING)
        faces = np.where(behind, np.take_along_axis(faces, nearest, axis=1), faces)
    return faces


def _most_on_one_face(faces: np.ndarray) -> np.ndarray:
    """The largest number of robots on one face ``(T,)`` of faces ``(T, N)`` (-1: none)."""
    return np.stack([(faces == face).sum(axis=1) for face in range(len(rules.FACE_NORMALS))], axis=1).max(1)


def episode_team(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> dict:
    """One episode's row from its control-step poses ``(T + 1, N, 3)`` and ``(T + 1, 3)`` (the steps after
    the start): the fractions of steps with all N robots at one face and with all N pushing one face
    (:func:`pushing_faces`), the mean number of robots at the pallet, the last step's largest number
    pushing one face, the pallet's net move."""
    at = rules.pallet_faces(robot_poses[1:], pallet_pose[1:])  # (T, N), -1: away
    pushing = pushing_faces(robot_poses[1:], pallet_pose[1:])
    n = at.shape[1]
    most_pushing = _most_on_one_face(pushing)
    return {
        "time_all_one_face": float(np.mean(_most_on_one_face(at) == n)),
        "time_all_pushing_one_face": float(np.mean(most_pushing == n)),
        "mean_at_pallet": float((at >= 0).sum(axis=1).mean()),
        "end_most_pushing_one_face": int(most_pushing[-1]),
        "pallet_moved": float(np.linalg.norm(pallet_pose[-1, :2] - pallet_pose[0, :2])),
    }


def summarize_team(rows: list[dict], num_robots: int) -> dict:
    """Over a set of N-robot episodes: their number, the medians of :func:`episode_team`'s fractions, mean
    and pallet move, and how many end with 0, 1, ..., N robots pushing the face that the most push."""
    keys = ("time_all_one_face", "time_all_pushing_one_face", "mean_at_pallet", "pallet_moved")
    return {
        "episodes": len(rows),
        **{f"median_{key}": median([row[key] for row in rows]) for key in keys},
        "end_most_pushing_one_face": [
            sum(row["end_most_pushing_one_face"] == k for row in rows) for k in range(num_robots + 1)
        ],
    }


def team_cooperation(
    run: str | Path, episodes: int = 200, robots: int | None = None, nthread: int | None = None
) -> dict:
    """Whether the N robots of ``run`` push together (module docstring) over the ``episodes`` fixed greedy
    test starts; ``robots``: a one-robot run's Q_single on each of that many robots, on the pallet built
    for them (``evaluate --robots N --pallet-mass pallet_for(N)``). ``{"num_robots", "success_rate",
    "failures": summary, "successes": summary, "episodes": [{"episode", "success", **row}, ...]}``."""
    if robots is not None and robots < 2:
        raise ValueError(f"team-cooperation: --robots must be at least 2, got {robots}")
    traces = trace_episodes(
        run, list(range(episodes)), total=episodes, nthread=nthread,
        pallet_mass=None if robots is None else float(pallet_for(robots)), num_robots=robots,
    )  # fmt: skip
    n = traces[0].robot_poses.shape[1]
    if n < 2:
        raise ValueError(f"{run}: team-cooperation needs two robots or more (--robots N on a one-robot run)")
    rows = [
        {"episode": t.episode, "success": t.success, **episode_team(t.robot_poses, t.pallet_pose)}
        for t in traces
    ]
    return {
        "num_robots": n,
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "failures": summarize_team([r for r in rows if not r["success"]], n),
        "successes": summarize_team([r for r in rows if r["success"]], n),
        "episodes": rows,
    }
