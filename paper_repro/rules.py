"""The paper's rules as pure, vectorized numpy: the one copy of each equation.

Everything here works on arrays of planar poses ``(x, y, yaw)``: robots ``(..., R, 3)``, the pallet
``(..., 3)``. The composer task (``paper_repro.scene.task``) and the batched simulator
(``paper_repro.sim``) both call these functions; nothing else computes eq. 5, eq. 7 or eq. 8.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

# --- The world (Sec. 7.1, Fig. 4; docs/modelling.md "Modelling decisions") -----------------------------
ARENA_X = (-1.5, 6.0)  # inner faces of the west and east walls: 7.5 m
ARENA_Y = (-3.0, 3.0)  # inner faces of the south and north walls: 6.0 m
GOAL = np.array([5.0, 0.0])  # fixed goal position (Sec. 7.1)
D_SUCCESS = 0.3  # goal radius: success when the pallet centre is closer than this (Sec. 3, 7.1)

PALLET_SIZE = (1.2, 0.8, 0.15)  # full extents in m (Sec. 7.1; the height is ours)
PALLET_HALF = np.array([PALLET_SIZE[0] / 2, PALLET_SIZE[1] / 2])

# TurtleBot3 Waffle collision box from the ROBOTIS URDF: box 0.266 x 0.266 x 0.094 m whose centre lies
# 0.064 m behind base_footprint (the wheel axle centre, which is the robot's pose).
ROBOT_BOX = (0.266, 0.266, 0.094)
ROBOT_HALF = np.array([ROBOT_BOX[0] / 2, ROBOT_BOX[1] / 2])
ROBOT_BOX_OFFSET = -0.064

# --- Actions (Table 1, eq. 6) --------------------------------------------------------------------------
ACTION_NAMES = ("forward", "backward", "forward left", "forward right", "backward left", "backward right")
ACTION_V = np.array([1.0, -1.0, 1.0, 1.0, -1.0, -1.0])  # translational velocity v, m/s
ACTION_W = np.array([0.0, 0.0, 0.3, -0.3, 0.3, -0.3])  # rotational velocity w, rad/s
NUM_ACTIONS = len(ACTION_NAMES)

# --- Reward (eq. 7) -------------------------------------------------------------------------------------
REWARD_SUCCESS = 1.0
REWARD_PALLET_WALL = -0.01
REWARD_ROBOT_WALL = -0.005
WEIGHT_APPROACH = 0.1  # on the decrease of d(r, o)
WEIGHT_TRANSPORT = 0.5  # on the decrease of d(o, g)
# Beyond the paper: the weight on the rise of ``together`` over a step (0: eq. 7 as printed).
DEFAULT_TOGETHER_WEIGHT = 0.0
AT_FACE = 0.3  # m from the pallet's footprint: a robot this close is at the face it is nearest to
# How a wall contact enters eq. 7. "replace" is eq. 7 as printed: the penalty replaces the distance terms,
# so a step that undoes transport progress while touching a wall costs only 0.005-0.01 and a loop
# (push towards the goal, slide back along a wall) earns reward without end. "add": distance terms plus
# the penalty, so the distance terms telescope over an episode and no such loop pays.
WALL_PENALTY_MODES = ("replace", "add")
DEFAULT_WALL_PENALTY = "replace"
# Beyond the paper: eq. 7's two wall penalties times this factor (1: as printed). A robot pinned against a
# wall keeps its state whatever it presses with, so an exact Q* ranks the way out above pressing on by
# (1 - gamma) V - r: the penalty widens exactly that gap (docs/stuck_robots.md, "What the 3 x 256 network
# believes where it is stuck").
DEFAULT_WALL_PENALTY_SCALE = 1.0

# A corner closer than this to a wall face counts as touching it: MuJoCo's soft contacts rest at
# sub-millimetre penetration, so a body pressed against a wall is always caught.
WALL_TOUCH_TOLERANCE = 1e-3

# --- Region-growing curriculum (Sec. 6.1, Fig. 2b) ----------------------------------------------------
NUM_STAGES = 4  # H in Algorithm 1 and Table 2
SPAWN_CLEARANCE = 0.05  # minimum gap between spawned bodies and between a body and a wall, m
SPAWN_MAX_TRIES = 10_000

NUM_ROBOTS_ALLOWED = (1, 2, 3, 4)

# --- What a robot's frame holds (the state of the Q-network input; eq. 5 and beyond) -------------------
# "paper": eq. 5 as printed. Beyond the paper, each state appends parts to eq. 5, in this order:
# "last_action", the robot's previous action as a one-hot (R2D2, Kapturowski et al. 2019; zeros in an
# episode's first frame); "walls", its distances to the four walls along its own axes
# (``wall_distances``); "pallet_yaw", the pallet's yaw relative to its heading (``pallet_yaw``);
# "partner", where its partner is and which way it faces (``partner``: what cooperation needs to see).
STATE_PARTS = {
    "paper": (),
    "last_action": ("last_action",),
    "walls": ("walls",),
    "last_action_walls": ("last_action", "walls"),
    "last_action_pallet_yaw": ("last_action", "pallet_yaw"),
    "last_action_partner": ("last_action", "partner"),
    "last_action_pallet_yaw_partner": ("last_action", "pallet_yaw", "partner"),
}
STATES = tuple(STATE_PARTS)
DEFAULT_STATE = "paper"
NO_ACTION = -1  # the previous action of a robot in its episode's first frame
WALL_RANGE = 3.5  # m: wall distances are clipped here, the range of the Waffle's LDS-01 (360-degree LiDAR)
# The older frames of a new episode's frame stack (Fig. 3): "repeat" its first frame (as the paper's
# code base does), or "zeros", so that "just started" differs from "stuck in place".
START_FRAMES = ("repeat", "zeros")
DEFAULT_START_FRAMES = "repeat"


class NormalSampler(Protocol):
    """Anything with numpy's ``normal(loc, scale, size)``: ``np.random.Generator`` or ``RandomState``."""

    def normal(self, loc: float, scale: float, size: tuple[int, ...]) -> np.ndarray: ...


