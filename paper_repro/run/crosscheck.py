"""An outside check of our learner: Stable-Baselines3's DQN on the one-robot task with our settings
(``python -m paper_repro crosscheck``), evaluated with our ``evaluate`` on the 200 test starts.

How each setting of an experiment maps onto SB3 (``DQN`` 2.9), and where SB3 cannot say it:

* gamma, lr, batch size, n-step returns (``n_steps``), Huber loss (SB3's ``smooth_l1_loss``), gradient
  clipping (``max_grad_norm``), the 64-64 ReLU network, E envs, 3 frames of eq. 5: one to one.
* replay capacity: SB3 allocates its buffer whole, so it gets M x T transitions (what a run can store at
  most; the capacity of 1e7 is never reached).
* L gradient steps per finished episode: SB3 trains every step of the E envs (``train_freq=1``) and
  :class:`EpisodicDQN` makes that L x the episodes finished at the step (0 when none did).
* the target copy every K episodes: SB3 counts env steps, so its own copy is off and :class:`EpisodicDQN`
  copies after the training of the step at which the finished episodes pass a multiple of K (ours copies
  between the L-step blocks of two episodes that end at the same step: the same count, another order).
* epsilon: SB3 has one exploration rate, from a schedule of training progress; here the schedule is our
  per-stage one (:class:`paper_repro.learn.schedules.Schedule`) of the most recently started episode (ours:
  each env acts with the epsilon of its own episode). SB3 also draws one coin per step for all E envs
  (all explore, or none), ours one per env.
* region growing: each new episode spawns in the stage of its index (:class:`StagedVecEnv`), as ours.
* Double DQN: SB3's DQN bootstraps on the target net's max (no Double DQN); the calibrated default has it.
* the first update: SB3 waits for ``learning_starts`` env steps (set to one batch); ours learns from the
  first finished episode.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import VecEnv

from paper_repro.config import Experiment
from paper_repro.envs.transport import TransportCore
from paper_repro.learn import schedules
from paper_repro.learn.networks import QNetwork
from paper_repro.learn.policy import save_model
from paper_repro.run.evaluate import evaluate_run
from paper_repro.scene.settings import SceneSettings


class StagedVecEnv(VecEnv):
    """SB3's ``VecEnv`` over ``BatchedTransport``: same-step autoreset (SB3's convention: a finished
    env returns the next episode's first observation, its last one in ``info["terminal_observation"]``),
    each new episode spawned in the region-growing stage of its start index; episodes.csv rows on the way."""

    def __init__(self, experiment: Experiment, seed: int) -> None:
        e = self.experiment = experiment
        if e.num_robots != 1:
            raise ValueError(f"crosscheck: one robot only, experiment {e.name} has {e.num_robots}")
        self.core = TransportCore(
            e.num_envs, SceneSettings.of(e), e.frames, "discrete", nthread=1, start_frames=e.start_frames
        )
        self.core.sim.reseed([seed * 1000 + k for k in range(e.num_envs)])
        self.render_mode = None
        super().__init__(e.num_envs, self.core.single_observation_space, self.core.single_action_space)
        self.schedule = schedules.Schedule.of(e)  # the training loop's stage and epsilon of each episode
        self.started, self.finished = 0, 0
        self.env_episode = np.zeros(e.num_envs, dtype=np.int64)
        self.returns, self.rows = np.zeros(e.num_envs), []

    def epsilon(self, progress_remaining: float | None = None) -> float:
        """Our per-stage epsilon of the most recently started episode (SB3's ``exploration_schedule``:
        its argument, the training progress, is not used)."""
        return self.schedule.epsilon(self.started - 1)

    def _start(self, mask: np.ndarray) -> np.ndarray:
        for env in np.flatnonzero(mask):
            self.env_episode[env] = self.started
            self.started += 1
        stages = np.array([self.schedule.stage(ep) for ep in self.env_episode])
        obs = self.core.sim.reset(stage=stages, mask=mask)
        self.core.frames.reset(obs, mask)
        self.returns[mask] = 0.0
        return obs

    def reset(self) -> np.ndarray:
        self._start(np.ones(self.num_envs, dtype=bool))
        return self.core.observation()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        obs, reward, terminated, truncated, info = self.core.sim.step(self.core.actions(self._actions))
        self.core.frames.push(obs)
        self.returns += reward
        done = terminated | truncated
        last = self.core.observation()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for env in np.flatnonzero(done):
            infos[env] = {"terminal_observation": last[env], "TimeLimit.truncated": bool(truncated[env])}
            episode = int(self.env_episode[env])
            self.rows.append(
                {
                    "episode": episode, "stage": self.schedule.stage(episode),
                    "epsilon": self.schedule.epsilon(episode),
                    "reward": float(self.returns[env]), "steps": int(info["steps"][env]),
                    "success": bool(terminated[env]),
                }
            )  # fmt: skip
        self.finished += int(done.sum())
        if done.any():
            self._start(done)
        return self.core.observation(), reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.core.sim.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        return [getattr(self, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


class EpisodicDQN(DQN):
    """SB3's DQN stepping like Algorithm 1: L gradient steps per finished episode, the target copied
    every K finished episodes (module docstring)."""

    def __init__(self, *args: Any, iterations: int, target_episodes: int, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.iterations, self.target_episodes = iterations, target_episodes
        self._trained_episodes = 0

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        env: StagedVecEnv = self.env  # type: ignore[assignment]
        finished = min(env.finished, env.experiment.episodes)  # the episodes beyond M do not train
        if finished <= self._trained_episodes:
            return
        before, self._trained_episodes = self._trained_episodes, finished
        super().train(self.iterations * (finished - before), batch_size)
        if before // self.target_episodes < finished // self.target_episodes:
            polyak_update(self.q_net.parameters(), self.q_net_target.parameters(), 1.0)


class _StopAfterEpisodes(BaseCallback):
    """Ends learning once M episodes have finished and been trained on."""

    def _on_step(self) -> bool:
        model: EpisodicDQN = self.model  # type: ignore[assignment]
        return model._trained_episodes < model.env.experiment.episodes


def to_q_network(model: DQN, experiment: Experiment) -> QNetwork:
    """SB3's online Q-network as ours (the same Linear layers), for ``evaluate``."""
    layers = [m for m in model.q_net.q_net if isinstance(m, torch.nn.Linear)]
    net = QNetwork(layers[0].in_features, layers[-1].out_features, experiment.hidden)
    for ours, theirs in zip(net.layers, layers, strict=True):
        ours.load_state_dict(theirs.state_dict())
    return net


