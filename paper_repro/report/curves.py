"""``python -m paper_repro plot-run DIR``: a run's learning curves in ``DIR/curves.png``."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from paper_repro.run.files import has_run_file, run_file  # noqa: E402

SMOOTHING = 50  # episodes in the moving averages


def plot_run(run: str | Path) -> Path:
    """Reward, success, epsilon/psi, TD loss, Q with the action gap, and the periodic evaluations (of a
    run as ``train`` writes it or as it is stored: ``run.files.run_file``)."""
    run = Path(run)
    if not has_run_file(run, "episodes.csv"):
        raise FileNotFoundError(f"{run / 'episodes.csv'} does not exist: is {run} a training run directory?")
    episodes = pd.read_csv(run_file(run, "episodes.csv")).sort_values("episode")
    updates, evals = (
        pd.read_csv(run_file(run, name)) if has_run_file(run, name) else pd.DataFrame()
        for name in ("updates.csv", "evals.csv")
    )
    window = max(1, min(SMOOTHING, len(episodes) // 5))

    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=False, constrained_layout=True)
    ax = axes[0, 0]
    ax.plot(episodes["episode"], episodes["reward"], color="0.8", lw=0.5, label="episode")
    ax.plot(
        episodes["episode"],
        episodes["reward"].rolling(window, min_periods=1).mean(),
        label=f"mean of {window}",
    )
    ax.set(title="Return per episode", xlabel="episode", ylabel="return")
    ax.legend()

    ax = axes[0, 1]
    ax.plot(episodes["episode"], episodes["success"].rolling(window, min_periods=1).mean(), label="training")
    if not evals.empty:
        ax.plot(evals["episode"], evals["whole_success"], "o-", label="greedy, whole arena")
        ax.plot(evals["episode"], evals["stage_success"], "s--", label="greedy, current stage")
    ax.set(title="Success rate", xlabel="episode", ylabel="success rate", ylim=(-0.02, 1.02))
    ax.legend()

    ax = axes[1, 0]
    ax.plot(episodes["episode"], episodes["epsilon"], label="epsilon")
    ax.plot(episodes["episode"], episodes["psi"], label="psi")
    ax2 = ax.twinx()
    ax2.step(episodes["episode"], episodes["stage"], color="tab:green", where="post", label="stage")
    ax2.set_ylabel("stage")
    ax.set(title="Exploration and curriculum", xlabel="episode", ylabel="probability", ylim=(-0.02, 1.02))
    ax.legend(loc="upper left")
    ax2.legend(loc="upper right")

    ax = axes[1, 1]
    ax.plot(episodes["episode"], episodes["steps"].rolling(window, min_periods=1).mean(), label="training")
    if not evals.empty:
        ax.plot(
            evals["episode"],
            evals["whole_mean_steps"],
            "o-",
            label="greedy, whole arena (cut at eval_max_steps)",
        )
    ax.set(title="Steps per episode", xlabel="episode", ylabel="steps")
    ax.legend()

    ax = axes[2, 0]
    if not updates.empty:
        ax.semilogy(updates["update"], updates["td_loss"], label="TD loss")
        ax.semilogy(updates["update"], updates["grad_norm"], label="gradient norm")
        ax.legend()
    ax.set(title="Learner", xlabel="gradient step")

    ax = axes[2, 1]
    if not updates.empty:
        ax.plot(updates["update"], updates["q_mean"], label="mean Q(s, a)")
        ax.plot(updates["update"], updates["q_max"], label="max Q")
        ax.legend(loc="upper left")
        if "action_gap" in updates:  # runs before the action gap was logged lack the column
            gap = ax.twinx()
            gap.semilogy(
                updates["update"], updates["action_gap"], color="tab:red", lw=0.8, label="action gap"
            )
            gap.set_ylabel("mean action gap (best - second-best Q)")
            gap.legend(loc="lower right")
    ax.set(title="Q values and action gap of the mini-batches", xlabel="gradient step", ylabel="Q")

    fig.suptitle(f"{run}")
    out = run / "curves.png"
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
