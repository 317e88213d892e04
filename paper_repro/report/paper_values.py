"""The paper's reported numbers (Sec. 7, Tables 3-5) as plain data, keyed by our experiment names.

Every evaluation in the paper uses 200 test episodes; the counts in parentheses in the tables are kept in
``*_SUCCESSES`` so that the rates can be checked (e.g. 181 / 200 = 0.905, printed as 0.91).
Metric keys are those of the evaluation JSON (``data/eval/{experiment}/seed{seed}_noise{sigma}.json``).
"""

from __future__ import annotations

from paper_repro.workflow_tables import Q_SINGLE_EACH, SINGLE_ON_HEAVY

PAPER_EPISODES = 200  # Tables 3-5: "Success/Total" out of 200 test episodes

# Table 3 ("The region-growing curriculum result of a single robot"), Sec. 7.2.
# "average steps per episode" is mapped to mean_steps_success: the text of Sec. 7.2 calls it
# "the average steps for transportation completion".
TABLE3: dict[str, dict[str, float]] = {
    "single_none": {  # Table 3, column "No Curriculum"
        "success_rate": 0.91,  # Table 3: 0.91 (181/200)
        "mean_pallet_distance": 92.89,  # Table 3: average travelled distance, pallet, 92.89 m
        "mean_robot_distance": 162.99,  # Table 3: average travelled distance, robot, 162.99 m
        "mean_steps_success": 59.00,  # Table 3: average steps per episode, 59.00
    },
    "single_region": {  # Table 3, column "Region-Growing Curriculum"
        "success_rate": 0.96,  # Table 3: 0.96 (192/200)
        "mean_pallet_distance": 71.72,  # Table 3: average travelled distance, pallet, 71.72 m
        "mean_robot_distance": 139.04,  # Table 3: average travelled distance, robot, 139.04 m
        "mean_steps_success": 51.57,  # Table 3: average steps per episode, 51.57
    },
}
TABLE3_SUCCESSES: dict[str, int] = {"single_none": 181, "single_region": 192}  # Table 3
# Eq. 4 and Table 2 exactly, and the calibrated default with eq. 5's state (config/extensions.yaml): the
# paper's numbers are those of its own method.
TABLE3["single_region_paper_state"] = TABLE3["single_region"]
TABLE3["single_none_paper_as_written"] = TABLE3["single_none"]
TABLE3["single_region_paper_as_written"] = TABLE3["single_region"]

# Table 3's rows, in the paper's order, with readable labels and units.
TABLE3_METRICS: dict[str, str] = {
    "success_rate": "success rate",
    "mean_pallet_distance": "travelled distance, pallet [m]",
    "mean_robot_distance": "travelled distance, robot [m]",
    "mean_steps_success": "steps per successful episode",
}

# Table 4 ("The success rate of the multi-robot object transportation methods"), Sec. 7.3.
TABLE4: dict[str, float] = {
    "multi_iql": 0.01,  # Table 4: IQL [41], 0.01 (2/200)
    "multi_dqn": 0.02,  # Table 4: DQN without curriculum, 0.02 (4/200)
    "multi_region": 0.045,  # Table 4: Region-growing curriculum, 0.045 (9/200)
    "multi_reuse": 0.36,  # Table 4: Single- to multi-robot curriculum, 0.36 (72/200)
    "multi_region_reuse": 0.77,  # Table 4: Region-growing and Single- to multi, 0.77 (154/200)
}
TABLE4_SUCCESSES: dict[str, int] = {  # Table 4
    "multi_iql": 2,
    "multi_dqn": 4,
    "multi_region": 9,
    "multi_reuse": 72,
    "multi_region_reuse": 154,
}

# Table 5 ("The success rate in a environment with action noise"), Sec. 7.4: multi_region_reuse evaluated
# with eq. 8 Gaussian action noise N(0, sigma) on v and omega.
TABLE5_EXPERIMENT = "multi_region_reuse"
TABLE5: dict[float, float] = {
    0.0: 0.770,  # Table 5: No noise, 0.770 (154/200)
    1.0: 0.620,  # Table 5: N(0, 1.0), 0.620 (124/200)
    2.0: 0.140,  # Table 5: N(0, 2.0), 0.140 (28/200)
    3.0: 0.045,  # Table 5: N(0, 3.0), 0.045 (9/200)
    4.0: 0.040,  # Table 5: N(0, 4.0), 0.040 (8/200)
    5.0: 0.010,  # Table 5: N(0, 5.0), 0.010 (2/200)
}
TABLE5_SUCCESSES: dict[float, int] = {0.0: 154, 1.0: 124, 2.0: 28, 3.0: 9, 4.0: 8, 5.0: 2}  # Table 5