def crosscheck(experiment: Experiment, seed: int, out_dir: str | Path, eval_episodes: int = 200) -> dict:
    """Train SB3's DQN with the experiment's settings, write ``model.pt`` (our format), ``episodes.csv``,
    ``timing.json`` and the evaluation on the test starts; returns the evaluation summary."""
    e, out = experiment, Path(out_dir)
    if e.learner != "dqn" or e.policy_reuse:
        raise ValueError(f"crosscheck: a one-robot DQN experiment, not {e.name}")
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    env = StagedVecEnv(e, seed)
    model = EpisodicDQN(
        "MlpPolicy", env, learning_rate=e.lr, buffer_size=e.episodes * e.max_steps,
        learning_starts=e.batch_size, batch_size=e.batch_size, gamma=e.gamma, train_freq=1,
        gradient_steps=1, n_steps=e.n_step,
        target_update_interval=2**62, max_grad_norm=e.grad_clip or 1e9,
        policy_kwargs={"net_arch": list(e.hidden)}, seed=seed, device="cpu",
        iterations=e.iterations, target_episodes=e.target_update,
    )  # fmt: skip
    model.exploration_schedule = env.epsilon
    start = time.perf_counter()
    model.learn(total_timesteps=2**62, callback=_StopAfterEpisodes())
    wall = time.perf_counter() - start
    pd.DataFrame(env.rows).to_csv(out / "episodes.csv", index=False)
    stored = dataclasses.replace(e, name=f"{e.name}_sb3").to_dict()
    save_model(out / "model.pt", [to_q_network(model, e)], stored, seed)
    summary = evaluate_run(out / "model.pt", episodes=eval_episodes, out=out / "eval_noise0.json")
    timing = {"total": wall, "gradient_steps": int(model._n_updates), "episodes": env.finished}
    (out / "timing.json").write_text(json.dumps(timing, indent=2) + "\n")
    env.close()
    return summary
