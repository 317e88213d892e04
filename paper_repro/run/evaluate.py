"""Evaluation on fixed starts (Tables 3-5): every method and training seed faces the same episodes."""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from paper_repro import rules
from paper_repro.config import Experiment
from paper_repro.learn.episodes import EPISODE_FIELDS, run_episodes
from paper_repro.learn.policy import QPolicy, load_model
from paper_repro.learn.qnet import action_gaps
from paper_repro.scene.pallet import pallet_physics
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


def evaluation_sim(
    experiment: Experiment,
    num_envs: int,
    noise: float = 0.0,
    seed: int = TEST_SEED,
    nthread: int | None = None,
) -> BatchedTransport:
    """The simulator of an evaluation: ``num_envs`` envs with the experiment's pallet, drive and episode
    length, eq. 8 noise ``noise`` and the random streams of ``seed``."""
    e = experiment
    return BatchedTransport(
        num_envs, num_robots=e.num_robots, pallet_mass=e.pallet_mass, action_noise=noise, seed=seed,
        nthread=nthread, max_steps=e.max_steps, control_period=e.control_period, wall_penalty=e.wall_penalty,
    )  # fmt: skip


def set_action_noise(sim: BatchedTransport, noise: float) -> None:
    """Eq. 8 sigma of the steps ``sim`` takes from now on (``BatchedTransport.controls`` reads
    ``action_noise``), as if it had been built with ``action_noise=noise``."""
    sim.action_noise = noise


def play_episodes(
    policy: QPolicy,
    sim: BatchedTransport,
    starts: tuple[np.ndarray, np.ndarray],
    noise: float = 0.0,
    seed: int = TEST_SEED,
    on_step: Callable[[np.ndarray, dict, np.ndarray], None] | None = None,
) -> list[dict]:
    """One episode from each start on an open evaluation simulator, exactly as on a fresh one built with
    ``noise`` and ``seed``: its random streams are re-seeded, its noise set, and the starts replace every
    env's state (``on_step``: see ``run_episodes``). ``policy`` must be fresh too (its own stream)."""
    sim.reseed(seed)
    set_action_noise(sim, noise)
    return run_episodes(policy, sim, *starts, reset_policy=policy.reset, on_step=on_step)


def evaluate_policy(
    policy: QPolicy,
    experiment: Experiment,
    starts: tuple[np.ndarray, np.ndarray],
    noise: float = 0.0,
    seed: int = TEST_SEED,
    nthread: int | None = None,
    on_step: Callable[[np.ndarray, dict, np.ndarray], None] | None = None,
) -> list[dict]:
    """One episode from each start with the experiment's pallet, drive and episode length
    (``on_step``: see ``run_episodes``)."""
    with evaluation_sim(experiment, len(starts[1]), noise, seed, nthread) as sim:
        return play_episodes(policy, sim, starts, noise, seed, on_step)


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


def evaluation_setup(
    run: str | Path,
    episodes: int,
    epsilon: float | None = None,
    pallet_mass: float | None = None,
    num_robots: int | None = None,
) -> tuple[Experiment, dict, QPolicy, tuple[np.ndarray, np.ndarray]]:
    """What an evaluation of a run needs (``evaluate_run`` and the recordings share it): its experiment,
    the stored ``model.pt`` contents, its policy with the evaluation epsilon (the experiment's unless
    given) and the ``episodes`` fixed whole-arena test starts.

    ``pallet_mass`` replaces the experiment's pallet (e.g. 0.3: can one robot move the heavy pallet?).
    ``num_robots=2`` for a one-robot run puts its Q_single on each of two robots, each acting on its own
    eq. 5 frames (the zero-shot reuse a trained Q_multi has to beat); a two-robot run needs its own 2."""
    if isinstance(episodes, bool) or not isinstance(episodes, int | np.integer) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    nets, stored = load_model(run)
    experiment = Experiment.from_dict(stored["experiment"])
    eps = experiment.eval_epsilon if epsilon is None else epsilon
    rules.check_non_negative("epsilon", eps)
    if pallet_mass is not None:
        pallet_physics(pallet_mass)  # one of the paper's two pallets, or an error naming pallet_mass
        experiment = dataclasses.replace(experiment, pallet_mass=float(pallet_mass))
    if num_robots is not None and num_robots != experiment.num_robots:
        rules.check_num_robots(num_robots)
        if experiment.num_robots != 1:
            raise ValueError(
                f"num_robots={num_robots}: {run} is a {experiment.num_robots}-robot run; only a one-robot "
                "run's Q_single can drive each of several robots"
            )
        nets = nets * num_robots  # one network per robot, each on its own frames (as IQL acts)
        experiment = dataclasses.replace(experiment, num_robots=int(num_robots))
    policy = QPolicy(nets, experiment.num_robots, experiment.frames, epsilon=eps, seed=TEST_SEED)
    e = experiment
    return (
        experiment,
        stored,
        policy,
        fixed_starts(e.num_robots, int(episodes), e.num_stages, e.num_stages, TEST_SEED),
    )


def evaluate_run(
    run: str | Path, episodes: int = 200, noise: float = 0.0, out: str | Path | None = None,
    epsilon: float | None = None, nthread: int | None = None, pallet_mass: float | None = None,
    num_robots: int | None = None, name: str | None = None,
) -> dict:  # fmt: skip
    """``python -m paper_repro evaluate``: the run's greedy policy on the fixed whole-arena test starts;
    writes ``out`` (JSON summary) and a per-episode CSV beside it. ``pallet_mass`` and ``num_robots``: see
    :func:`evaluation_setup`; ``name``: what the tables call this evaluation (default: the experiment)."""
    return evaluate_conditions(
        run, [(noise, epsilon)], episodes, [out], nthread=nthread, pallet_mass=pallet_mass,
        num_robots=num_robots, name=name,
    )[0]  # fmt: skip


def evaluate_conditions(
    run: str | Path, conditions: Sequence[tuple[float, float | None]], episodes: int = 200,
    outs: Sequence[str | Path | None] | None = None, nthread: int | None = None,
    pallet_mass: float | None = None, num_robots: int | None = None, name: str | None = None,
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
    setups = [evaluation_setup(run, episodes, epsilon, pallet_mass, num_robots) for _, epsilon in conditions]
    experiment, _, _, starts = setups[0]
    summaries = []
    with evaluation_sim(experiment, len(starts[1]), conditions[0][0], TEST_SEED, nthread) as sim:
        for (noise, _), setup, out in zip(conditions, setups, outs, strict=True):
            summaries.append(_evaluate_condition(sim, noise, *setup, out, name))
    return summaries


def _evaluate_condition(
    sim: BatchedTransport, noise: float, experiment: Experiment, stored: dict, policy: QPolicy,
    starts: tuple[np.ndarray, np.ndarray], out: str | Path | None, name: str | None,
) -> dict:  # fmt: skip
    """One condition of :func:`evaluate_conditions`: its episodes, summary and files."""
    visited: list[np.ndarray] = []  # Q(s, .) of every state an action was taken in

    def keep_q(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        q = policy.q_values()
        visited.append(q[running].reshape(-1, q.shape[-1]))

    rows = play_episodes(policy, sim, starts, noise=noise, seed=TEST_SEED, on_step=keep_q)
    summary = {
        **summarize(rows),
        "q_statistics": q_statistics(np.concatenate(visited)),
        "evaluation": experiment.name if name is None else name,
        "experiment": experiment.name,
        "seed": stored["seed"],
        "noise": noise,
        "epsilon": policy.epsilon,
        "pallet_mass": experiment.pallet_mass,
        "num_robots": experiment.num_robots,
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
