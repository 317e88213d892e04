"""Which scale of the frozen pair P fits the pair's own returns (a residual Q_multi = P + R, R starting at
zero: ``residual_prior``, ``learn.networks.PairPrior``).

On the pair's test episodes (a one-robot run's Q_single on each robot, the heavy pallet, the run's floor:
``evaluate --robots 2 --pallet-mass 0.3``, greedy), the n-step TD error of each kind of P as Q_multi at
the start of training,

    delta_t = sum_{k<n} gamma^k r_{t+k} + gamma^n max_a P(S_{t+n}, a) - P(S_t, a_t),

r being eq. 7's reward, a_t the pair's greedy joint action (argmax P for every kind, so P(S_t, a_t) =
max_a P(S_t, a)) and the target the n-step one of the replay memory (``learn.nstep``, eq. 4 with
``n_step``): a success ends the bootstrap; the last n steps of an episode cut off at T are left out, their
S_{t+n} not being observed. A prior whose mean delta is near zero is near what training makes of it; R
has to learn the rest.

python -m paper_repro prior-scale --run Q_SINGLE_RUN --episodes 200 --out OUT.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from paper_repro import rules
from paper_repro.analysis.anatomy import PAIR_PALLET_MASS
from paper_repro.learn.networks import PRIORS, PairPrior
from paper_repro.run.evaluate import TEST_SEED, evaluate_policy, evaluation_setup


def td_errors(best: np.ndarray, rewards: np.ndarray, success: bool, gamma: float, n: int) -> np.ndarray:
    """delta_t (the module docstring) of every step t of one episode whose n-step target is known:
    ``best[t]`` is max_a P(S_t, a) of the state acted on at step t, ``rewards[t]`` that step's reward,
    ``success`` whether the episode ended at the goal (else it was cut off at T)."""
    length = len(rewards)
    out = []
    for t in range(length if success else length - n):
        steps = min(n, length - t)
        target = sum(gamma**k * rewards[t + k] for k in range(steps))
        if t + n < length:
            target += gamma**n * best[t + n]
        out.append(target - best[t])
    return np.array(out)


def prior_scale(run: str | Path, episodes: int = 200, nthread: int | None = None) -> dict:
    """Each kind of P (``learn.networks.PRIORS``) built on the Q_single of the one-robot ``run``, on the
    pair's ``episodes`` fixed test starts: ``{run, episodes, gamma, n_step, success_rate, priors: {kind:
    {transitions, max_p_mean, td_error_mean, td_error_median, td_error_rms}}}`` (``max_p_mean``: over
    the visited states; the TD errors: :func:`td_errors` of every episode)."""
    setup = evaluation_setup(run, episodes, pallet_mass=PAIR_PALLET_MASS, num_robots=2)
    e, policy = setup.experiment, setup.policy
    if e.num_robots != 1:
        raise ValueError(f"{run}: the prior is built on a one-robot run's Q_single, this run has "
                         f"{e.num_robots} robots")  # fmt: skip
    states, rewards = [], []

    def keep(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        states.append(policy.joint_frames())
        rewards.append(np.where(running, reward, np.nan))

    rows = evaluate_policy(policy, setup.scene, setup.starts, seed=TEST_SEED, nthread=nthread, on_step=keep)
    states_t, rewards_t = torch.from_numpy(np.array(states)), np.array(rewards)  # (T, E, D), (T, E)
    out = {
        "run": str(run), "episodes": episodes, "gamma": e.gamma, "n_step": e.n_step,
        "success_rate": float(np.mean([r["success"] for r in rows])), "priors": {},
    }  # fmt: skip
    for kind in PRIORS:
        prior = PairPrior(policy.nets[0], 2, e.frames, rules.frame_size(e.state), kind)
        with torch.no_grad():
            best = prior(states_t.flatten(0, 1)).max(dim=1).values.view(rewards_t.shape).numpy()
        deltas = np.concatenate(
            [
                td_errors(best[: row["steps"], k], rewards_t[: row["steps"], k], bool(row["success"]),
                          e.gamma, e.n_step)
                for k, row in enumerate(rows)
            ]
        )  # fmt: skip
        out["priors"][kind] = {
            "transitions": int(len(deltas)),
            "max_p_mean": float(best[~np.isnan(rewards_t)].mean()),
            "td_error_mean": float(deltas.mean()),
            "td_error_median": float(np.median(deltas)),
            "td_error_rms": float(np.sqrt(np.mean(deltas**2))),
        }
    return out
