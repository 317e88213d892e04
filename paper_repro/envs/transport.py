"""The paper's task as a Gymnasium env and vector env, over the batched simulator of the scene.

Observation: each robot's last ``frames`` frames, oldest first (Fig. 3; a new episode repeats its first
frame, or with ``start_frames="zeros"`` starts from zeros), robot 1's before robot 2's, flattened:
``Box((R * frames * F,))``; a frame is eq. 5 (F = 6) or what ``settings.state`` adds (``rules.frame``).
Action: Table 1's six for one robot (``Discrete(6)``); for two, the joint action ``a1 * 6 + a2`` of
Q_multi (``Discrete(36)``, Fig. 3), for R robots (beyond the paper: up to four) the same in base 6
(``Discrete(6**R)``), or one action per robot (``MultiDiscrete([6] * R)``). Reward: eq. 7 (the team's);
``terminated`` on success, ``truncated`` at T; ``info`` holds the poses and the wall contacts. The
region-growing stage: ``reset(options={"stage": j})`` sets it for this episode and the ones after (also
those an autoreset starts) until it is set again; H, the whole arena, to begin with.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from paper_repro import rules
from paper_repro.envs.render import top_down
from paper_repro.learn.policy import FrameStack, decode_joint_actions
from paper_repro.scene.settings import ONE_ROBOT, SceneSettings
from paper_repro.sim import BatchedTransport

JOINT_ACTIONS = ("discrete", "multi_discrete")
RENDER_MODES = ("rgb_array",)


def frame_space(settings: SceneSettings, frames: int) -> spaces.Box:
    """One robot's ``frames`` stacked frames of ``settings.state``, flattened (``rules.frame_bounds``)."""
    low, high = rules.frame_bounds(settings.state)
    return spaces.Box(np.tile(low, frames), np.tile(high, frames), (frames * low.size,), dtype=np.float32)


def check_render_mode(render_mode: str | None) -> None:
    if render_mode not in (None, *RENDER_MODES):
        raise ValueError(f"render_mode must be None or one of {list(RENDER_MODES)}, got {render_mode!r}")


