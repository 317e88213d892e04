"""The many-robot task as a PettingZoo ``ParallelEnv``: one agent per robot (two in Sec. 7.3; beyond the
paper up to four), each observing its own last ``frames`` frames (eq. 5, or ``settings.state``'s) and
choosing one of Table 1's actions; every agent receives the team reward of eq. 7."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from paper_repro import rules
from paper_repro.envs.transport import RENDER_MODES, TransportCore, check_render_mode, frame_space
from paper_repro.scene.settings import TWO_ROBOTS, SceneSettings


def agent_names(num_robots: int) -> list[str]:
    """The agents of a scene of ``num_robots`` robots: ``robot_0``, ``robot_1``, ..."""
    return [f"robot_{i}" for i in range(num_robots)]


class TransportParallelEnv(ParallelEnv):
    """Two robots and, by default, the heavy pallet (``settings``: :class:`SceneSettings` with
    ``num_robots`` 2 to 4, one agent each), one episode at a time; ``state()`` is the joint observation
    Q_multi reads (Fig. 3)."""

    metadata = {"name": "paper_repro_transport_v0", "render_modes": list(RENDER_MODES), "render_fps": 2}

    def __init__(
        self, settings: SceneSettings = TWO_ROBOTS, frames: int = 3, render_mode: str | None = None,
        start_frames: str = rules.DEFAULT_START_FRAMES,
    ) -> None:  # fmt: skip
        check_render_mode(render_mode)
        if settings.num_robots < 2:
            raise ValueError(
                f"settings.num_robots must be 2 or more (one agent per robot), got {settings.num_robots}"
            )
        self._core = TransportCore(
            1, settings, frames, "multi_discrete", nthread=1, start_frames=start_frames
        )
        self.possible_agents = agent_names(settings.num_robots)
        self.agents: list[str] = []
        self.render_mode = render_mode
        self._observation_space = frame_space(settings, frames)
        self._action_space = spaces.Discrete(rules.NUM_ACTIONS)
        self.state_space = self._core.single_observation_space

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_space

    def _observations(self) -> dict[str, np.ndarray]:
        own = self._core.frames.per_robot()[0].astype(np.float32)
        return {agent: own[k] for k, agent in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """``options={"stage": j}``: the region-growing stage of this episode and the next (first: H)."""
        _, info = self._core.reset(None if seed is None else [seed], options)
        self.agents = list(self.possible_agents)
        return self._observations(), {agent: self._core.first(info) for agent in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        joint = np.array([[actions[agent] for agent in self.possible_agents]])
        _, reward, terminated, truncated, info = self._core.step(joint)
        shared = self._core.first(info)
        agents = self.agents
        observations = self._observations()
        out = (
            {agent: observations[agent] for agent in agents},
            {agent: float(reward[0]) for agent in agents},
            {agent: bool(terminated[0]) for agent in agents},
            {agent: bool(truncated[0]) for agent in agents},
            {agent: dict(shared) for agent in agents},
        )
        if terminated[0] or truncated[0]:
            self.agents = []
        return out

    def state(self) -> np.ndarray:
        return self._core.observation()[0]

    def render(self) -> np.ndarray | None:
        return None if self.render_mode is None else self._core.pictures()[0]

    def close(self) -> None:
        self._core.sim.close()
