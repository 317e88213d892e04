"""Episode bookkeeping shared by training and evaluation: returns, distances travelled, wall hits."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from paper_repro.sim import BatchedTransport

# Columns of one finished episode (episodes.csv and the per-episode evaluation CSV share them).
EPISODE_FIELDS = ("reward", "steps", "success", "pallet_distance", "robot_distance", "wall_hits")


class EpisodeStats:
    """Running totals of each env's current episode.

    ``reward``: the return (sum of eq. 7 rewards); ``pallet_distance`` / ``robot_distance``: path length
    travelled by the pallet and by the robots (mean over robots), in m (Table 3); ``wall_hits``: control
    steps in which the pallet or a robot touched a wall.
    """

    def __init__(self, num_envs: int, num_robots: int) -> None:
        self.reward = np.zeros(num_envs)
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.pallet_distance = np.zeros(num_envs)
        self.robot_distance = np.zeros(num_envs)
        self.wall_hits = np.zeros(num_envs, dtype=np.int64)
        self._robot_xy = np.zeros((num_envs, num_robots, 2))
        self._pallet_xy = np.zeros((num_envs, 2))

    def reset(self, mask: np.ndarray, robot_poses: np.ndarray, pallet_pose: np.ndarray) -> None:
        """Start new episodes in the envs of ``mask`` from the current poses of every env."""
        for totals in (self.reward, self.steps, self.pallet_distance, self.robot_distance, self.wall_hits):
            totals[mask] = 0
        self._robot_xy[mask] = robot_poses[mask, :, :2]
        self._pallet_xy[mask] = pallet_pose[mask, :2]

    def update(self, reward: np.ndarray, info: dict, mask: np.ndarray) -> None:
        """Add one control step of the envs in ``mask`` (``info`` from ``BatchedTransport.step``)."""
        robot_xy, pallet_xy = info["robot_poses"][..., :2], info["pallet_pose"][:, :2]
        self.reward[mask] += reward[mask]
        self.steps[mask] += 1
        self.pallet_distance[mask] += np.linalg.norm(pallet_xy - self._pallet_xy, axis=-1)[mask]
        self.robot_distance[mask] += np.linalg.norm(robot_xy - self._robot_xy, axis=-1).mean(-1)[mask]
        self.wall_hits[mask] += (info["pallet_wall"] | info["robot_wall"].any(-1))[mask]
        self._robot_xy[mask] = robot_xy[mask]
        self._pallet_xy[mask] = pallet_xy[mask]

    def record(self, env: int, success: bool) -> dict:
        """The finished episode of ``env`` as a row of :data:`EPISODE_FIELDS`."""
        return {
            "reward": float(self.reward[env]),
            "steps": int(self.steps[env]),
            "success": int(success),
            "pallet_distance": float(self.pallet_distance[env]),
            "robot_distance": float(self.robot_distance[env]),
            "wall_hits": int(self.wall_hits[env]),
        }

    def state_dict(self) -> dict:
        return {k: v.copy() for k, v in vars(self).items()}

    def load_state_dict(self, state: dict) -> None:
        for k, v in state.items():
            setattr(self, k, v.copy())


Policy = Callable[[np.ndarray], np.ndarray]


def run_episodes(
    policy: Policy,
    sim: BatchedTransport,
    robot_poses: np.ndarray,
    pallet_pose: np.ndarray,
    reset_policy: Callable[[np.ndarray | None], None] | None = None,
    on_step: Callable[[np.ndarray, dict, np.ndarray], None] | None = None,
) -> list[dict]:
    """One episode per env of ``sim`` from the given starts; returns their rows in env order.

    ``policy(obs (E, R, F)) -> actions (E, R)`` (F: ``rules.frame_size``); ``reset_policy(None)`` is
    called before the first step; ``on_step(reward, info, running)`` after every step (``running``: the
    envs that took it), e.g. to keep the trajectories.
    """
    sim.set_poses(robot_poses, pallet_pose)
    robots, pallet = sim.poses()
    obs = sim.observe()
    stats = EpisodeStats(sim.num_envs, sim.num_robots)
    running = np.ones(sim.num_envs, dtype=bool)
    stats.reset(running, robots, pallet)
    if reset_policy is not None:
        reset_policy(None)
    rows: list[dict | None] = [None] * sim.num_envs
    while running.any():
        obs, reward, terminated, truncated, info = sim.step(policy(obs), active=running)
        stats.update(reward, info, running)
        if on_step is not None:
            on_step(reward, info, running)
        for env in np.flatnonzero(running & (terminated | truncated)):
            rows[env] = stats.record(env, bool(terminated[env]))
        running &= ~(terminated | truncated)
    return rows  # type: ignore[return-value]
