"""DQN with the region-growing curriculum (Algorithm 1), with episodes collected by E parallel envs.

Accounting follows the paper per finished episode: episodes are numbered in the order they start, and
that number sets the stage and epsilon; every finished episode triggers L gradient steps; the target
network is copied every K finished episodes. With ``num_envs = 1`` this is exactly Algorithm 1.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import torch

from paper_repro.config import Experiment
from paper_repro.learn import schedules
from paper_repro.learn.episodes import EpisodeStats
from paper_repro.learn.policy import OBS_DIM, FrameStack, decode_joint_actions, greedy, joint_action_count
from paper_repro.learn.qnet import DQNLearner, UpdateSettings
from paper_repro.learn.replay import ReplayMemory
from paper_repro.sim import BatchedTransport

UPDATE_LOG_EVERY = 100  # gradient steps per row of updates.csv
UPDATE_STATS = ("td_loss", "q_mean", "q_max", "grad_norm")  # means over those steps


@dataclass
class Timers:
    """Wall time of the run in s, over every session of a resumed run."""

    simulation: float = 0.0
    """In the simulator (steps and spawns)."""
    updates: float = 0.0
    """In gradient steps, mini-batch sampling included."""
    evaluation: float = 0.0
    """In the periodic greedy evaluations."""
    checkpoints: float = 0.0
    """Writing checkpoints."""
    total: float = 0.0
    """Everything, up to the last time the caller brought it up to date."""


class DQNTraining:
    """The state of one training run and its loop body (:meth:`step`)."""

    def __init__(
        self, experiment: Experiment, seed: int, device: str = "cpu", nthread: int | None = None
    ) -> None:
        e = self.experiment = experiment
        self.device = torch.device(device)
        torch.manual_seed(seed)
        sim_seed, act_seed, replay_seed = np.random.SeedSequence(seed).generate_state(3)
        self.sim = BatchedTransport(
            e.num_envs, num_robots=e.num_robots, pallet_mass=e.pallet_mass, action_noise=e.action_noise,
            seed=int(sim_seed), nthread=nthread, max_steps=e.max_steps, control_period=e.control_period,
        )  # fmt: skip
        n_inputs = e.num_robots * e.frames * OBS_DIM
        self.n_actions = joint_action_count(e.num_robots)
        # Algorithm 1, lines 1-3: replay memory, online network, target network = online network.
        settings = UpdateSettings(
            gamma=e.gamma, lr=e.lr, loss=e.loss, double_dqn=e.double_dqn, grad_clip=e.grad_clip
        )
        self.learner = DQNLearner(n_inputs, self.n_actions, e.hidden, settings, device=self.device)
        self.replay = ReplayMemory(e.replay_capacity, n_inputs, device=self.device)
        self.frames = FrameStack(e.num_envs, e.num_robots, e.frames)
        self.stats = EpisodeStats(e.num_envs, e.num_robots)
        self.act_rng = np.random.default_rng(act_seed)
        self.replay_rng = np.random.default_rng(replay_seed)
        self.started = 0  # episodes started so far (the next one's index)
        self.finished = 0  # episodes finished so far
        self.updates = 0  # gradient steps so far
        self.env_episode = np.full(e.num_envs, -1)  # episode index of each env; -1: idle (all M started)
        self.timers = Timers()
        self.update_rows: list[dict] = []  # updates.csv rows not yet written by the caller

    @property
    def done(self) -> bool:
        return self.finished >= self.experiment.episodes

    def _stage(self, episode: int) -> int:
        e = self.experiment
        return schedules.stage(max(episode, 0), e.episodes, e.num_stages, e.curriculum)

    def _epsilon(self, episode: int) -> float:
        e = self.experiment
        return schedules.epsilon(
            max(episode, 0), e.episodes, e.num_stages, e.curriculum, e.epsilon_initial, e.epsilon_final
        )

    @property
    def current_stage(self) -> int:
        """Stage of the most recently started episode."""
        return self._stage(self.started - 1)

    def start_episodes(self, mask: np.ndarray | None = None) -> None:
        """Algorithm 1, lines 5-7: the envs of ``mask`` (all when ``None``) start the next episodes in
        start order, each spawned in the region of its stage."""
        mask = np.ones(self.experiment.num_envs, dtype=bool) if mask is None else mask
        for env in np.flatnonzero(mask):
            if self.started < self.experiment.episodes:
                self.env_episode[env] = self.started
                self.started += 1
            else:
                self.env_episode[env] = -1
        stages = np.array([self._stage(ep) for ep in self.env_episode])
        start = time.perf_counter()
        obs = self.sim.reset(stage=stages, mask=mask)
        self.timers.simulation += time.perf_counter() - start
        self.frames.reset(obs, mask)
        self.stats.reset(mask, *self.sim.poses())

    def act(self, inputs: np.ndarray, epsilon: np.ndarray) -> np.ndarray:
        """Algorithm 1, line 10: epsilon-greedy joint actions ``(E,)`` of Q on the stacked frames."""
        explore = self.act_rng.random(len(inputs)) < epsilon
        random_actions = self.act_rng.integers(0, self.n_actions, len(inputs))
        return np.where(explore, random_actions, greedy(self.learner.online, inputs, self.device))

    def step(self) -> list[dict]:
        """One control step of every active env (lines 10-14), then lines 15-18 for each episode that
        finished; returns the finished episodes' rows of ``episodes.csv``."""
        active = self.env_episode >= 0
        epsilon = np.array([self._epsilon(ep) for ep in self.env_episode])
        s_t = self.frames.joint()
        joint_actions = self.act(s_t, epsilon)

        # Lines 11-12: execute, observe s_{t+1} and r_{t+1}.
        start = time.perf_counter()
        obs, reward, terminated, truncated, info = self.sim.step(
            decode_joint_actions(joint_actions, self.experiment.num_robots), active=active
        )
        self.timers.simulation += time.perf_counter() - start
        self.frames.push(obs)
        s_next = self.frames.joint()
        self.stats.update(reward, info, active)

        # Line 13: store the transitions; a success is terminal, a truncation bootstraps.
        self.replay.add(
            s_t[active], joint_actions[active], reward[active], s_next[active], terminated[active]
        )

        finished = active & (terminated | truncated)
        rows = []
        for env in np.flatnonzero(finished):
            episode = int(self.env_episode[env])
            rows.append(
                {
                    "episode": episode,
                    "stage": self._stage(episode),
                    "epsilon": float(epsilon[env]),
                    "psi": 0.0,
                    **self.stats.record(env, bool(terminated[env])),
                }
            )
            self._learn_after_episode()
        if finished.any():
            self.start_episodes(finished)
        return rows

    def _learn_after_episode(self) -> None:
        """Algorithm 1, lines 15-18: L gradient steps on random mini-batches; every K episodes the target
        network becomes a copy of the online one."""
        e = self.experiment
        self.finished += 1
        if len(self.replay) >= max(e.replay_warmup, 1):
            start = time.perf_counter()
            for _ in range(e.iterations):
                self.learner.update(*self.replay.sample(e.batch_size, self.replay_rng))
                self.updates += 1
                if self.updates % UPDATE_LOG_EVERY == 0:
                    stats = self.learner.pop_stats()
                    row = {"update": self.updates, "episode": self.finished} | {
                        k: stats[k] for k in UPDATE_STATS
                    }
                    self.update_rows.append(row)
            self.timers.updates += time.perf_counter() - start
        if self.finished % e.target_update == 0:
            self.learner.sync_target()

    # --- checkpoints -------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything that fixes the rest of the run (networks, optimizer, replay, RNGs, counters)."""
        return {
            "learner": self.learner.state_dict(),
            "replay": self.replay.state_dict(),
            "sim": self.sim.state_dict(),
            "frames": self.frames.state_dict(),
            "stats": self.stats.state_dict(),
            "act_rng": self.act_rng.bit_generator.state,
            "replay_rng": self.replay_rng.bit_generator.state,
            "counters": {"started": self.started, "finished": self.finished, "updates": self.updates},
            "env_episode": self.env_episode.copy(),
            "timers": dataclasses.asdict(self.timers),
        }

    def load_state_dict(self, state: dict) -> None:
        self.learner.load_state_dict(state["learner"])
        self.replay.load_state_dict(state["replay"])
        self.sim.load_state_dict(state["sim"])
        self.frames.load_state_dict(state["frames"])
        self.stats.load_state_dict(state["stats"])
        self.act_rng.bit_generator.state = state["act_rng"]
        self.replay_rng.bit_generator.state = state["replay_rng"]
        self.started = state["counters"]["started"]
        self.finished = state["counters"]["finished"]
        self.updates = state["counters"]["updates"]
        self.env_episode[...] = state["env_episode"]
        self.timers = Timers(**state["timers"])
