"""Evaluation on fixed starts (Tables 3-5): every method and training seed faces the same episodes."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from paper_repro import rules
from paper_repro.config import Experiment
from paper_repro.learn.episodes import EPISODE_FIELDS, run_episodes
from paper_repro.learn.networks import action_gaps
from paper_repro.learn.policy import QPolicy, load_model
from paper_repro.scene.settings import SceneSettings
from paper_repro.sim import BatchedTransport

TEST_SEED = 2022  # the fixed 200 test starts of Tables 3-5 (the paper's year)
VALIDATION_SEED = 7  # starts of the periodic evaluations during training: never the test starts
SMALL_GAP = 0.01  # an action gap below this counts as vanished (q_statistics)
SUMMARY_KEYS = (
    "success_rate",
    "successes",
    "episodes",
    "mean_steps_success",
    "mean_steps_all",
    "mean_pallet_distance",
    "mean_robot_distance",
)


def fixed_starts(
    num_robots: int, episodes: int, stage: int, num_stages: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """The same ``episodes`` starts for every caller with the same arguments."""
    return rules.sample_spawn(np.random.default_rng(seed), episodes, num_robots, stage, num_stages)


def play_episodes(
    policy: QPolicy,
    sim: BatchedTransport,
    starts: tuple[np.ndarray, np.ndarray],
    noise: float = 0.0,
    seed: int = TEST_SEED,
    on_step: Callable[[np.ndarray, dict, np.ndarray], None] | None = None,
) -> list[dict]:
    """One episode from each start on an open simulator, exactly as on a fresh one of eq. 8 noise
    ``noise`` and random streams ``seed``: its streams are re-seeded, its noise set, and the starts replace
    every env's state (``on_step``: see ``run_episodes``). ``policy`` must be fresh too (its own stream)."""
    sim.reseed(seed)
    sim.set_action_noise(noise)
    return run_episodes(policy, sim, *starts, reset_policy=policy.reset, on_step=on_step)


def evaluate_policy(
    policy: QPolicy,
    settings: SceneSettings,
    starts: tuple[np.ndarray, np.ndarray],
    seed: int = TEST_SEED,
    nthread: int | None = None,
    on_step: Callable[[np.ndarray, dict, np.ndarray], None] | None = None,
) -> list[dict]:
    """One episode from each start in the scene of ``settings`` (pallet, drive, noise, episode length;
    ``on_step``: see ``run_episodes``)."""
    with BatchedTransport(len(starts[1]), settings, seed=seed, nthread=nthread) as sim:
        return play_episodes(policy, sim, starts, settings.action_noise, seed, on_step)


def summarize(rows: list[dict]) -> dict:
    """Table 3's rows: success rate, mean steps (successful and all episodes), mean distances travelled."""
    success = np.array([r["success"] for r in rows], dtype=bool)
    steps = np.array([r["steps"] for r in rows], dtype=float)
    return {
        "success_rate": float(success.mean()),
        "successes": int(success.sum()),
        "episodes": len(rows),
        "mean_steps_success": float(steps[success].mean()) if success.any() else None,
        "mean_steps_all": float(steps.mean()),
        "mean_pallet_distance": float(np.mean([r["pallet_distance"] for r in rows])),
        "mean_robot_distance": float(np.mean([r["robot_distance"] for r in rows])),
    }


def q_statistics(q: np.ndarray) -> dict:
    """What separates the actions in the states a policy visited (``q``: their Q(s, .), ``(N, actions)``):
    the mean of the best value, the median action gap (best minus second best), the median of best minus
    the mean over actions, and the fraction of states whose gap is below :data:`SMALL_GAP`. Actions at
    -inf (discrete BCQ's unsupported ones) are left out of the mean; a state with one supported action
    has an infinite gap."""
    q = np.asarray(q, dtype=np.float64)
    best = q.max(axis=1)
    gaps = action_gaps(torch.as_tensor(q)).numpy()
    supported_mean = np.nanmean(np.where(np.isfinite(q), q, np.nan), axis=1)
    return {
        "q_best_mean": float(best.mean()),
        "action_gap_median": float(np.median(gaps)),
        "best_minus_mean_median": float(np.median(best - supported_mean)),
        "small_gap_fraction": float(np.mean(gaps < SMALL_GAP)),
        "visited_states": len(q),
    }


@dataclass(frozen=True)
class EvaluationSetup:
    """What an evaluation of a stored network needs (``evaluate_run`` and the recordings share it)."""

    experiment: Experiment
    """The experiment the network was trained in (``model.pt``)."""
    scene: SceneSettings
    """The scene it is evaluated in: the experiment's, with the pallet and robot count asked for."""
    seed: int
    """The training seed."""
    policy: QPolicy
    """The network's policy at the evaluation epsilon."""
    starts: tuple[np.ndarray, np.ndarray]
    """The fixed whole-arena test starts (robots, pallet)."""


