"""Smoke test of the DQN update benchmark on the workflow's networks (no timing assertions)."""

import torch

from paper_repro.bench.learn import CONFIG, ROOT, _products, bench_learn, format_report, workflow_networks
from paper_repro.config import load_config

KEYS = (
    "ms_per_update",
    "floor_ms",
    "reference_ms",
    "updates_per_s",
    "floor_updates_per_s",
    "reference_updates_per_s",
    "ratio_to_floor",
    "speedup_vs_reference",
)
# config/extensions.yaml: experiment -> (role, inputs, hidden sizes, actions, learners per iteration)
NETWORKS = {
    "single_region": ("Q_single", 36, [256, 256, 256], 6, 1),
    "multi_region_reuse": ("Q_multi", 72, [64, 64], 36, 1),
    "multi_region_reuse_residual_centred_l2": ("Q_multi remedy", 72, [64, 64], 36, 1),
    "multi_iql": ("IQL", 36, [64, 64], 6, 2),
    "three_robots_residual_pairs_jump_start_m2000_l50": ("3 robots", 108, [64, 64], 216, 1),
    "three_robots_vdn_m2000_l50": ("3 robots", 108, [64, 64], 216, 1),
    "three_robots_iql_m2000_l50": ("3 robots", 36, [64, 64], 6, 3),
    "three_robots_joint_m2000_l50": ("3 robots", 108, [64, 64], 216, 1),
    "four_robots_residual_pairs_jump_start_m2000_l50": ("4 robots", 144, [64, 64], 1296, 1),
    "four_robots_vdn_m2000_l50": ("4 robots", 144, [64, 64], 1296, 1),
    "four_robots_iql_m2000_l50": ("4 robots", 36, [64, 64], 6, 4),
}
# the network an update runs and on how many rows a state: a residual over pairs or robots shares one
GROUPS = {
    "multi_region_reuse_residual_centred_l2": ([72, 64, 64, 36], 1),
    "three_robots_residual_pairs_jump_start_m2000_l50": ([72, 64, 64, 36], 3),
    "three_robots_vdn_m2000_l50": ([36, 64, 64, 6], 3),
    "three_robots_joint_m2000_l50": ([108, 64, 64, 216], 1),
    "four_robots_residual_pairs_jump_start_m2000_l50": ([72, 64, 64, 36], 6),
    "four_robots_vdn_m2000_l50": ([36, 64, 64, 6], 4),
}


def test_bench_learn_times_the_workflows_networks() -> None:
    result = bench_learn(seconds=0.05, threads=1)  # one thread: robust on a busy machine
    assert result["device"] == "cpu" and result["torch_threads"] == 1 and result["config"] == CONFIG
    assert list(result["networks"]) == list(NETWORKS)
    for name, (role, n_inputs, hidden, n_actions, learners) in NETWORKS.items():
        r = result["networks"][name]
        assert (r["role"], r["n_inputs"], r["hidden"], r["n_actions"], r["learners"]) == (
            role, n_inputs, hidden, n_actions, learners,
        )  # fmt: skip
        assert r["batch"] == 512 and r["learner_keys"]["double_dqn"] is True
        for key in KEYS:
            assert r[key] > 0, (name, key)
    assert result["networks"]["multi_region_reuse_residual_centred_l2"]["learner_keys"]["residual_l2"] == 1.0
    for name, (network, groups) in GROUPS.items():
        assert (result["networks"][name]["group_network"], result["networks"][name]["groups"]) == (
            network,
            groups,
        )
    report = format_report(result)
    assert all(f"{name} ({role})" in report for name, (role, *_) in NETWORKS.items())


def test_a_weights_value_is_timed_once_a_term_turned_on_again() -> None:
    """The strong-pull screen (residual_l2 4.0 against the method's 1.0) runs the method's update; the
    method with a CQL(H) term turned on (conservative_alpha 1.0 against 0) runs one term more, so it is
    timed on its own."""
    config = load_config(ROOT / CONFIG)
    method = "three_robots_residual_pairs_jump_start_m2000_l50"
    strong = "three_robots_residual_pairs_jump_start_strong_m2000_l50"
    assert strong in config["many_robots"]["experiments"] and strong not in workflow_networks(config)
    config["experiments"]["with_cql"] = {"inherit": method, "conservative_alpha": 1.0}
    config["many_robots"]["experiments"]["with_cql"] = [0]
    assert "with_cql" in workflow_networks(config)


def test_the_floor_counts_every_product_of_an_iteration() -> None:
    """Double DQN: three forwards per layer, every layer's weight gradient and all but the first layer's
    input gradient; IQL's iteration has both robots' learners."""
    networks = workflow_networks(load_config(ROOT / CONFIG))
    single, iql = networks["single_region"][1], networks["multi_iql"][1]
    assert len(_products(single, torch.device("cpu"))) == 3 * 4 + 4 + 3
    assert len(_products(iql, torch.device("cpu"))) == 2 * (3 * 3 + 3 + 2)
    pairs = networks["four_robots_residual_pairs_jump_start_m2000_l50"][1]  # the pairs' net on 6 x 512 rows
    products = _products(pairs, torch.device("cpu"))
    assert len(products) == 3 * 3 + 3 + 2
    first = products["mm0"].__defaults__
    assert first[0].shape == (6 * 512, 72) and first[2].shape == (6 * 512, 64)