# Evaluations of ours beside the paper's (not in the paper; paper_repro.workflow_tables): SINGLE_ON_HEAVY,
# the seed's single_region network driving one robot on the heavy pallet (the premise of Sec. 7.3: it must
# fail), and Q_SINGLE_EACH, on each of two robots, each on its own frames with no Q_multi and no training
# (a Table 4 row: the zero-shot reuse Q_multi must beat).
# Beyond the paper: region growing + reuse with a remedy of policy reuse's extrapolation error
# (docs/policy_reuse.md, docs/residual_q_multi.md), and the paper's five methods with eq. 4 and Table 2
# as written (config/extensions.yaml);
# each is compared with the paper's value of its method.
REMEDIES: dict[str, str] = {
    "multi_region_reuse_conservative": "CQL(H) on every transition",
    "multi_region_reuse_conservative_demonstrations": "CQL(H) on Q_single's transitions",
    "multi_region_reuse_margin": "DQfD's large margin on Q_single's transitions",
    "multi_region_reuse_bcq": "discrete BCQ",
    "multi_region_reuse_init": "Q_multi initialised from Q_single",
    "multi_region_reuse_residual_centred_l2": "a residual on the frozen Q_single pair",
    "multi_region_reuse_residual_centred_l2_jump_start": (
        "a residual on the frozen Q_single pair, jump-start reuse"
    ),
}
TABLE4_AS_WRITTEN = {f"{e}_paper_as_written": e for e in TABLE4}
TABLE4_PAPER = TABLE4 | dict.fromkeys(REMEDIES, TABLE4["multi_region_reuse"])
TABLE4_PAPER |= {e: TABLE4[method] for e, method in TABLE4_AS_WRITTEN.items()}
TABLE4_ROWS = (*TABLE4, *REMEDIES, Q_SINGLE_EACH, *TABLE4_AS_WRITTEN)  # the paper's order, then ours
TABLE5_ROWS = (TABLE5_EXPERIMENT, *REMEDIES, Q_SINGLE_EACH)

# Method names as the paper prints them (Table 3 columns, Table 4 rows, Fig. 5 and Fig. 6 legends).
LABELS: dict[str, str] = {
    "single_none": "No curriculum",  # Table 3, Fig. 5
    "single_region": "Region-growing curriculum",  # Table 3, Fig. 5
    "single_region_paper_state": "Region-growing curriculum, eq. 5's state (ours)",
    "single_none_paper_as_written": "No curriculum, eq. 4 and Table 2 as written (ours)",
    "single_region_paper_as_written": "Region-growing curriculum, eq. 4 and Table 2 as written (ours)",
    "multi_iql": "IQL [41]",  # Table 4
    "multi_dqn": "DQN without curriculum",  # Table 4, Fig. 6
    "multi_region": "Region-growing curriculum",  # Table 4, Fig. 6
    "multi_reuse": "Single- to multi-robot curriculum",  # Table 4, Fig. 6
    "multi_region_reuse": "Region-growing and single- to multi-robot curricula",  # Table 4, Fig. 6
    SINGLE_ON_HEAVY: "Q_single alone on the heavy pallet (ours)",
    Q_SINGLE_EACH: "Q_single on each robot, no Q_multi (ours)",
}
LABELS |= {e: f"{LABELS['multi_region_reuse']}, {what} (ours)" for e, what in REMEDIES.items()}
LABELS |= {e: f"{LABELS[m]}, eq. 4 and Table 2 as written (ours)" for e, m in TABLE4_AS_WRITTEN.items()}

# Short method names (Fig. 5-6's schedule strip, the results at a glance).
SHORT: dict[str, str] = {
    "single_none": "no curriculum",
    "single_region": "region-growing",
    "multi_iql": "IQL",
    "multi_dqn": "DQN",
    "multi_region": "region",
    "multi_reuse": "reuse",
    "multi_region_reuse": "region + reuse",
}