class SpawnError(RuntimeError):
    """Raised when rejection sampling cannot place the pallet and robots in a region."""


# --- Validation ------------------------------------------------------------------------------------------
def check_num_robots(num_robots: int) -> int:
    if num_robots not in NUM_ROBOTS_ALLOWED:
        raise ValueError(f"num_robots must be one of {NUM_ROBOTS_ALLOWED}, got {num_robots!r}")
    return int(num_robots)


def check_wall_penalty(wall_penalty: str) -> str:
    if wall_penalty not in WALL_PENALTY_MODES:
        raise ValueError(f"wall_penalty must be one of {WALL_PENALTY_MODES}, got {wall_penalty!r}")
    return wall_penalty


def check_state(state: str) -> str:
    if state not in STATES:
        raise ValueError(f"state must be one of {STATES}, got {state!r}")
    return state


def check_start_frames(start_frames: str) -> str:
    if start_frames not in START_FRAMES:
        raise ValueError(f"start_frames must be one of {START_FRAMES}, got {start_frames!r}")
    return start_frames


def check_non_negative(name: str, value: float) -> float:
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def check_action_noise(action_noise: float | Sequence[float]) -> float | tuple[float, ...]:
    """Eq. 8's sigma: one number >= 0, or (beyond the paper) several, from which each episode draws its
    own (``draw_action_noise``)."""
    if isinstance(action_noise, str | bytes) or np.ndim(action_noise) not in (0, 1):
        raise ValueError(f"action_noise must be a number >= 0 or a list of them, got {action_noise!r}")
    if np.ndim(action_noise) == 0:
        return check_non_negative("action_noise", action_noise)
    if len(action_noise) == 0:
        raise ValueError("action_noise must be a number >= 0 or a non-empty list of them, got []")
    return tuple(check_non_negative("action_noise", sigma) for sigma in action_noise)


