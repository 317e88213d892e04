"""Tables 3-5, their bootstrap CIs and the report figures, on synthetic eval JSONs and episodes.csv files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from paper_repro.report import figures, paper_values, tables
from paper_repro.report.stats import mean_ci, paper_inside

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# --- synthetic inputs ---------------------------------------------------------------------------------------


def write_eval(
    root: Path, experiment: str, seed: int, sigma: float = 0.0, success_rate: float = 0.5, **extra
) -> Path:
    """One ``data/eval/{experiment}/seed{seed}_noise{sigma}.json`` as ``run/evaluate.py`` writes it."""
    successes = round(success_rate * 200)
    summary = {
        "success_rate": successes / 200,
        "successes": successes,
        "episodes": 200,
        "mean_steps_success": 50.0 + seed,
        "mean_steps_all": 300.0 + seed,
        "mean_pallet_distance": 80.0 + 5 * seed,
        "mean_robot_distance": 150.0 + 3 * seed,
        "experiment": experiment,
        "seed": seed,
        "noise": sigma,
        "epsilon": 0.0,
    } | extra
    eps = f"_eps{summary['epsilon']:g}" if summary["epsilon"] else ""
    path = root / "eval" / experiment / f"seed{seed}_noise{sigma}{eps}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary))
    return path


def write_run(root: Path, experiment: str, seed: int, episodes: int = 400) -> Path:
    """A run directory with an ``episodes.csv`` whose schedules follow Sec. 6-7 (rows shuffled, as the
    parallel trainer writes them in finishing order)."""
    rng = np.random.default_rng(seed)
    ep = np.arange(episodes)
    stages = 4 if "region" in experiment else 1
    stage = ep * stages // episodes + 1
    per = episodes / stages
    eps = 1.0 - 0.9 * (ep - (stage - 1) * per) / (per - 1)
    psi = 1.0 - ep / (episodes - 1) if "reuse" in experiment else np.zeros(episodes)
    level = {"single_region": 1.5, "multi_reuse": 2.0, "multi_region_reuse": 1.7, "multi_region": 0.6}
    reward = level.get(experiment, 1.0) * ep / episodes * (1.2 - eps) + rng.normal(0, 0.8, episodes)
    df = pd.DataFrame(
        {
            "episode": ep,
            "stage": stage,
            "epsilon": eps,
            "psi": psi,
            "reward": reward,
            "steps": rng.integers(40, 1000, episodes),
            "success": (reward > 1.0).astype(int),
            "pallet_distance": rng.uniform(0, 3, episodes),
            "robot_distance": rng.uniform(50, 300, episodes),
            "wall_hits": rng.integers(0, 50, episodes),
        }
    ).sample(frac=1.0, random_state=seed)
    run = root / "runs" / experiment / f"seed{seed}"
    run.mkdir(parents=True, exist_ok=True)
    df.to_csv(run / "episodes.csv", index=False)
    return run


RATES = {  # per-seed synthetic success rates
    "single_none": [0.9, 0.88, 0.93],
    "single_region": [0.95, 0.97, 0.96],
    "multi_iql": [0.0, 0.0, 0.0],
    "multi_dqn": [0.02, 0.01, 0.03],
    "multi_region": [0.05, 0.04, 0.06],
    "multi_reuse": [0.3, 0.42, 0.35],
    "multi_region_reuse": [0.7, 0.8, 0.75],
}
NOISE = {0.0: [0.7, 0.8, 0.75], 1.0: [0.6, 0.5, 0.65], 2.0: [0.2, 0.1, 0.15], 3.0: [0.05, 0.04, 0.0]}


def eval_set(root: Path, experiments: list[str], seeds: int = 3) -> dict[str, list[Path]]:
    return {e: [write_eval(root, e, s, success_rate=RATES[e][s]) for s in range(seeds)] for e in experiments}


def noise_set(root: Path, experiment: str = "multi_region_reuse") -> dict[float, list[Path]]:
    return {
        sigma: [write_eval(root, experiment, s, sigma, r) for s, r in enumerate(rates)]
        for sigma, rates in NOISE.items()
    }


def check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert len(data) > 10_000


def check_pdf(path: Path) -> None:
    assert path.read_bytes()[:4] == b"%PDF"


# --- stats --------------------------------------------------------------------------------------------------


def test_mean_ci_matches_direct_scipy_call():
    values = [0.3, 0.42, 0.35, 0.31]
    direct = stats.bootstrap(
        (np.array(values),),
        np.mean,
        confidence_level=0.95,
        n_resamples=9999,
        method="percentile",
        rng=np.random.default_rng(0),
    ).confidence_interval
    mean, low, high = mean_ci(values)
    assert mean == pytest.approx(np.mean(values))
    assert (low, high) == (pytest.approx(direct.low), pytest.approx(direct.high))
    assert low < mean < high
    assert mean_ci(values) == mean_ci(values)  # fixed rng: reproducible
    assert mean_ci(values, confidence=0.5)[2] < high  # a narrower interval at a lower level


def test_mean_ci_degenerate_and_missing_values():
    m, low, high = mean_ci([0.77])
    assert m == 0.77 and math.isnan(low) and math.isnan(high)  # one seed: no interval
    assert mean_ci([0.0, 0.0, 0.0]) == (0.0, 0.0, 0.0)  # equal seeds: a point interval
    assert all(math.isnan(v) for v in mean_ci([None, math.nan]))
    assert mean_ci([0.2, None, math.nan, 0.4, 0.25]) == mean_ci([0.2, 0.4, 0.25])
    m, low, high = mean_ci([51.0, None])
    assert m == 51.0 and math.isnan(low)
    with pytest.raises(ValueError):
        mean_ci([0.1, 0.2], confidence=95)


def test_paper_inside():
    assert paper_inside(0.5, 0.4, 0.6) is True
    assert paper_inside(0.7, 0.4, 0.6) is False
    assert paper_inside(0.5, math.nan, math.nan) is None
    assert paper_inside(None, 0.4, 0.6) is None
    assert paper_inside(0.045, *mean_ci([0.045, 0.045, 0.045])[1:]) is True  # round-off tolerated


def test_paper_values_match_the_tables_counts():
    for e, n in paper_values.TABLE4_SUCCESSES.items():
        assert paper_values.TABLE4[e] == pytest.approx(n / 200)
    for sigma, n in paper_values.TABLE5_SUCCESSES.items():
        assert paper_values.TABLE5[sigma] == pytest.approx(n / 200)
    for e, n in paper_values.TABLE3_SUCCESSES.items():  # 181/200 = 0.905 is printed as 0.91
        assert paper_values.TABLE3[e]["success_rate"] == pytest.approx(n / 200, abs=0.0051)
    assert set(paper_values.TABLE3["single_none"]) == set(paper_values.TABLE3_METRICS)


# --- tables -------------------------------------------------------------------------------------------------


def test_table3_rows_columns_and_paper(tmp_path):
    evals = eval_set(tmp_path, ["single_region", "single_none"])
    # seed 2 of single_none never succeeded: mean_steps_success is null and is left out of the CI
    evals["single_none"][2] = write_eval(
        tmp_path, "single_none", 2, success_rate=0.93, mean_steps_success=None
    )
    # the same runs evaluated with epsilon 0.05 (their own rows), and the paper's method as written
    evals["single_region"] += [
        write_eval(tmp_path, "single_region", s, 0.0, 0.95, epsilon=0.05) for s in range(3)
    ]
    evals["single_region_paper_as_written"] = [
        write_eval(tmp_path, "single_region_paper_as_written", s, success_rate=0.0) for s in range(3)
    ]
    df = tables.table3(evals)
    wilson = [f"seed{s}{bound}" for s in range(3) for bound in ("", "_wilson_low", "_wilson_high")]
    assert list(df.columns) == [
        "metric", "experiment", "method", "epsilon", *wilson,
        "n_seeds", "mean", "ci_low", "ci_high", "paper", "paper_inside",
    ]  # fmt: skip
    assert len(df) == 4 * 4
    assert list(df["metric"].unique()) == list(paper_values.TABLE3_METRICS)
    assert list(zip(df["experiment"][:4], df["epsilon"][:4], strict=True)) == [
        ("single_none", 0.0),
        ("single_region", 0.0),
        ("single_region", 0.05),
        ("single_region_paper_as_written", 0.0),
    ]  # the paper's column order, greedy first
    eps = df[(df.metric == "success_rate") & (df.epsilon == 0.05)].iloc[0]
    assert [eps.seed0, eps.seed1, eps.seed2] == [0.95, 0.95, 0.95] and eps.paper == 0.96
    for _, row in df.iterrows():
        assert row["paper"] == paper_values.TABLE3[row["experiment"]][row["metric"]]
    row = df[(df.metric == "success_rate") & (df.experiment == "single_none")].iloc[0]
    assert [row.seed0, row.seed1, row.seed2] == [0.9, 0.88, 0.93]
    # Wilson by hand, 180 of 200: (p + z^2 / 2n +- z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)
    z, n, p = 1.959964, 200, 0.9
    half = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    wilson = [(p + z**2 / (2 * n) + sign * half) / (1 + z**2 / n) for sign in (-1, 1)]
    assert [row.seed0_wilson_low, row.seed0_wilson_high] == pytest.approx(wilson, abs=1e-6)
    assert wilson == pytest.approx([0.8506, 0.9343], abs=1e-4)
    assert math.isnan(df[df.metric == "mean_steps_success"].iloc[0].seed0_wilson_low)  # success rates only
    assert (row["mean"], row.ci_low, row.ci_high) == pytest.approx(mean_ci([0.9, 0.88, 0.93]))
    assert row.paper_inside == paper_inside(0.91, row.ci_low, row.ci_high)
    steps = df[(df.metric == "mean_steps_success") & (df.experiment == "single_none")].iloc[0]
    assert steps.n_seeds == 2 and math.isnan(steps.seed2)
    assert steps["mean"] == pytest.approx(50.5)
    assert (steps["mean"], steps.ci_low, steps.ci_high) == pytest.approx(mean_ci([50.0, 51.0]))


def test_table4_single_seed_has_no_interval(tmp_path):
    df = tables.table4(eval_set(tmp_path, ["multi_region_reuse", "multi_iql"], seeds=1))
    assert list(df["experiment"]) == ["multi_iql", "multi_region_reuse"]
    assert list(df["method"]) == ["IQL [41]", "Region-growing and single- to multi-robot curricula"]
    assert "seed1" not in df
    assert df["ci_low"].isna().all() and df["ci_high"].isna().all()
    assert df["paper_inside"].isna().all() and all(v is None for v in df["paper_inside"])
    assert list(df["mean"]) == [0.0, 0.7]
    assert list(df["paper"]) == [0.01, 0.77]


def test_table4_all_methods(tmp_path):
    df = tables.table4(eval_set(tmp_path, list(paper_values.TABLE4)))
    assert list(df["experiment"]) == list(paper_values.TABLE4)
    baseline = paper_values.Q_SINGLE_EACH
    evals = eval_set(tmp_path, list(paper_values.TABLE4)) | {
        baseline: [write_eval(tmp_path, baseline, s, success_rate=0.6) for s in range(3)]
    }
    with_baseline = tables.table4({k: evals[k] for k in reversed(list(evals))})  # any order in
    assert list(with_baseline["experiment"]) == [*paper_values.TABLE4, baseline]  # ours after the paper's
    row = with_baseline.iloc[-1]
    assert row["mean"] == 0.6 and math.isnan(row.paper) and row.paper_inside is None
    iql = df.iloc[0]
    assert (iql["mean"], iql.ci_low, iql.ci_high) == (0.0, 0.0, 0.0)  # every seed at 0: point interval
    assert iql.paper_inside is False  # the paper's 0.01 is not 0
    assert df.set_index("experiment").loc["multi_region_reuse", "paper_inside"] is True  # 0.77 in [0.7, 0.8]


def test_table4_epsilon_rows_follow_their_greedy_row(tmp_path):
    evals = eval_set(tmp_path, ["multi_region_reuse", "multi_iql"])
    for e, rate in (("multi_region_reuse", 0.85), ("multi_iql", 0.1)):
        evals[e] += [write_eval(tmp_path, e, s, success_rate=rate, epsilon=0.05) for s in range(3)]
    df = tables.table4(evals)
    assert list(zip(df["experiment"], df["epsilon"], strict=True)) == [
        ("multi_iql", 0.0), ("multi_iql", 0.05), ("multi_region_reuse", 0.0), ("multi_region_reuse", 0.05),
    ]  # fmt: skip
    assert list(df["mean"]) == pytest.approx([0.0, 0.1, 0.75, 0.85])
    assert list(df["paper"]) == [0.01, 0.01, 0.77, 0.77]  # the paper's one value beside both evaluations
    png, _ = figures.fig_success_rates(df, tmp_path / "fig_success_rates_epsilon")
    check_png(png)


def test_table5_sigma_rows(tmp_path):
    evals = noise_set(tmp_path)
    df = tables.table5({"multi_region_reuse": {k: evals[k] for k in [3.0, 0.0, 2.0, 1.0]}})  # any order in
    assert list(df["sigma"]) == [0.0, 1.0, 2.0, 3.0]
    assert list(df["paper"]) == [0.77, 0.62, 0.14, 0.045]
    assert df.loc[0, "mean"] == pytest.approx(0.75)
    assert list(df.columns[:6]) == [
        "experiment",
        "sigma",
        "seed0",
        "seed0_wilson_low",
        "seed0_wilson_high",
        "seed1",
    ]
    reuse = {0.5: [write_eval(tmp_path, "multi_region_reuse", 0, 0.5, 0.7)]}
    unknown = tables.table5({"multi_region_reuse": reuse})
    assert math.isnan(unknown.loc[0, "paper"]) and unknown.loc[0, "paper_inside"] is None


def test_table5_has_the_baseline_beside_the_paper_row(tmp_path):
    baseline = paper_values.Q_SINGLE_EACH
    df = tables.table5({baseline: noise_set(tmp_path, baseline), "multi_region_reuse": noise_set(tmp_path)})
    assert list(df["experiment"]) == ["multi_region_reuse"] * 4 + [baseline] * 4
    ours = df[df["experiment"] == baseline]
    assert ours["paper"].isna().all() and all(v is None for v in ours["paper_inside"])


def test_tables_reject_mislabelled_inputs(tmp_path):
    with pytest.raises(ValueError, match="noise"):
        tables.table5({"multi_region_reuse": {1.0: [write_eval(tmp_path, "multi_region_reuse", 0, 0.0)]}})
    with pytest.raises(ValueError, match="Table 5"):
        tables.table5({"multi_dqn": {0.0: [write_eval(tmp_path, "multi_dqn", 0)]}})
    with pytest.raises(ValueError, match="multi_dqn"):
        tables.table4({"multi_reuse": [write_eval(tmp_path, "multi_dqn", 0)]})
    with pytest.raises(ValueError, match="twice"):
        p = write_eval(tmp_path, "multi_dqn", 0)
        tables.table4({"multi_dqn": [p, p]})
    with pytest.raises(ValueError, match="Table 3"):
        tables.table3({"multi_dqn": [write_eval(tmp_path, "multi_dqn", 0)]})


def test_seed_from_file_name(tmp_path):
    path = write_eval(tmp_path, "multi_dqn", 4)
    summary = json.loads(path.read_text())
    del summary["seed"]
    path.write_text(json.dumps(summary))
    assert tables.load_eval(path)["seed"] == 4


def test_write_table_csv_and_markdown(tmp_path):
    df = tables.table3(eval_set(tmp_path, ["single_none", "single_region"]))
    csv_path, md_path = tables.write_table(df, tmp_path / "figures" / "table3")
    assert (csv_path.name, md_path.name) == ("table3.csv", "table3.md")
    back = pd.read_csv(csv_path)
    assert list(back.columns) == list(df.columns)
    assert np.allclose(back["mean"], df["mean"]) and np.allclose(back["paper"], df["paper"])
    lines = md_path.read_text().splitlines()
    assert "Table 3" in lines[0] and "bootstrap" in lines[0] and "3 seeds" in lines[0]
    assert lines[1] == ""
    table_lines = lines[2:]
    assert len(table_lines) == 2 + len(df)
    assert all(line.startswith("|") and line.endswith("|") for line in table_lines)
    wilson_columns = [c for c in df.columns if "_wilson_" in c]
    assert len(wilson_columns) == 6 and table_lines[0].count("|") == len(df.columns) - 6 + 1
    assert "92.89" in md_path.read_text()  # the paper's pallet distance, formatted
    low, high = df.loc[0, "seed0_wilson_low"], df.loc[0, "seed0_wilson_high"]  # beside the value, in one cell
    assert f"| {df.loc[0, 'seed0']:.3f} [{low:.3f}, {high:.3f}] " in md_path.read_text()


def test_write_table_single_seed_markdown(tmp_path):
    reuse = {0.0: [write_eval(tmp_path, "multi_region_reuse", 0, 0.0, 0.7)]}
    df = tables.table5({"multi_region_reuse": reuse})
    _, md_path = tables.write_table(df, tmp_path / "table5")
    text = md_path.read_text()
    assert "mean over 1 seed," in text.splitlines()[0]
    assert "n/a" in text and "sigma (eq. 8)" in text


# --- figures ------------------------------------------------------------------------------------------------


def test_reward_figures(tmp_path):
    single = {e: [write_run(tmp_path, e, s) for s in range(3)] for e in ["single_none", "single_region"]}
    png, pdf = figures.fig5_single_reward(single, tmp_path / "fig5_single_reward")
    assert png == tmp_path / "fig5_single_reward.png"
    check_png(png)
    check_pdf(pdf)
    multi = {
        e: [write_run(tmp_path, e, s, episodes=600) for s in range(2)]
        for e in ["multi_dqn", "multi_region", "multi_reuse", "multi_region_reuse"]
    }
    multi["multi_dqn"] = multi["multi_dqn"][:1]  # one seed: no band, still a curve
    multi["multi_reuse"] = [p / "episodes.csv" for p in multi["multi_reuse"]]  # files work too
    png, pdf = figures.fig6_multi_reward(multi, tmp_path / "fig6_multi_reward")
    check_png(png)
    check_pdf(pdf)


def test_moving_average_is_trailing_mean():
    s = pd.Series(np.arange(100, dtype=float))
    ma = figures.moving_average(s)
    assert ma[0] == 0.0 and ma[99] == pytest.approx(np.mean(np.arange(50, 100)))


def test_table_figures(tmp_path):
    t4 = tables.table4(eval_set(tmp_path, list(paper_values.TABLE4)))
    png, pdf = figures.fig_success_rates(t4, tmp_path / "fig_success_rates")
    check_png(png)
    check_pdf(pdf)
    baseline = paper_values.Q_SINGLE_EACH
    t5 = tables.table5({"multi_region_reuse": noise_set(tmp_path), baseline: noise_set(tmp_path, baseline)})
    png, pdf = figures.fig_noise(t5, tmp_path / "fig_noise")
    check_png(png)
    check_pdf(pdf)
    one_seed = tables.table4(eval_set(tmp_path / "one", list(paper_values.TABLE4), seeds=1))
    check_png(figures.fig_success_rates(one_seed, tmp_path / "fig_success_rates_one_seed")[0])  # no CI
    # the figures also take a table read back from its CSV
    csv_path, _ = tables.write_table(t5, tmp_path / "table5")
    check_png(figures.fig_noise(pd.read_csv(csv_path), tmp_path / "fig_noise_csv")[0])
    old = pd.read_csv(csv_path)  # a Table 5 written before it had an experiment column: the paper's row
    old = old[old["experiment"] == "multi_region_reuse"].drop(columns="experiment")
    check_png(figures.fig_noise(old, tmp_path / "fig_noise_old")[0])
    csv_path, _ = tables.write_table(t4, tmp_path / "table4")
    check_png(figures.fig_success_rates(pd.read_csv(csv_path), tmp_path / "fig_success_rates_csv")[0])


def test_an_evaluation_is_tabled_under_its_name_not_its_experiment(tmp_path):
    """``evaluate --name q_single_each`` of a single_region run is the baseline row, not single_region."""
    from paper_repro.report.report import _evals_by_evaluation

    baseline = paper_values.Q_SINGLE_EACH
    paths = [write_eval(tmp_path, "single_region", s, 0.0, 0.4, evaluation=baseline) for s in range(2)]
    groups = _evals_by_evaluation([str(p) for p in paths])
    assert list(groups) == [baseline]
    df = tables.table4(groups)
    assert list(df["experiment"]) == [baseline] and df["mean"].iloc[0] == 0.4


def test_figure_legends_count_the_seeds_of_their_rows(tmp_path):
    """A Table 4 whose rows have 1 and 3 seeds says "1-3 seeds", not the largest count."""
    evals = eval_set(tmp_path, ["multi_iql"], seeds=1) | {
        paper_values.Q_SINGLE_EACH: [write_eval(tmp_path, paper_values.Q_SINGLE_EACH, s) for s in range(3)]
    }
    assert figures._seed_count(tables.table4(evals)) == "1-3"
    assert figures._seed_count(tables.table4(eval_set(tmp_path / "all", list(paper_values.TABLE4)))) == "3"
