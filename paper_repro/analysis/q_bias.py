"""Whether a trained network's greedy value sits above its own n-step targets on the paths it drives (the
Q-bias probe).

The fixed test starts are played greedily exactly as ``evaluate`` plays them, keeping max_a Q(S_t, a) of
every state the policy acted on (its one joint network's: the joint action's value). Along each episode
the n-step TD error of that value,

    delta_t = sum_{k<n} gamma^k r_{t+k} + gamma^n max_a Q(S_{t+n}, a) - max_a Q(S_t, a),

is ``prior_scale.td_errors``' (eq. 4's target with ``n_step``, as the replay memory builds it: a success
ends the bootstrap, the last n steps of an episode cut off at T are left out). A network whose mean delta
is below zero on its own greedy paths values them above what they return: the max over 6^N joint actions
of an estimate picks its errors upward. Kept apart for the successful and the failed episodes, beside the
mean greedy value over their states and at their first state.

python -m paper_repro q-bias --run RUN --episodes 200 --out RUN/q_bias_noise0.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_repro.analysis.prior_scale import td_errors
from paper_repro.run.evaluate import TEST_SEED, evaluate_policy, evaluation_setup


def summarize_q_bias(
    best: np.ndarray, rewards: np.ndarray, rows: list[dict], gamma: float, n: int
) -> dict[str, dict | None]:
    """``{all, successes, failures}``, each ``{episodes, transitions, td_error_mean, td_error_median,
    max_q_mean, max_q_start_mean}`` (None without an episode): ``best`` (T, E) max_a Q of the state acted
    on at each step of each episode, ``rewards`` (T, E) that step's reward, ``rows`` the episodes'
    ``success`` and ``steps``."""
    groups = {
        "all": list(range(len(rows))),
        "successes": [k for k, row in enumerate(rows) if row["success"]],
        "failures": [k for k, row in enumerate(rows) if not row["success"]],
    }
    out: dict[str, dict | None] = {}
    for name, episodes in groups.items():
        if not episodes:
            out[name] = None
            continue
        paths = [
            (best[: rows[k]["steps"], k], rewards[: rows[k]["steps"], k], bool(rows[k]["success"]))
            for k in episodes
        ]
        deltas = np.concatenate([td_errors(q, r, success, gamma, n) for q, r, success in paths])
        out[name] = {
            "episodes": len(episodes),
            "transitions": int(len(deltas)),
            "td_error_mean": float(deltas.mean()) if len(deltas) else None,
            "td_error_median": float(np.median(deltas)) if len(deltas) else None,
            "max_q_mean": float(np.concatenate([q for q, _, _ in paths]).mean()),
            "max_q_start_mean": float(np.mean([q[0] for q, _, _ in paths])),
        }
    return out


def q_bias(run: str | Path, episodes: int = 200, nthread: int | None = None) -> dict:
    """The Q-bias probe of ``run`` (a run directory or a model file) on its own ``episodes`` fixed test
    starts, greedy: ``{run, experiment, num_robots, episodes, gamma, n_step, success_rate, summary}``,
    ``summary`` :func:`summarize_q_bias`'s."""
    setup = evaluation_setup(run, episodes, epsilon=0.0)
    e, policy = setup.experiment, setup.policy
    if len(policy.nets) != 1:
        raise ValueError(
            f"{run}: the Q-bias probe reads one joint network, this run has {len(policy.nets)} (IQL)"
        )
    best, rewards = [], []

    def on_step(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        best.append(policy.q_values()[:, 0].max(axis=-1))
        rewards.append(np.where(running, reward, np.nan))

    rows = evaluate_policy(policy, setup.scene, setup.starts, TEST_SEED, nthread, on_step)
    return {
        "run": str(run), "experiment": e.name, "num_robots": e.num_robots, "episodes": episodes,
        "gamma": e.gamma, "n_step": e.n_step, "success_rate": float(np.mean([r["success"] for r in rows])),
        "summary": summarize_q_bias(np.array(best), np.array(rewards), rows, e.gamma, e.n_step),
    }  # fmt: skip