def check_stage(stage: int | np.ndarray, num_stages: int = NUM_STAGES) -> np.ndarray:
    """Return ``stage`` as an int array, raising ``ValueError`` unless every entry is in 1..H."""
    arr = np.asarray(stage)
    if arr.dtype.kind not in "iu" or np.any(arr < 1) or np.any(arr > num_stages):
        raise ValueError(f"stage must be an integer in 1..{num_stages}, got {stage!r}")
    return arr.astype(np.int64)


def check_actions(actions: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``actions`` as int64 of ``shape``, raising ``ValueError`` on a wrong shape or value."""
    arr = np.asarray(actions)
    if arr.shape != shape:
        raise ValueError(f"actions must have shape {shape}, got {arr.shape}")
    if arr.dtype.kind not in "iu" and not (arr.dtype.kind == "f" and np.all(arr == np.round(arr))):
        raise ValueError(f"actions must be integers in 0..{NUM_ACTIONS - 1}, got dtype {arr.dtype}")
    if np.any(arr < 0) or np.any(arr >= NUM_ACTIONS):
        raise ValueError(f"actions must be integers in 0..{NUM_ACTIONS - 1} (Table 1), got {arr.tolist()}")
    return arr.astype(np.int64)


# --- Geometry --------------------------------------------------------------------------------------------
def rectangle_corners(pose: np.ndarray, half: np.ndarray, offset: float = 0.0) -> np.ndarray:
    """Corners ``(..., 4, 2)`` of a rectangle of half extents ``half`` whose centre lies ``offset``
    ahead of ``pose`` along its heading."""
    pose = np.asarray(pose, dtype=float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * half + [offset, 0.0]  # (4, 2)
    x = pose[..., None, 0] + c[..., None] * local[:, 0] - s[..., None] * local[:, 1]
    y = pose[..., None, 1] + s[..., None] * local[:, 0] + c[..., None] * local[:, 1]
    return np.stack([x, y], axis=-1)


def robot_corners(robot_poses: np.ndarray) -> np.ndarray:
    return rectangle_corners(robot_poses, ROBOT_HALF, ROBOT_BOX_OFFSET)


def pallet_corners(pallet_pose: np.ndarray) -> np.ndarray:
    return rectangle_corners(pallet_pose, PALLET_HALF)


def wall_gap(corners: np.ndarray) -> np.ndarray:
    """Smallest distance ``(...)`` from the corners ``(..., 4, 2)`` to any wall face (negative inside a
    wall)."""
    gaps = np.stack(
        [
            corners[..., 0] - ARENA_X[0],
            ARENA_X[1] - corners[..., 0],
            corners[..., 1] - ARENA_Y[0],
            ARENA_Y[1] - corners[..., 1],
        ],
        axis=-1,
    )
    return gaps.min(axis=(-2, -1))


def wall_contacts(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which bodies touch a wall: ``(pallet (...), robots (..., R))`` booleans (the events of eq. 7)."""
    pallet = wall_gap(pallet_corners(pallet_pose)) < WALL_TOUCH_TOLERANCE
    robots = wall_gap(robot_corners(robot_poses)) < WALL_TOUCH_TOLERANCE
    return pallet, robots


def rectangles_overlap(a: np.ndarray, b: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """Separating-axis test on corners ``(..., 4, 2)``: True where the rectangles are closer than
    ``clearance`` along every edge normal of both."""
    a, b = np.broadcast_arrays(a, b)
    edges = np.concatenate([a[..., 1:3, :] - a[..., 0:2, :], b[..., 1:3, :] - b[..., 0:2, :]], axis=-2)
    axes = edges / np.linalg.norm(edges, axis=-1, keepdims=True)  # (..., 4, 2) unit edge directions
    pa = np.einsum("...kd,...cd->...kc", axes, a)  # projections (..., axis, corner)
    pb = np.einsum("...kd,...cd->...kc", axes, b)
    separated = (pa.min(-1) - pb.max(-1) >= clearance) | (pb.min(-1) - pa.max(-1) >= clearance)
    return ~separated.any(axis=-1)


# --- State (eq. 5) -------------------------------------------------------------------------------------
def _relative(robot_poses: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
    """``[d, cos(theta), sin(theta)]`` ``(..., R, 3)`` of a target ``(..., 2)`` seen from each robot, theta
    being the angle from the robot heading to the target."""
    return _seen_from(robot_poses, target_xy[..., None, :])


def _seen_from(robot_poses: np.ndarray, targets_xy: np.ndarray) -> np.ndarray:
    """``[d, cos(theta), sin(theta)]`` ``(..., R, 3)`` of each robot's own target ``(..., R, 2)``."""
    delta = targets_xy - robot_poses[..., :2]
    distance = np.linalg.norm(delta, axis=-1)
    theta = np.arctan2(delta[..., 1], delta[..., 0]) - robot_poses[..., 2]
    return np.stack([distance, np.cos(theta), np.sin(theta)], axis=-1)


def observation(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """Eq. 5 for every robot: ``(..., R, 6)`` = [d(r,o), cos, sin of the angle to the pallet, d(r,g),
    cos, sin of the angle to the goal]."""
    robot_poses = np.asarray(robot_poses, dtype=float)
    pallet_xy = np.asarray(pallet_pose, dtype=float)[..., :2]
    goal_xy = np.broadcast_to(GOAL, pallet_xy.shape)
    return np.concatenate([_relative(robot_poses, pallet_xy), _relative(robot_poses, goal_xy)], axis=-1)


def has_last_action(state: str) -> bool:
    return "last_action" in STATE_PARTS[check_state(state)]


def has_partner(state: str) -> bool:
    """Whether ``state`` shows each robot its partner (a scene of two or more robots)."""
    return "partner" in STATE_PARTS[check_state(state)]


def reads_prefix(inner: str, state: str) -> bool:
    """Whether every frame of ``state`` starts with the frame of ``inner`` (its parts first, in order): a
    Q_single trained on ``inner`` then reads the first ``frame_size(inner)`` numbers of each frame."""
    parts = STATE_PARTS[check_state(inner)]
    return STATE_PARTS[check_state(state)][: len(parts)] == parts


def frame_size(state: str = DEFAULT_STATE) -> int:
    """Numbers in one robot's frame of ``state``: 6 (eq. 5), + 6 (previous action), + 4 (walls), + 2
    (pallet yaw), + 5 (partner); the layout is ``frame_bounds``'."""
    return frame_bounds(state)[0].size


def frame_bounds(state: str = DEFAULT_STATE) -> tuple[np.ndarray, np.ndarray]:
    """The range ``(low, high)`` of one frame of ``state``: distances up to the arena's diagonal (and 10 cm
    of contact give), cosines and sines in [-1, 1], the one-hot in [0, 1], walls in [0, WALL_RANGE]."""
    diagonal = np.hypot(np.ptp(ARENA_X), np.ptp(ARENA_Y)) + 0.1
    bounds = {
        "last_action": ([0.0] * NUM_ACTIONS, [1.0] * NUM_ACTIONS),
        "walls": ([0.0] * 4, [WALL_RANGE] * 4),
        "pallet_yaw": ([-1.0] * 2, [1.0] * 2),
        "partner": ([0.0] + [-1.0] * 4, [diagonal] + [1.0] * 4),
    }
    low = [0.0, -1.0, -1.0, 0.0, -1.0, -1.0]
    high = [diagonal, 1.0, 1.0, diagonal, 1.0, 1.0]
    for part in STATE_PARTS[check_state(state)]:
        low, high = low + bounds[part][0], high + bounds[part][1]
    return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)


def pallet_yaw(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """The pallet's yaw relative to each robot's heading ``(..., R, 2)``: ``[cos 2 phi, sin 2 phi]``, phi
    the pallet's yaw minus the robot's; twice the angle, as the footprint is the same turned by 180
    degrees (which face a robot is at, and which way the pallet's long side runs, from its own axes)."""
    phi = np.asarray(pallet_pose, dtype=float)[..., None, 2] - np.asarray(robot_poses, dtype=float)[..., 2]
    return np.stack([np.cos(2.0 * phi), np.sin(2.0 * phi)], axis=-1)


def partner_index(robot_poses: np.ndarray) -> np.ndarray:
    """Each robot's partner ``(..., R)``: the nearest other robot (with two robots, the other one)."""
    xy = np.asarray(robot_poses, dtype=float)[..., :2]
    num_robots = xy.shape[-2]
    if num_robots < 2:
        raise ValueError("a robot's partner needs two or more robots")
    distance = np.linalg.norm(xy[..., :, None, :] - xy[..., None, :, :], axis=-1)
    distance[..., np.arange(num_robots), np.arange(num_robots)] = np.inf
    return np.argmin(distance, axis=-1)


def partner(robot_poses: np.ndarray) -> np.ndarray:
    """Each robot's partner (``partner_index``) seen from it ``(..., R, 5)``: ``[d, cos, sin]`` of the angle
    from its heading to the partner's pose (as eq. 5 sees the pallet), then ``[cos, sin]`` of the
    partner's heading minus its own."""
    robot_poses = np.asarray(robot_poses, dtype=float)
    other = np.take_along_axis(robot_poses, partner_index(robot_poses)[..., None], axis=-2)
    heading = other[..., 2] - robot_poses[..., 2]
    return np.concatenate(
        [_seen_from(robot_poses, other[..., :2]), np.stack([np.cos(heading), np.sin(heading)], axis=-1)],
        axis=-1,
    )


def wall_distances(robot_poses: np.ndarray) -> np.ndarray:
    """Each robot's distances ``(..., R, 4)`` to the walls [ahead, left, behind, right]: from its pose (the
    wheel-axle centre, base_footprint) along the rays at 0, +90, 180 and -90 degrees from its heading to
    the first inner wall face they meet, like four beams of a 360-degree LiDAR that sees only the walls
    (not the pallet, not the other robot); clipped to [0, WALL_RANGE]. The collision box reaches 0.069 m
    ahead of the pose, 0.197 m behind and 0.133 m to each side, so a robot square against a wall reads
    about those values."""
    robot_poses = np.asarray(robot_poses, dtype=float)
    x, y = robot_poses[..., 0, None], robot_poses[..., 1, None]
    angle = robot_poses[..., 2, None] + np.array([0.0, 0.5, 1.0, 1.5]) * np.pi  # (..., R, 4)
    c, s = np.cos(angle), np.sin(angle)
    tiny = 1e-12  # a ray along a wall never meets it
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > tiny, (ARENA_X[1] - x) / c, np.where(c < -tiny, (ARENA_X[0] - x) / c, np.inf))
        ty = np.where(s > tiny, (ARENA_Y[1] - y) / s, np.where(s < -tiny, (ARENA_Y[0] - y) / s, np.inf))
    return np.clip(np.minimum(tx, ty), 0.0, WALL_RANGE)


def last_action_one_hot(last_actions: np.ndarray) -> np.ndarray:
    """The previous actions ``(..., R)`` (``NO_ACTION``: none yet) as one-hots ``(..., R, 6)``."""
    last_actions = np.asarray(last_actions)
    return (last_actions[..., None] == np.arange(NUM_ACTIONS)).astype(float)


def frame(
    robot_poses: np.ndarray,
    pallet_pose: np.ndarray,
    last_actions: np.ndarray | None = None,
    state: str = DEFAULT_STATE,
) -> np.ndarray:
    """Every robot's frame of ``state`` ``(..., R, frame_size(state))``: eq. 5 (``observation``), then the
    parts ``state`` has, in ``STATE_PARTS``' order: the previous action one-hot (``last_actions (..., R)``,
    ``NO_ACTION`` in an episode's first frame), the wall distances (``wall_distances``), the pallet's yaw
    (``pallet_yaw``), the partner (``partner``). ``state="paper"`` is eq. 5 itself."""
    parts = [observation(robot_poses, pallet_pose)]
    for part in STATE_PARTS[check_state(state)]:
        if part == "last_action":
            if last_actions is None:
                raise ValueError(f"state {state!r} needs the robots' previous actions")
            parts.append(last_action_one_hot(np.broadcast_to(last_actions, parts[0].shape[:-1])))
        elif part == "walls":
            parts.append(wall_distances(robot_poses))
        elif part == "pallet_yaw":
            parts.append(pallet_yaw(robot_poses, pallet_pose))
        else:
            parts.append(partner(robot_poses))
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=-1)


def robot_pallet_distance(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """d(r_i, o) ``(..., R)``."""
    return np.linalg.norm(np.asarray(pallet_pose)[..., None, :2] - np.asarray(robot_poses)[..., :2], axis=-1)


def pallet_goal_distance(pallet_pose: np.ndarray) -> np.ndarray:
    """d(o, g) ``(...)``."""
    return np.linalg.norm(np.asarray(pallet_pose)[..., :2] - GOAL, axis=-1)


def success(pallet_pose: np.ndarray) -> np.ndarray:
    """Transport succeeded: the pallet centre is within d_success of the goal (eq. 1)."""
    return pallet_goal_distance(pallet_pose) < D_SUCCESS


# --- Which face each robot pushes, and whether they push together -----------------------------------------
# The outward normals of the pallet's faces in its frame (x along its 1.2 m side): +x, -x, +y, -y.
FACE_NORMALS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def in_pallet_frame(xy: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """World vectors ``(..., 2)`` in the frame of pallet poses ``(..., 3)`` (x along its 1.2 m side)."""
    xy, pallet_pose = np.asarray(xy, dtype=float), np.asarray(pallet_pose, dtype=float)
    c, s = np.cos(pallet_pose[..., 2]), np.sin(pallet_pose[..., 2])
    return np.stack([c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1]], axis=-1)


def pallet_faces(robot_poses: np.ndarray, pallet_pose: np.ndarray, at: float = AT_FACE) -> np.ndarray:
    """The face each robot is at ``(..., R)``: an index into ``FACE_NORMALS``, the face nearest to it, or -1
    when it is more than ``at`` m (``AT_FACE``) from the pallet's footprint."""
    pallet_pose = np.asarray(pallet_pose, dtype=float)
    p = in_pallet_frame(
        np.asarray(robot_poses, dtype=float)[..., :2] - pallet_pose[..., None, :2], pallet_pose[..., None, :]
    )
    away = np.linalg.norm(np.maximum(np.abs(p) - PALLET_HALF, 0.0), axis=-1) > at
    along_x = np.abs(p[..., 0]) / PALLET_HALF[0] > np.abs(p[..., 1]) / PALLET_HALF[1]
    face = np.where(along_x, np.where(p[..., 0] > 0, 0, 1), np.where(p[..., 1] > 0, 2, 3))
    return np.where(away, -1, face)


def push_to_goal(faces: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """The cosine ``(..., R)`` of the angle between the push of a robot at each face (its inward normal) and
    the direction from the pallet to the goal (0 for a robot away from the pallet)."""
    pallet_pose = np.asarray(pallet_pose, dtype=float)
    to_goal = in_pallet_frame(GOAL - pallet_pose[..., :2], pallet_pose)
    to_goal = to_goal / np.maximum(np.linalg.norm(to_goal, axis=-1, keepdims=True), 1e-9)
    cosine = np.einsum("...rk,...k->...r", -FACE_NORMALS[np.maximum(faces, 0)], to_goal)
    return np.where(np.asarray(faces) < 0, 0.0, cosine)


def together(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """How much the robots push together towards the goal ``(...)`` (beyond the paper): over the pairs of
    robots, the mean of [both at one face] times the positive part of that face's ``push_to_goal``; 0 for
    one robot. Two pushes at right angles (adjacent faces) or against each other count nothing: only side
    by side do two robots move the heavy pallet (docs/cooperation.md)."""
    faces = pallet_faces(robot_poses, pallet_pose)
    num_robots = faces.shape[-1]
    if num_robots < 2:
        return np.zeros(faces.shape[:-1])
    push = np.maximum(push_to_goal(faces, pallet_pose), 0.0)
    i, j = np.triu_indices(num_robots, k=1)
    same = (faces[..., i] == faces[..., j]) & (faces[..., i] >= 0)
    return np.where(same, push[..., i], 0.0).mean(axis=-1)


# --- Reward (eq. 7) ------------------------------------------------------------------------------------
def reward(
    prev_robot_poses: np.ndarray,
    prev_pallet_pose: np.ndarray,
    robot_poses: np.ndarray,
    pallet_pose: np.ndarray,
    pallet_touched_wall: np.ndarray,
    robot_touched_wall: np.ndarray,
    wall_penalty: str = DEFAULT_WALL_PENALTY,
    wall_penalty_scale: float = DEFAULT_WALL_PENALTY_SCALE,
    together_weight: float = DEFAULT_TOGETHER_WEIGHT,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 7 over one control step: returns ``(reward (...), success (...))``.

    ``pallet_touched_wall (...)`` and ``robot_touched_wall (..., R)`` say whether the body touched a wall
    at any physics substep of the step. For two robots the approach term averages over the robots.
    ``wall_penalty``: see ``WALL_PENALTY_MODES`` (a pallet contact outranks a robot contact in both);
    ``wall_penalty_scale``: the factor on both penalties (``DEFAULT_WALL_PENALTY_SCALE``).
    ``together_weight`` (beyond the paper; 0: off): a third distance-like term, the weight times the rise
    of ``together`` over the step, a potential's difference as eq. 7's own terms are (Ng et al. 1999).
    """
    approach = (
        robot_pallet_distance(prev_robot_poses, prev_pallet_pose)
        - robot_pallet_distance(robot_poses, pallet_pose)
    ).mean(axis=-1)
    transport = pallet_goal_distance(prev_pallet_pose) - pallet_goal_distance(pallet_pose)
    done = success(pallet_pose)
    shaping = WEIGHT_APPROACH * approach + WEIGHT_TRANSPORT * transport
    if check_non_negative("together_weight", together_weight) > 0.0:
        shaping = shaping + together_weight * (
            together(robot_poses, pallet_pose) - together(prev_robot_poses, prev_pallet_pose)
        )
    robot_touched = np.asarray(robot_touched_wall).any(axis=-1)
    penalty = check_non_negative("wall_penalty_scale", wall_penalty_scale) * np.where(
        pallet_touched_wall, REWARD_PALLET_WALL, np.where(robot_touched, REWARD_ROBOT_WALL, 0.0)
    )
    if check_wall_penalty(wall_penalty) == "add":
        r = shaping + penalty
    else:
        r = np.where(np.asarray(pallet_touched_wall) | robot_touched, penalty, shaping)
    r = np.where(done, REWARD_SUCCESS, r)
    return r, done


# --- Actions and noise (Table 1, eq. 8) ----------------------------------------------------------------
def action_velocities(actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Table 1: commanded ``(v, w)`` for integer actions of any shape (validated)."""
    arr = check_actions(actions, np.shape(actions))
    return ACTION_V[arr], ACTION_W[arr]


def add_action_noise(
    v: np.ndarray, w: np.ndarray, sigma: float | np.ndarray, rng: NormalSampler
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 8: add N(0, sigma) independently to v and to w of every robot; ``sigma`` one number, or one per
    env ``(E,)`` for ``v`` and ``w`` of shape ``(E, R)`` (every draw is made then, one of sigma 0 adds 0)."""
    sigma = np.asarray(sigma, dtype=float)
    if not sigma.any():
        return v, w
    scale = sigma.reshape(sigma.shape + (1,) * (np.ndim(v) - sigma.ndim))
    noise = rng.normal(0.0, scale, size=(2, *np.shape(v)))
    return v + noise[0], w + noise[1]


def draw_action_noise(
    action_noise: float | tuple[float, ...], rng: np.random.Generator, size: int
) -> np.ndarray:
    """Eq. 8's sigma of ``size`` new episodes ``(size,)``: ``action_noise`` itself when one number (nothing
    drawn), else each drawn uniformly from its values (beyond the paper: training under noise of several
    levels, Tessler et al. 2019)."""
    if np.ndim(action_noise) == 0:
        return np.full(size, float(action_noise))
    return rng.choice(np.asarray(action_noise, dtype=float), size=size)


# --- Region-growing spawn (Sec. 6.1, Fig. 2b) -----------------------------------------------------------
def region(stage: int | np.ndarray, num_stages: int = NUM_STAGES) -> np.ndarray:
    """The stage-j rectangle ``[x_min, x_max, y_min, y_max]`` (``(..., 4)``): it reaches j/H of the way
    from the goal to each wall (east, south, west and north separately)."""
    frac = check_stage(stage, num_stages) / num_stages
    gx, gy = GOAL
    return np.stack(
        [
            gx - frac * (gx - ARENA_X[0]),
            gx + frac * (ARENA_X[1] - gx),
            gy - frac * (gy - ARENA_Y[0]),
            gy + frac * (ARENA_Y[1] - gy),
        ],
        axis=-1,
    )


def spawn_is_valid(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """Every body fully inside the walls, no two bodies overlapping, the pallet not already at the goal."""
    pallet = pallet_corners(pallet_pose)  # (..., 4, 2)
    robots = robot_corners(robot_poses)  # (..., R, 4, 2)
    ok = (wall_gap(pallet) >= SPAWN_CLEARANCE) & ~success(pallet_pose)
    ok &= (wall_gap(robots) >= SPAWN_CLEARANCE).all(axis=-1)
    ok &= ~rectangles_overlap(robots, pallet[..., None, :, :], SPAWN_CLEARANCE).any(axis=-1)
    num_robots = robots.shape[-3]
    for i in range(num_robots):
        for j in range(i + 1, num_robots):
            ok &= ~rectangles_overlap(robots[..., i, :, :], robots[..., j, :, :], SPAWN_CLEARANCE)
    return ok


def sample_spawn(
    rng: np.random.Generator,
    num_envs: int,
    num_robots: int,
    stage: int | np.ndarray,
    num_stages: int = NUM_STAGES,
    max_tries: int = SPAWN_MAX_TRIES,
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform poses in the stage region (Algorithm 1 line 6): ``(robots (E, R, 3), pallet (E, 3))``.

    Positions are uniform in the region of each env's stage (scalar or ``(E,)``), yaws uniform in
    [-pi, pi); whole configurations are redrawn until valid (``spawn_is_valid``).
    """
    check_num_robots(num_robots)
    bounds = np.broadcast_to(region(stage, num_stages), (num_envs, 4))
    robots = np.zeros((num_envs, num_robots, 3))
    pallet = np.zeros((num_envs, 3))
    todo = np.arange(num_envs)
    for _ in range(max_tries):
        if todo.size == 0:
            return robots, pallet
        b = bounds[todo]
        lo, hi = b[:, None, [0, 2]], b[:, None, [1, 3]]
        xy = lo + (hi - lo) * rng.random((todo.size, num_robots + 1, 2))
        yaw = rng.uniform(-np.pi, np.pi, (todo.size, num_robots + 1, 1))
        poses = np.concatenate([xy, yaw], axis=-1)
        ok = spawn_is_valid(poses[:, 1:], poses[:, 0])
        robots[todo[ok]] = poses[ok, 1:]
        pallet[todo[ok]] = poses[ok, 0]
        todo = todo[~ok]
    if todo.size == 0:
        return robots, pallet
    raise SpawnError(
        f"could not place the pallet and {num_robots} robot(s) without overlaps inside the stage region "
        f"{bounds[todo[0]].round(3).tolist()} after {max_tries} tries"
    )
