"""Smoke test of the DQN update benchmark (no timing assertions)."""

from paper_repro.bench.learn import bench_learn, format_report

KEYS = (
    "updates_per_s",
    "floor_updates_per_s",
    "reference_updates_per_s",
    "ratio_to_floor",
    "speedup_vs_reference",
)


def test_bench_learn_smoke() -> None:
    result = bench_learn(seconds=0.05, threads=1)  # one thread: robust on a busy machine
    assert result["device"] == "cpu" and result["torch_threads"] == 1
    for net in ("single", "multi", "multi_huber_double_clip"):
        for key in KEYS:
            assert result[net][key] > 0, (net, key)
    report = format_report(result)
    assert "single" in report and "multi" in report
