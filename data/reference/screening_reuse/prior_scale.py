"""Which scale of the frozen pair P fits the pair's own returns: on the pair's test episodes (Q_single on
each robot, heavy pallet, the run's floor), the n-step TD error of each prior as Q_multi at the start of
training, delta_t = sum_{k<n} gamma^k r_{t+k} + gamma^n max_a P(S_{t+n}, a) - P(S_t, a_t), a_t being the
pair's greedy joint action (argmax P for every kind; a success ends the bootstrap; the last n steps of an
episode cut off at T are left out, their S_{t+n} not being observed). A prior whose mean delta is near
zero is near what training makes of it; R has to learn the rest.

    PYTHONPATH=. python data/reference/screening_reuse/prior_scale.py Q_SINGLE_RUN OUT.json [--episodes N]
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from paper_repro.learn.networks import PRIORS, PairPrior
from paper_repro.learn.policy import load_model
from paper_repro.run.evaluate import TEST_SEED, evaluate_policy, evaluation_setup


def td_errors(best: np.ndarray, rewards: np.ndarray, success: np.ndarray, gamma: float, n: int) -> np.ndarray:
    """delta_t of every step of one episode whose n-step target is known (module docstring); ``best``: max P
    of each visited state."""
    length = len(rewards)
    out = []
    for t in range(length if success else length - n):
        steps = min(n, length - t)
        target = sum(gamma**k * rewards[t + k] for k in range(steps))
        if t + n < length:
            target += gamma**n * best[t + n]
        out.append(target - best[t])
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", help="a one-robot run (its model.pt is Q_single)")
    parser.add_argument("out", help="summary JSON")
    parser.add_argument("--episodes", type=int, default=200)
    args = parser.parse_args()
    setup = evaluation_setup(args.run, args.episodes, pallet_mass=0.3, num_robots=2)
    e, policy = setup.experiment, setup.policy
    states, rewards = [], []

    def keep(reward: np.ndarray, info: dict, active: np.ndarray) -> None:
        states.append(policy.joint_frames()), rewards.append(np.where(active, reward, np.nan))

    rows = evaluate_policy(policy, setup.scene, setup.starts, seed=TEST_SEED, on_step=keep)
    states_t, rewards_t = torch.from_numpy(np.array(states)), np.array(rewards)  # (T, E, D), (T, E)
    (q_single,), _ = load_model(args.run)
    frame_size = states_t.shape[-1] // (2 * e.frames)
    out = {
        "run": args.run, "episodes": args.episodes, "gamma": e.gamma, "n_step": e.n_step,
        "success_rate": float(np.mean([r["success"] for r in rows])), "priors": {},
    }  # fmt: skip
    for kind in PRIORS:
        prior = PairPrior(q_single, 2, e.frames, frame_size, kind)
        best = prior(states_t.flatten(0, 1)).max(dim=1).values.view(rewards_t.shape).numpy()
        deltas = np.concatenate([
            td_errors(best[: row["steps"], env], rewards_t[: row["steps"], env], bool(row["success"]),
                      e.gamma, e.n_step)
            for env, row in enumerate(rows)
        ])  # fmt: skip
        out["priors"][kind] = {
            "transitions": int(len(deltas)),
            "max_p_mean": float(best[~np.isnan(rewards_t)].mean()),  # over the visited states
            "td_error_mean": float(deltas.mean()),
            "td_error_median": float(np.median(deltas)),
            "td_error_rms": float(np.sqrt(np.mean(deltas**2))),
        }
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
