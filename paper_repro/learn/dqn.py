"""DQN with the region-growing curriculum (Algorithm 1), policy reuse (Algorithm 2) and IQL, with
episodes collected by E parallel envs.

Accounting follows the paper per finished episode: episodes are numbered in the order they start, and
that number sets the stage, epsilon and psi; every finished episode triggers L gradient steps; the target
network is copied every K finished episodes. With ``num_envs = 1`` this is exactly Algorithm 1 (and 2).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import torch

from paper_repro import rules
from paper_repro.learn import schedules
from paper_repro.learn.episodes import EpisodeStats
from paper_repro.learn.learner import UPDATE_STATS, Learner
from paper_repro.learn.networks import PairPrior, QFunction, QNetwork
from paper_repro.learn.nstep import NStepReturns
from paper_repro.learn.policy import (
    FrameStack,
    encode_joint_actions,
    epsilon_greedy,
    greedy,
    joint_action_count,
)
from paper_repro.learn.replay import ReplayMemory
from paper_repro.learn.settings import TrainingSettings, UpdateSettings
from paper_repro.learn.updates import learner_class
from paper_repro.scene.settings import SceneSettings
from paper_repro.sim import BatchedTransport

UPDATE_LOG_EVERY = 100  # gradient steps per row of updates.csv


@dataclass
class Timers:
    """Wall time of the run in s, over every session of a resumed run. Its fields change only through
    :meth:`timed` and :meth:`update_total`: the loop times the simulator and the updates, its hooks
    (``run.train.RunHooks``) the evaluations and checkpoints."""

    simulation: float = 0.0
    """In the simulator (steps and spawns)."""
    updates: float = 0.0
    """In gradient steps, mini-batch sampling included."""
    evaluation: float = 0.0
    """In the periodic greedy evaluations."""
    checkpoints: float = 0.0
    """Writing checkpoints."""
    total: float = 0.0
    """Everything, up to the last :meth:`update_total`."""

    def __post_init__(self) -> None:
        self._session = (self.total, time.perf_counter())  # the total so far and this session's start

    @contextmanager
    def timed(self, part: str) -> Iterator[None]:
        """Add the time spent in the ``with`` block to ``part`` (simulation, updates, evaluation,
        checkpoints)."""
        if part not in ("simulation", "updates", "evaluation", "checkpoints"):
            raise ValueError(f"part must be simulation, updates, evaluation or checkpoints, got {part!r}")
        start = time.perf_counter()
        try:
            yield
        finally:
            setattr(self, part, getattr(self, part) + time.perf_counter() - start)

    def update_total(self) -> float:
        """Bring ``total`` up to now (the sessions before this one and this one so far) and return it."""
        before, start = self._session
        self.total = before + time.perf_counter() - start
        return self.total


class LoopHooks(Protocol):
    """What :meth:`DQNTraining.run` hands its rows to (``run.train.RunHooks``: the logs, the validation,
    the checkpoints)."""

    def episodes_ended(
        self, training: DQNTraining, episodes: list[dict], updates: list[dict], finished_before: int
    ) -> None:
        """After a control step at which episodes ended: their rows of ``episodes.csv``, the rows of
        ``updates.csv`` their gradient steps made (one per :data:`UPDATE_LOG_EVERY` steps), and the
        number of episodes finished before the step."""


@dataclass
class Learners:
    """The learners of an experiment (:func:`make_learners`)."""

    learners: list[Learner]
    """One over the joint action, or one per robot over its own frames and actions (IQL)."""
    n_inputs: int
    """Each learner's input length: its robots' frames."""
    pair: PairPrior | None
    """A residual Q_multi's prior P or kickstarting's teacher (each replayed row then keeps the robots'
    Q_single values), else ``None``."""


def network_shape(e: TrainingSettings) -> tuple[int, int, int]:
    """(inputs, actions, learners) of the experiment's Q-networks: one over every robot's frames and the
    joint action, or (IQL) one per robot over its own frames and actions."""
    per_learner = 1 if e.learner == "iql" else e.num_robots
    n_inputs = per_learner * e.frames * rules.frame_size(e.state)
    return n_inputs, joint_action_count(per_learner), e.num_robots if e.learner == "iql" else 1


def make_learners(
    e: TrainingSettings, device: torch.device, q_single: tuple[QFunction, int] | None = None
) -> Learners:
    """Algorithm 1 (2), lines 2-3: the learners of ``e`` (online and target networks and the update its
    ``update`` key names, with the terms of its learner keys) from the current torch random state, as
    :class:`DQNTraining` trains them; ``q_single``: the pretrained single-robot network and its frame
    count (policy reuse), which a residual prior or a teacher is built on."""
    n_inputs, n_actions, n_learners = network_shape(e)
    settings = UpdateSettings.from_experiment(e)
    learner = learner_class(e.update, settings, e.dueling)  # hand-written, or autograd (tested equal)
    prior = _pair_prior(e, q_single, e.residual_prior, "residual_prior", device)
    teaching = "sum" if e.kickstart_weight > 0 else "none"
    teacher = _pair_prior(e, q_single, teaching, "kickstart_weight", device)
    options = {"device": device, "dueling": e.dueling, "prior": prior, "teacher": teacher}
    learners = [learner(n_inputs, n_actions, e.hidden, settings, **options) for _ in range(n_learners)]
    return Learners(learners, n_inputs, prior if prior is not None else teacher)


def _pair_prior(
    e: TrainingSettings, q_single: tuple[QFunction, int] | None, kind: str, key: str, device: torch.device
) -> PairPrior | None:
    """``q_single`` on each robot's own frames combined by ``kind`` (``none``: no pair): a residual
    Q_multi's frozen P, or kickstarting's teacher; ``key`` is the experiment key that asks for it."""
    if kind == "none":
        return None
    if q_single is None or e.learner == "iql":
        raise ValueError(f"experiment {e.name}: {key} needs policy reuse and the joint Q_multi (dqn)")
    if e.q_single_init_steps > 0 and key == "residual_prior":
        raise ValueError(f"experiment {e.name}: a residual Q_multi takes no q_single_init_steps")
    if not isinstance(q_single[0], QNetwork):
        raise ValueError(f"experiment {e.name}: {key} needs a plain Q-network as Q_single")
    frame_size = rules.frame_size(e.state)
    single_frame_size = q_single_frame_size(q_single)
    return PairPrior(q_single[0], e.num_robots, e.frames, frame_size, kind, single_frame_size).to(device)


def q_single_frame_size(q_single: tuple[QFunction, int]) -> int:
    """The numbers of each frame a pretrained Q_single reads, the first of each (those of its own state:
    ``rules.reads_prefix``): its inputs over its frame count."""
    net, frames = q_single
    return net.n_inputs // frames


class DQNTraining:
    """The state of one training run and its loop body (:meth:`step`)."""

    def __init__(
        self,
        experiment: TrainingSettings,
        seed: int,
        device: str = "cpu",
        nthread: int | None = None,
        q_single: tuple[QFunction, int] | None = None,
    ) -> None:
        """``q_single``: the pretrained single-robot network and its frame count, for policy reuse."""
        e = self.experiment = experiment
        if e.policy_reuse != (q_single is not None):
            wanted = "needs" if e.policy_reuse else "takes no"
            raise ValueError(f"experiment {e.name} {wanted} pretrained Q_single (policy reuse, --reuse-from)")
        self.device = torch.device(device)
        torch.manual_seed(seed)
        sim_seed, act_seed, replay_seed = np.random.SeedSequence(seed).generate_state(3)
        self.sim = BatchedTransport(e.num_envs, SceneSettings.of(e), seed=int(sim_seed), nthread=nthread)
        # Algorithm 1 (2), lines 1-3: replay memory, online network, target network = online network;
        # one of each over the joint action, or one per robot over its own (IQL).
        self.independent = e.learner == "iql"
        made = make_learners(e, self.device, q_single)
        self.learners = made.learners
        self._acting = [learner.policy_network() for learner in self.learners]
        # a residual Q_multi or kickstarting: each row keeps Q_single(s_k, .) of both robots for s and s'
        self.pair = made.pair
        values = 0 if self.pair is None else self.pair.robot_values_size
        self.replays = [
            ReplayMemory(e.replay_capacity, made.n_inputs, device=self.device, robot_values_dim=values)
            for _ in self.learners
        ]
        # n-step returns (beyond the paper): each memory receives its transitions through a window of n
        self.n_step_returns = (
            [NStepReturns(e.num_envs, e.n_step, e.gamma) for _ in self.learners] if e.n_step > 1 else None
        )
        # Algorithm 2, line 4: the pretrained Q_single, acting on each robot's own latest frames.
        self.q_single = None if q_single is None else q_single[0].to(self.device).eval()
        self.q_single_frames = 0 if q_single is None else q_single[1]
        self.q_single_frame_size = 0 if q_single is None else q_single_frame_size(q_single)
        if e.q_single_init_steps > 0 and (q_single is None or self.independent):
            raise ValueError(
                f"experiment {e.name}: q_single_init_steps needs policy reuse and the joint Q_multi (dqn)"
            )
        if self.q_single_frames > e.frames:
            raise ValueError(
                f"Q_single reads {self.q_single_frames} frames, more than the run keeps ({e.frames})"
            )
        self.frames = FrameStack(e.num_envs, e.num_robots, e.frames, e.state, e.start_frames)
        self.stats = EpisodeStats(e.num_envs, e.num_robots)
        self.act_rng = np.random.default_rng(act_seed)
        self.replay_rng = np.random.default_rng(replay_seed)
        self.started = 0  # episodes started so far (the next one's index)
        self.finished = 0  # episodes finished so far
        self.updates = 0  # gradient iterations so far (each steps every learner once)
        self.env_episode = np.full(e.num_envs, -1)  # episode index of each env; -1: idle (all M started)
        self.env_single = np.zeros(e.num_envs, dtype=bool)  # reuse_choice episode: Q_single drives the env
        self.schedule = schedules.Schedule.of(e)  # stage, epsilon and psi of each episode
        self.timers = Timers()

    @property
    def acting_networks(self) -> list[QFunction]:
        """The networks that act: one joint Q-network (a residual one: P + R), or one per robot (IQL); with
        discrete BCQ each restricted to the actions its behaviour-cloning net supports."""
        return self._acting

    @property
    def done(self) -> bool:
        return self.finished >= self.experiment.episodes

    def _psi(self, episode: int) -> float:
        return self.schedule.psi(episode) if self.q_single is not None else 0.0

    @property
    def current_stage(self) -> int:
        """Stage of the most recently started episode."""
        return self.schedule.stage(self.started - 1)

    def start_episodes(self, mask: np.ndarray | None = None) -> None:
        """Algorithm 1 lines 5-7 (Algorithm 2: 6-9): the envs of ``mask`` (all when ``None``) start the
        next episodes in start order, each spawned in the region of its stage."""
        mask = np.ones(self.experiment.num_envs, dtype=bool) if mask is None else mask
        for env in np.flatnonzero(mask):
            if self.started < self.experiment.episodes:
                self.env_episode[env] = self.started
                self.started += 1
            else:
                self.env_episode[env] = -1
        if self.q_single is not None and self.experiment.reuse_choice == "episode":
            psi = np.array([self._psi(ep) for ep in self.env_episode])
            self.env_single = np.where(mask, self.act_rng.random(len(mask)) < psi, self.env_single)
        stages = np.array([self.schedule.stage(ep) for ep in self.env_episode])
        with self.timers.timed("simulation"):
            obs = self.sim.reset(stage=stages, mask=mask)
        self.frames.reset(obs, mask)
        self.stats.reset(mask, *self.sim.poses())

    def act(self, epsilon: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actions ``(E, R)``: epsilon-greedy by the learners (Algorithm 1 line 10, Algorithm 2 lines
        17-18); with probability psi both robots act greedily by Q_single instead (lines 12-14), the coin
        drawn at this step or at the start of the episode (``reuse_choice``); or (``jump_start``) Q_single
        acts in the first round(psi T) steps of the episode. Also ``(E,)``: whether Q_single chose every
        robot's action (a demonstration)."""
        actions = epsilon_greedy(self.acting_networks, self.frames, epsilon, self.act_rng, self.device)
        if self.q_single is None:
            return actions, np.zeros(len(actions), dtype=bool)
        if self.experiment.reuse_choice == "episode":
            use_single = self.env_single
        elif self.experiment.reuse_choice == "jump_start":
            use_single = self.stats.steps < np.round(psi * self.experiment.max_steps)
        else:
            use_single = self.act_rng.random(len(actions)) < psi
        own = self.frames.history[:, :, -self.q_single_frames :, : self.q_single_frame_size]
        own = own.reshape(actions.size, -1)
        single = greedy(self.q_single, own, self.device).reshape(actions.shape)
        demonstration = use_single.copy()
        if self.experiment.reuse_epsilon > 0:  # off by default: the random stream of Algorithm 2 as printed
            explore = self.act_rng.random(single.shape) < self.experiment.reuse_epsilon
            single = np.where(explore, self.act_rng.integers(0, rules.NUM_ACTIONS, single.shape), single)
            demonstration &= ~explore.any(axis=1)
        return np.where(use_single[:, None], single, actions), demonstration

    def _inputs(self) -> list[np.ndarray]:
        """Each learner's input: the joint frame stack, or each robot's own (IQL)."""
        if self.independent:
            own = self.frames.per_robot()
            return [own[:, k] for k in range(len(self.learners))]
        return [self.frames.joint()]

    def run(self, hooks: LoopHooks | None = None) -> None:
        """Algorithm 1 (with policy reuse: Algorithm 2) until all M episodes have finished. The E envs
        step together, each through its own episode; an ended episode makes room for the next one.
        ``hooks`` receive the rows of every step at which episodes ended (:class:`LoopHooks`)."""
        if self.started == 0:
            self.start_episodes()  # lines 5-8 (Algorithm 2: 6-10) of the first E episodes
        while not self.done:  # line 4 (5): for episode = 1 to M
            self.step(hooks)

    def step(self, hooks: LoopHooks | None = None) -> list[dict]:
        """One control step t of every env (Algorithm 1 lines 10-14, Algorithm 2 lines 12-24), then lines
        15-18 (25-28) for every episode that ended and lines 5-8 (6-10) of the episodes that follow;
        returns the ended episodes' rows of ``episodes.csv`` (also handed to ``hooks`` with the rows of
        ``updates.csv``)."""
        finished_before = self.finished
        active = self.env_episode >= 0
        epsilon = np.array([self.schedule.epsilon(ep) for ep in self.env_episode])  # line 8 (10)
        psi = np.array([self._psi(ep) for ep in self.env_episode])  # Algorithm 2: from 1 to 0 over M
        s_t = self._inputs()
        actions, demonstration = self.act(epsilon, psi)  # line 10 (12-14, 18)
        with self.timers.timed("simulation"):
            obs, reward, terminated, truncated, info = self.sim.step(actions, active=active)  # lines 11-12
        self.frames.push(obs)  # line 14 (21, 23-24): s_t <- s_{t+1}, in the frame stack of Fig. 3
        self.stats.update(reward, info, active)
        self._store(s_t, actions, reward, terminated, truncated, active, demonstration)  # line 13 (22)
        ended = np.flatnonzero(active & (terminated | truncated))  # line 9 (11): a success, or t = T
        rows = [self._episode_row(env, epsilon[env], psi[env], terminated[env]) for env in ended]
        updates = [row for _ in ended for row in self._learn_after_episode()]  # lines 15-18 (25-28)
        if len(ended):
            self.start_episodes(np.isin(np.arange(len(active)), ended))  # the next episodes' lines 5-8
            if hooks is not None:
                hooks.episodes_ended(self, rows, updates, finished_before)
        return rows

    def _store(
        self, s_t: list[np.ndarray], actions: np.ndarray, reward: np.ndarray, terminated: np.ndarray,
        truncated: np.ndarray, active: np.ndarray, demonstration: np.ndarray,
    ) -> None:  # fmt: skip
        """Line 13 (22): the transitions of the active envs into each learner's memory (a success is
        terminal, a truncation bootstraps), each with the action its learner takes (the joint action
        a1 * 6 + a2, or the robot's own for IQL) and whether Q_single chose it; through the n-step
        windows when n > 1; with the robots' Q_single values of s and s' when the memory keeps them."""
        s_next = self._inputs()
        stored = (
            [actions[:, k] for k in range(len(self.learners))]
            if self.independent
            else [encode_joint_actions(actions)]
        )
        for k, (replay, s, a, s1) in enumerate(zip(self.replays, s_t, stored, s_next, strict=True)):
            if self.n_step_returns is None:
                rows = tuple(x[active] for x in (s, a, reward, s1, terminated, demonstration))
            else:
                windows = self.n_step_returns[k]
                rows = windows.push(s, a, reward, s1, terminated, truncated, active, demonstration)
            replay.add(*rows, *self._robot_values(rows[0], rows[3]))

    def _robot_values(self, s: np.ndarray, s_next: np.ndarray) -> tuple[np.ndarray, ...]:
        """Q_single(s_k, .) of every robot for the rows' s and s' (``PairPrior.robot_values``), or nothing
        when the memory does not keep them."""
        if self.pair is None:
            return ()
        both = torch.from_numpy(np.concatenate([s, s_next])).to(self.device)
        values = self.pair.robot_values(both).cpu().numpy()
        return values[: len(s)], values[len(s) :]

    def _episode_row(self, env: int, epsilon: float, psi: float, success: bool) -> dict:
        """The row of ``episodes.csv`` of the episode that just ended in ``env``."""
        episode = int(self.env_episode[env])
        return {
            "episode": episode,
            "stage": self.schedule.stage(episode),
            "epsilon": float(epsilon),
            "psi": float(psi),
            **self.stats.record(env, bool(success)),
        }

    def _learn_after_episode(self) -> list[dict]:
        """Algorithm 1 lines 15-18 (Algorithm 2: 25-28): L gradient steps on random mini-batches (line 16:
        sample, line 17: the step of eq. 4; every learner for IQL); every K episodes the target networks
        become copies of the online ones (line 18). Kickstarting's term is weighted by the psi of the
        episodes finished so far. Returns the rows of ``updates.csv`` of these steps."""
        e = self.experiment
        self.finished += 1
        rows = []
        if len(self.replays[0]) >= max(e.replay_warmup, 1):
            with self.timers.timed("updates"):
                if self.updates == 0 and e.q_single_init_steps > 0:
                    self._init_from_q_single()
                for learner in self.learners:
                    learner.kickstart_scale = self.schedule.psi(self.finished - 1)
                for _ in range(e.iterations):
                    for learner, replay in zip(self.learners, self.replays, strict=True):
                        learner.update(*replay.sample(e.batch_size, self.replay_rng))
                    self.updates += 1
                    if self.updates % UPDATE_LOG_EVERY == 0:
                        stats = [learner.pop_stats() for learner in self.learners]
                        means = {k: float(np.mean([s[k] for s in stats])) for k in UPDATE_STATS}
                        rows.append({"update": self.updates, "episode": self.finished} | means)
        if self.finished % e.target_update == 0:
            for learner in self.learners:
                learner.sync_target()
        return rows

    def _init_from_q_single(self) -> None:
        """Before the first update (beyond the paper): Q_multi(S, a1 * 6 + a2) is fitted to Q_single(s1, a1)
        + Q_single(s2, a2) on every state stored so far, each robot's s_k its own latest frames."""
        e = self.experiment
        (learner,), (replay,) = self.learners, self.replays
        obs = torch.from_numpy(replay.contents()[0]).to(self.device)
        own = obs.view(len(obs), e.num_robots, e.frames, self.frames.frame_size)[
            :, :, -self.q_single_frames :, : self.q_single_frame_size
        ]
        with torch.no_grad():
            q1, q2 = self.q_single(own[:, 0].flatten(1)), self.q_single(own[:, 1].flatten(1))
        q_targets = (q1[:, :, None] + q2[:, None, :]).flatten(1)  # column a1 * 6 + a2 (encode_joint_actions)
        learner.regress(obs, q_targets, e.q_single_init_steps, e.batch_size, self.replay_rng)

    # --- checkpoints -------------------------------------------------------------------------------
    def state_dict(self, replay_dir: Path) -> dict:
        """Everything that fixes the rest of the run (networks, optimizer, replay, RNGs, counters); the
        replay memories write their changed chunks to ``replay_dir`` and appear as manifests."""
        return {
            "learners": [learner.state_dict() for learner in self.learners],
            "replays": [replay.save(replay_dir, f"replay{k}") for k, replay in enumerate(self.replays)],
            "sim": self.sim.state_dict(),
            "frames": self.frames.state_dict(),
            "stats": self.stats.state_dict(),
            "act_rng": self.act_rng.bit_generator.state,
            "replay_rng": self.replay_rng.bit_generator.state,
            "counters": {"started": self.started, "finished": self.finished, "updates": self.updates},
            "env_episode": self.env_episode.copy(),
            "env_single": self.env_single.copy(),
            "n_step_returns": [w.state_dict() for w in self.n_step_returns or []],
            "timers": dataclasses.asdict(self.timers),
        }

    def load_state_dict(self, state: dict, replay_dir: Path) -> None:
        """Restore what :meth:`state_dict` returned (the replay chunks from ``replay_dir``)."""
        for learner, learner_state in zip(self.learners, state["learners"], strict=True):
            learner.load_state_dict(learner_state)
        for replay, manifest in zip(self.replays, state["replays"], strict=True):
            replay.load(replay_dir, manifest)
        self.sim.load_state_dict(state["sim"])
        self.frames.load_state_dict(state["frames"])
        self.stats.load_state_dict(state["stats"])
        self.act_rng.bit_generator.state = state["act_rng"]
        self.replay_rng.bit_generator.state = state["replay_rng"]
        self.started = state["counters"]["started"]
        self.finished = state["counters"]["finished"]
        self.updates = state["counters"]["updates"]
        self.env_episode[...] = state["env_episode"]
        self.env_single[...] = state["env_single"]
        for windows, windows_state in zip(self.n_step_returns or [], state["n_step_returns"], strict=True):
            windows.load_state_dict(windows_state)
        self.timers = Timers(**state["timers"])