class TransportCore:
    """What the single, the vector and the multi-agent env share: the simulator, the frame stacks, the
    spaces, the pictures."""

    def __init__(
        self, num_envs: int, settings: SceneSettings, frames: int, joint_action: str, nthread: int | None,
        start_frames: str = rules.DEFAULT_START_FRAMES,
    ) -> None:  # fmt: skip
        if joint_action not in JOINT_ACTIONS:
            raise ValueError(f"joint_action must be one of {JOINT_ACTIONS}, got {joint_action!r}")
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
            raise ValueError(f"frames must be a positive integer, got {frames!r}")
        self.sim = BatchedTransport(num_envs, settings, seed=list(range(num_envs)), nthread=nthread)
        num_robots = self.num_robots = settings.num_robots
        self.joint_action = joint_action
        self.frames = FrameStack(num_envs, num_robots, frames, settings.state, start_frames)
        self.single_observation_space = frame_space(settings, num_robots * frames)
        self.single_action_space: spaces.Space = (
            spaces.MultiDiscrete([rules.NUM_ACTIONS] * num_robots)
            if joint_action == "multi_discrete" and num_robots > 1
            else spaces.Discrete(rules.NUM_ACTIONS**num_robots)
        )

    def actions(self, actions: Any) -> np.ndarray:
        """Per-robot Table 1 actions ``(E, R)`` from the envs' actions."""
        actions = np.asarray(actions, dtype=np.int64)
        if isinstance(self.single_action_space, spaces.MultiDiscrete):
            return actions.reshape(-1, self.num_robots)
        return decode_joint_actions(actions.reshape(-1), self.num_robots)

    def reset(self, seeds: list[int] | None, options: dict | None) -> tuple[np.ndarray, dict]:
        if seeds is not None:
            self.sim.reseed(seeds)
        obs = self.sim.reset(stage=(options or {}).get("stage"))  # None: the stage of the last episode
        self.frames.reset(obs)
        n = self.sim.num_envs
        no_contact = {
            "pallet_wall": np.zeros(n, dtype=bool),
            "robot_wall": np.zeros((n, self.num_robots), dtype=bool),
            "reset": np.ones(n, dtype=bool),
        }
        return self.observation(), self.info(*self.sim.poses()) | no_contact

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        obs, reward, terminated, truncated, info = self.sim.step(self.actions(actions))
        self.frames.push(obs)
        self.frames.reset(obs, info["reset"])  # an env restarted by the autoreset begins a new stack
        extra = {"pallet_wall": info["pallet_wall"], "robot_wall": info["robot_wall"], "reset": info["reset"]}
        return (
            self.observation(), reward, terminated, truncated,
            self.info(info["robot_poses"], info["pallet_pose"]) | extra,
        )  # fmt: skip

    def observation(self) -> np.ndarray:
        return self.frames.joint().astype(np.float32)

    @staticmethod
    def info(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> dict:
        return {"robot_poses": robot_poses, "pallet_pose": pallet_pose}

    @staticmethod
    def first(info: dict) -> dict:
        """The first env's entries of a batch ``info`` (the one-episode envs)."""
        return {k: v[0] for k, v in info.items()}

    def pictures(self) -> list[np.ndarray]:
        """The top-down view of every env (``render_mode="rgb_array"``)."""
        robots, pallet = self.sim.poses()
        return [top_down(r, p) for r, p in zip(robots, pallet, strict=True)]


class TransportEnv(gymnasium.Env):
    """One episode of the paper's task (module docstring): ``settings`` the scene (:class:`SceneSettings`:
    robots, pallet, noise, control period, T, wall penalty, state; default one robot and the light pallet),
    ``frames`` frames per robot (Fig. 3: 3), ``joint_action`` ``discrete`` (6^R joint actions: 36 for
    two robots) or ``multi_discrete`` (two or more robots), ``start_frames`` ``repeat`` or ``zeros`` (a
    new episode's older frames). The numbers are those of ``BatchedTransport`` with one env;
    ``reset(seed=s)`` gives the same episode for the same s."""

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 2}

    def __init__(
        self, settings: SceneSettings = ONE_ROBOT, frames: int = 3,
        joint_action: str = "discrete", render_mode: str | None = None,
        start_frames: str = rules.DEFAULT_START_FRAMES,
    ) -> None:  # fmt: skip
        check_render_mode(render_mode)
        self._core = TransportCore(1, settings, frames, joint_action, nthread=1, start_frames=start_frames)
        self.observation_space = self._core.single_observation_space
        self.action_space = self._core.single_action_space
        self.render_mode = render_mode

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, info = self._core.reset(None if seed is None else [seed], options)
        return obs[0], self._core.first(info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self._core.step(np.asarray(action)[None])
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._core.first(info)

    def render(self) -> np.ndarray | None:
        return None if self.render_mode is None else self._core.pictures()[0]

    def close(self) -> None:
        self._core.sim.close()


class TransportVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` episodes of the paper's task stepped together by one ``BatchedTransport``, with
    Gymnasium's next-step autoreset: the step after an episode ends starts the next one (reward 0,
    ``info["reset"]``). Env k draws its spawns and noise from its own stream, seeded ``seed + k`` by
    ``reset(seed=seed)``: the same numbers as ``num_envs`` copies of :class:`TransportEnv` (tested).
    The keyword arguments are :class:`TransportEnv`'s; ``nthread``: the simulator's threads."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": list(RENDER_MODES)}

    def __init__(
        self, num_envs: int, settings: SceneSettings = ONE_ROBOT, frames: int = 3,
        joint_action: str = "discrete", nthread: int | None = None, render_mode: str | None = None,
        start_frames: str = rules.DEFAULT_START_FRAMES,
    ) -> None:  # fmt: skip
        check_render_mode(render_mode)
        self._core = TransportCore(num_envs, settings, frames, joint_action, nthread, start_frames)
        self.num_envs = num_envs
        self.single_observation_space = self._core.single_observation_space
        self.single_action_space = self._core.single_action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = render_mode

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        """``seed``: an int (env k gets seed + k, as Gymnasium's own vector envs do) or one per env;
        ``options={"stage": j}``: the stage of every env from now on (an int, or one per env)."""
        if seed is not None:
            seed = [seed + k for k in range(self.num_envs)] if np.ndim(seed) == 0 else list(seed)
        return self._core.reset(seed, options)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        return self._core.step(actions)

    def render(self) -> tuple[np.ndarray, ...] | None:
        return None if self.render_mode is None else tuple(self._core.pictures())

    def close_extras(self, **kwargs: Any) -> None:
        self._core.sim.close()