def evaluation_setup(
    run: str | Path,
    episodes: int,
    epsilon: float | None = None,
    pallet_mass: float | None = None,
    num_robots: int | None = None,
    floor_friction: str | None = None,
) -> EvaluationSetup:
    """The evaluation of a run (its ``model.pt`` or directory): its policy with the evaluation epsilon (the
    experiment's unless given) and the ``episodes`` fixed whole-arena test starts.

    ``pallet_mass`` replaces the experiment's pallet (e.g. 0.3: can one robot move the heavy pallet?),
    ``floor_friction`` its floor friction (``scene.pallet.FLOOR_FRICTIONS``).
    ``num_robots`` 2-4 for a one-robot run puts its Q_single on each of those robots, each acting on its own
    frames (eq. 5, or the run's ``state``: its own previous action, its own walls; the zero-shot reuse a
    trained Q_multi has to beat); a two-robot run needs its own 2."""
    if isinstance(episodes, bool) or not isinstance(episodes, int | np.integer) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    nets, stored = load_model(run)
    experiment = Experiment.from_dict(stored["experiment"])
    eps = experiment.eval_epsilon if epsilon is None else epsilon
    rules.check_non_negative("epsilon", eps)
    scene = SceneSettings.of(experiment)
    if pallet_mass is not None:
        scene = scene.replace(pallet_mass=pallet_mass)
    if floor_friction is not None:
        scene = scene.replace(floor_friction=floor_friction)
    if num_robots is not None and num_robots != experiment.num_robots:
        scene = scene.replace(num_robots=num_robots)
        if experiment.num_robots != 1:
            raise ValueError(
                f"num_robots={num_robots}: {run} is a {experiment.num_robots}-robot run; only a one-robot "
                "run's Q_single can drive each of several robots"
            )
        nets = nets * num_robots  # one network per robot, each on its own frames (as IQL acts)
    policy = QPolicy(
        nets, scene.num_robots, experiment.frames, epsilon=eps, seed=TEST_SEED,
        state=experiment.state, start_frames=experiment.start_frames,
    )  # fmt: skip
    starts = fixed_starts(
        scene.num_robots, int(episodes), experiment.num_stages, experiment.num_stages, TEST_SEED
    )
    return EvaluationSetup(experiment, scene, stored["seed"], policy, starts)


def evaluate_run(
    run: str | Path, episodes: int = 200, noise: float = 0.0, out: str | Path | None = None,
    epsilon: float | None = None, nthread: int | None = None, pallet_mass: float | None = None,
    num_robots: int | None = None, name: str | None = None, floor_friction: str | None = None,
) -> dict:  # fmt: skip
    """``python -m paper_repro evaluate``: the run's greedy policy on the fixed whole-arena test starts;
    writes ``out`` (JSON summary) and a per-episode CSV beside it. ``pallet_mass``, ``num_robots`` and
    ``floor_friction``: see
    :func:`evaluation_setup`; ``name``: what the tables call this evaluation (default: the experiment)."""
    return evaluate_conditions(
        run, [(noise, epsilon)], episodes, [out], nthread=nthread, pallet_mass=pallet_mass,
        num_robots=num_robots, name=name, floor_friction=floor_friction,
    )[0]  # fmt: skip


def evaluate_conditions(
    run: str | Path, conditions: Sequence[tuple[float, float | None]], episodes: int = 200,
    outs: Sequence[str | Path | None] | None = None, nthread: int | None = None,
    pallet_mass: float | None = None, num_robots: int | None = None, name: str | None = None,
    floor_friction: str | None = None,
) -> list[dict]:  # fmt: skip
    """:func:`evaluate_run` of one run under several ``(noise, epsilon)`` conditions (``epsilon`` None:
    the experiment's eval_epsilon) from one simulator build; returns the summaries in order and writes
    each to its entry of ``outs`` (with the per-episode CSV beside it; None: not written). Each condition
    is played as if alone: the simulator re-seeded with the test seed and set to its noise, a fresh policy
    with its epsilon and the test seed, the same fixed starts, so every file equals what ``evaluate_run``
    with that noise and epsilon writes. Every condition is checked before the first episode."""
    conditions = [(noise, epsilon) for noise, epsilon in conditions]
    outs = [None] * len(conditions) if outs is None else list(outs)
    if not conditions:
        raise ValueError("conditions: give at least one (noise, epsilon)")
    if len(outs) != len(conditions):
        raise ValueError(f"outs: {len(outs)} paths for {len(conditions)} conditions (one each, or None)")
    written = [Path(out).resolve() for out in outs if out is not None]
    if len(set(written)) != len(written):
        raise ValueError(f"outs: a path is given twice: {[str(out) for out in outs]}")
    for noise, _ in conditions:
        rules.check_non_negative("noise", noise)
    setups = [
        evaluation_setup(run, episodes, epsilon, pallet_mass, num_robots, floor_friction)
        for _, epsilon in conditions
    ]
    summaries = []
    with BatchedTransport(len(setups[0].starts[1]), setups[0].scene, seed=TEST_SEED, nthread=nthread) as sim:
        for (noise, _), setup, out in zip(conditions, setups, outs, strict=True):
            summaries.append(_evaluate_condition(sim, noise, setup, out, name))
    return summaries


def _evaluate_condition(
    sim: BatchedTransport, noise: float, setup: EvaluationSetup, out: str | Path | None, name: str | None
) -> dict:
    """One condition of :func:`evaluate_conditions`: its episodes, summary and files."""
    policy = setup.policy
    visited: list[np.ndarray] = []  # Q(s, .) of every state an action was taken in

    def keep_q(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        q = policy.q_values()
        visited.append(q[running].reshape(-1, q.shape[-1]))

    rows = play_episodes(policy, sim, setup.starts, noise=noise, seed=TEST_SEED, on_step=keep_q)
    summary = {
        **summarize(rows),
        "q_statistics": q_statistics(np.concatenate(visited)),
        "evaluation": setup.experiment.name if name is None else name,
        "experiment": setup.experiment.name,
        "seed": setup.seed,
        "noise": noise,
        "epsilon": policy.epsilon,
        "pallet_mass": setup.scene.pallet_mass,
        "num_robots": setup.scene.num_robots,
        "floor_friction": setup.scene.floor_friction,
        "test_seed": TEST_SEED,
    }
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        with out.with_suffix(".csv").open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=["episode", *EPISODE_FIELDS])
            writer.writeheader()
            writer.writerows({"episode": i, **row} for i, row in enumerate(rows))
        out.write_text(json.dumps(summary, indent=2) + "\n")
    return summary
