"""What a one-robot run's greedy network believes where it is stuck (issue 25's screening).

    PYTHONPATH=. python data/reference/screening_state/stuck_q.py RUN [OUT.json]

The 200 test starts are played greedily exactly as ``evaluate`` plays them, keeping Q(s, .) of every state
the policy acted on. For each failed episode whose robot is still over its last 100 control steps (within
1 cm and 0.01 rad, ``anatomy.py``'s test), at its last state:

- ``q``: Q(s, .) in Table 1's order, ``greedy``: the action it takes, ``gap``: best minus second best;
- ``reward_per_step``: eq. 7's mean reward over those last 100 steps;
- ``value_of_staying``: what taking the greedy action for ever is worth there, ``reward_per_step / (1 -
  gamma)`` (the state does not change, so the greedy action's true value is this geometric sum);
- ``overestimate``: Q(s, greedy) minus that value;
- ``way_out``: the straight drive away from the wall the greedy action presses on (backward for a forward
  action, forward for a backward one), and ``way_out_deficit``: Q(s, greedy) minus Q(s, way out);
- ``gap_needed``: how far apart an exact Q* puts them, (1 - gamma) max Q(s, .) - ``reward_per_step``
  (Q*(s, stay) = r + gamma V*(s) when V* escapes next step).
"""

import json
import sys

import numpy as np
from anatomy import still_last_100  # this directory's anatomy.py: the same "still" test

from paper_repro import rules
from paper_repro.run.evaluate import TEST_SEED, evaluate_policy, evaluation_setup

EPISODES = 200
STILL_STEPS = 100


def stuck_q(run: str) -> dict:
    setup = evaluation_setup(run, EPISODES)
    policy = setup.policy
    q_last = np.zeros((EPISODES, rules.NUM_ACTIONS), np.float32)  # Q(s, .) of the last state acted on
    reward_of = [[] for _ in range(EPISODES)]
    poses_of = [[setup.starts[0][k, 0].copy()] for k in range(EPISODES)]
    pallet_of = [setup.starts[1][k].copy() for k in range(EPISODES)]

    def on_step(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        q = policy.q_values()[:, 0]
        for k in np.flatnonzero(running):
            q_last[k] = q[k]
            reward_of[k].append(float(reward[k]))
            poses_of[k].append(info["robot_poses"][k, 0].copy())
            pallet_of[k] = info["pallet_pose"][k].copy()

    rows = evaluate_policy(policy, setup.scene, setup.starts, seed=TEST_SEED, nthread=1, on_step=on_step)
    gamma = setup.experiment.gamma
    stuck = []
    for k, row in enumerate(rows):
        if row["success"]:
            continue
        if not still_last_100(np.array(poses_of[k])):
            continue
        q = q_last[k]
        order = np.argsort(q)[::-1]
        reward_per_step = float(np.mean(reward_of[k][-STILL_STEPS:]))
        value = reward_per_step / (1.0 - gamma)
        way_out = rules.ACTION_NAMES.index("backward" if rules.ACTION_V[order[0]] > 0 else "forward")
        _, robot_wall = rules.wall_contacts(poses_of[k][-1][None, None], pallet_of[k][None])
        stuck.append(
            {
                "episode": k,
                "q": [float(v) for v in q],
                "greedy": rules.ACTION_NAMES[order[0]],
                "gap": float(q[order[0]] - q[order[1]]),
                "reward_per_step": reward_per_step,
                "value_of_staying": value,
                "overestimate": float(q[order[0]] - value),
                "way_out": rules.ACTION_NAMES[way_out],
                "way_out_deficit": float(q[order[0]] - q[way_out]),
                "gap_needed": float((1.0 - gamma) * q[order[0]] - reward_per_step),
                "robot_at_wall": bool(robot_wall[-1, 0]),
            }
        )
    greedy_names, counts = np.unique([s["greedy"] for s in stuck], return_counts=True)
    summary = {
        "failed": int(sum(not r["success"] for r in rows)),
        "stuck": len(stuck),
        "greedy_actions": dict(zip(greedy_names.tolist(), counts.tolist(), strict=True)),
        "median_q_greedy": float(np.median([max(s["q"]) for s in stuck])) if stuck else None,
    }
    for key in ("value_of_staying", "overestimate", "gap", "way_out_deficit", "gap_needed"):
        summary[f"median_{key}"] = float(np.median([s[key] for s in stuck])) if stuck else None
    return {"summary": summary, "episodes": stuck}


if __name__ == "__main__":
    run = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else f"{run}/stuck_q_noise0.json"
    result = stuck_q(run)
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    print(json.dumps(result["summary"]))
