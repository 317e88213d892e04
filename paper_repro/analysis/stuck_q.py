"""What a one-robot network believes where its robot is stuck (the stuck-Q probe).

The fixed test starts are played greedily exactly as ``evaluate`` plays them, keeping Q(s, .) of every
state the policy acted on. For each failed episode whose robot is still over its last 100 control steps
(``anatomy.still_last_100``), at its last state:

- ``q``: Q(s, .) in Table 1's order, ``greedy``: the action it takes, ``gap``: best minus second best;
- ``reward_per_step``: eq. 7's mean reward over those last 100 steps;
- ``value_of_staying``: what taking the greedy action for ever is worth there, ``reward_per_step / (1 -
  gamma)`` (the state does not change, so the greedy action's true value is this geometric sum);
- ``overestimate``: Q(s, greedy) minus that value;
- ``way_out``: the straight drive away from the wall the greedy action presses on (backward for a forward
  action, forward for a backward one), and ``way_out_deficit``: Q(s, greedy) minus Q(s, way out);
- ``gap_needed``: how far apart an exact Q* puts them, (1 - gamma) max Q(s, .) - ``reward_per_step``
  (Q*(s, stay) = r + gamma V*(s) when V* escapes next step);
- ``robot_at_wall``: the robot touches a wall at its last pose (``rules.wall_contacts``).

python -m paper_repro stuck-q --run RUN --episodes 200 --out RUN/stuck_q_noise0.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_repro import rules
from paper_repro.analysis.anatomy import STILL_STEPS, median, still_last_100
from paper_repro.run.evaluate import TEST_SEED, evaluate_policy, evaluation_setup


def stuck_state(q: np.ndarray, rewards: np.ndarray, gamma: float) -> dict:
    """The probe at one stuck state: its Q(s, .) ``q`` (Table 1's actions) against the eq. 7 rewards of its
    last control steps ``rewards`` (the module docstring's keys but ``episode`` and ``robot_at_wall``)."""
    order = np.argsort(q)[::-1]
    reward_per_step = float(np.mean(rewards))
    value = reward_per_step / (1.0 - gamma)
    way_out = rules.ACTION_NAMES.index("backward" if rules.ACTION_V[order[0]] > 0 else "forward")
    return {
        "q": [float(v) for v in q],
        "greedy": rules.ACTION_NAMES[order[0]],
        "gap": float(q[order[0]] - q[order[1]]),
        "reward_per_step": reward_per_step,
        "value_of_staying": value,
        "overestimate": float(q[order[0]] - value),
        "way_out": rules.ACTION_NAMES[way_out],
        "way_out_deficit": float(q[order[0]] - q[way_out]),
        "gap_needed": float((1.0 - gamma) * q[order[0]] - reward_per_step),
    }


def stuck_q(run: str | Path, episodes: int = 200, nthread: int | None = None) -> dict:
    """The stuck-Q probe of a one-robot ``run`` (a run directory or a model file) on the ``episodes`` fixed
    test starts: ``{"summary": {failed, stuck, greedy_actions, median_q_greedy, median_value_of_staying,
    median_overestimate, median_gap, median_way_out_deficit, median_gap_needed}, "episodes": [...]}``, one
    row per stuck episode (the module docstring; medians None without one)."""
    setup = evaluation_setup(run, episodes)
    if setup.scene.num_robots != 1:
        count = setup.scene.num_robots
        raise ValueError(f"{run}: the stuck-Q probe reads a one-robot network, this run has {count} robots")
    policy, (start_robots, _) = setup.policy, setup.starts
    q_last = np.zeros((episodes, rules.NUM_ACTIONS), np.float32)  # Q(s, .) of the last state acted on
    rewards: list[np.ndarray] = []  # per step (E,), NaN where an episode was over
    robots, pallets = [start_robots[:, 0]], []  # per pose (E, 3)

    def on_step(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        q_last[running] = policy.q_values()[running, 0]
        rewards.append(np.where(running, reward, np.nan))
        robots.append(info["robot_poses"][:, 0].copy())
        pallets.append(info["pallet_pose"].copy())

    rows = evaluate_policy(policy, setup.scene, setup.starts, TEST_SEED, nthread, on_step)
    # per episode: its rewards (E, T), robot poses (E, T + 1, 3) and pallet poses after each step (E, T, 3)
    reward_of, robot_of = np.array(rewards).T, np.array(robots).swapaxes(0, 1)
    pallet_of = np.array(pallets).swapaxes(0, 1)
    stuck = []
    for k, row in enumerate(rows):
        steps = row["steps"]
        if row["success"] or not still_last_100(robot_of[k, : steps + 1]):
            continue
        last_pose = robot_of[k, steps]
        _, robot_wall = rules.wall_contacts(last_pose[None, None], pallet_of[k, steps - 1][None])
        probe = stuck_state(q_last[k], reward_of[k, :steps][-STILL_STEPS:], setup.experiment.gamma)
        stuck.append({"episode": k, **probe, "robot_at_wall": bool(robot_wall[-1, 0])})
    greedy_names, counts = np.unique([s["greedy"] for s in stuck], return_counts=True)
    summary = {
        "failed": int(sum(not r["success"] for r in rows)),
        "stuck": len(stuck),
        "greedy_actions": dict(zip(greedy_names.tolist(), counts.tolist(), strict=True)),
        "median_q_greedy": median([max(s["q"]) for s in stuck]),
    }
    for key in ("value_of_staying", "overestimate", "gap", "way_out_deficit", "gap_needed"):
        summary[f"median_{key}"] = median([s[key] for s in stuck])
    return {"summary": summary, "episodes": stuck}
