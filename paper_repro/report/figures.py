"""The paper's learning-curve figures (Fig. 5, Fig. 6) and bar / line views of Tables 4 and 5.

Every function takes explicit inputs (run directories or ``episodes.csv`` paths, or a table from
:mod:`paper_repro.report.tables`), writes ``stem.png`` and ``stem.pdf`` and returns the two paths.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from paper_repro.report import paper_values as pv  # noqa: E402
from paper_repro.report.stats import mean_ci, seeds_phrase, wilson_interval  # noqa: E402
from paper_repro.report.tables import seed_columns  # noqa: E402
from paper_repro.run.files import run_file  # noqa: E402

MOVING_AVERAGE = 50  # episodes: the "average reward" of Fig. 5 and Fig. 6
DPI = 150
STRIP_CMAP = "cividis_r"  # 1.0 blue -> 0.0 yellow, as the colour bar of Fig. 5
COLORS = {
    "single_none": "tab:blue",
    "single_region": "tab:orange",
    "multi_dqn": "tab:gray",
    "multi_region": "tab:green",
    "multi_reuse": "tab:purple",
    "multi_region_reuse": "tab:red",
    "multi_iql": "tab:brown",
    pv.Q_SINGLE_EACH: "tab:olive",
}
REUSE = ("multi_reuse", "multi_region_reuse")  # the runs with a psi schedule (Sec. 6.2, Algorithm 2)
SIGMA_LABEL = r"action noise $\sigma$ of eq. (8) (std. of the noise on $v$ [m/s] and $\omega$ [rad/s])"

plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "legend.fontsize": 9})


def load_episodes(run: str | Path) -> pd.DataFrame:
    """A run's ``episodes.csv`` (``run`` is the run directory or the file itself; a stored run's may be
    ``episodes.csv.xz``: ``run.files.run_file``), sorted by episode."""
    path = Path(run)
    if path.is_dir():
        path = run_file(path, "episodes.csv")
    return pd.read_csv(path).sort_values("episode").reset_index(drop=True)


def moving_average(values: pd.Series, window: int = MOVING_AVERAGE) -> pd.Series:
    """Trailing mean over ``window`` episodes (fewer at the start), the smoothing of Fig. 5 / Fig. 6."""
    return values.rolling(window, min_periods=1).mean()


def _curves(runs: Sequence[str | Path], window: int) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Smoothed reward, epsilon and psi per episode (rows) and seed (columns)."""
    reward, eps, psi = {}, {}, {}
    for i, run in enumerate(runs):
        df = load_episodes(run).drop_duplicates("episode").set_index("episode")
        reward[i] = moving_average(df["reward"], window)
        eps[i], psi[i] = df["epsilon"], df["psi"]
    return pd.DataFrame(reward), pd.DataFrame(eps), pd.DataFrame(psi)


def _on_grid(series: pd.Series, grid: np.ndarray) -> np.ndarray:
    """``series`` (indexed by episode) on every episode of ``grid``: gaps inside the run are filled with
    the previous value, episodes after the run's last one are NaN."""
    values = series.dropna()
    out = series.reindex(grid).ffill().bfill()
    if values.empty:
        return np.full(grid.shape, np.nan)
    return out.where(grid <= values.index.max()).to_numpy(dtype=float)


def _save(fig: plt.Figure, stem: str | Path) -> tuple[Path, Path]:
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, pdf = stem.with_name(stem.name + ".png"), stem.with_name(stem.name + ".pdf")
    fig.savefig(png, dpi=DPI, bbox_inches="tight")
    fig.savefig(pdf, bbox_inches="tight", metadata={"CreationDate": None})
    plt.close(fig)
    return png, pdf


def _reward_figure(
    runs: Mapping[str, Sequence[str | Path]],
    order: Sequence[str],
    stem: str | Path,
    title: str,
    window: int,
) -> tuple[Path, Path]:
    """Mean (over seeds) smoothed reward with a min-max band, and beneath it a strip of the exploration
    schedules (epsilon, and psi for the reuse runs) on a shared episode axis, as Fig. 5 / Fig. 6."""
    experiments = [e for e in order if e in runs] + [e for e in runs if e not in order]
    if not experiments:
        raise ValueError("no runs to plot")
    data = {e: _curves(runs[e], window) for e in experiments}
    strip: list[tuple[str, str, pd.Series]] = []
    for e in experiments:
        name = pv.SHORT.get(e, e)
        strip.append((rf"$\epsilon$ {name}", COLORS.get(e, "k"), data[e][1].mean(axis=1)))
        if e in REUSE:
            strip.append((rf"$\psi$ {name}", COLORS.get(e, "k"), data[e][2].mean(axis=1)))
    last = int(max(d[0].index.max() for d in data.values()))
    grid = np.arange(last + 1)

    fig, (ax, sax) = plt.subplots(
        2,
        1,
        sharex=True,
        figsize=(9.0, 5.2 + 0.28 * len(strip)),
        height_ratios=[4.0, 0.3 * len(strip)],
        layout="constrained",
    )
    for e in experiments:
        reward = data[e][0]
        color = COLORS.get(e)
        n = reward.shape[1]
        label = f"{pv.LABELS.get(e, e)} ({seeds_phrase(n)})"
        ax.plot(reward.index, reward.mean(axis=1), color=color, lw=1.6, label=label)
        if n > 1:
            ax.fill_between(
                reward.index, reward.min(axis=1), reward.max(axis=1), color=color, alpha=0.2, lw=0
            )
    ax.set(
        title=title,
        ylabel=f"reward per episode (eq. 7)\n{window}-episode moving mean",
    )
    ax.grid(alpha=0.3)
    ax.legend(loc="best", title="mean over seeds; band: min-max over seeds", title_fontsize=9)

    # each schedule over the episodes of its run only: blank (light grey) after a shorter run ends
    image = np.vstack([_on_grid(s, grid) for _, _, s in strip])
    cmap = plt.get_cmap(STRIP_CMAP).with_extremes(bad="0.92")
    im = sax.imshow(
        image,
        aspect="auto",
        cmap=cmap,
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
        extent=(-0.5, last + 0.5, len(strip), 0),
    )
    sax.set_yticks(np.arange(len(strip)) + 0.5, [s[0] for s in strip])
    for tick, (_, color, _) in zip(sax.get_yticklabels(), strip, strict=True):
        tick.set_color(color)
    sax.tick_params(axis="y", length=0)
    for k in range(1, len(strip)):
        sax.axhline(k, color="white", lw=1.0)
    sax.set_xlabel("episode")
    sax.set_xlim(-0.5, last + 0.5)
    cbar = fig.colorbar(im, ax=sax, location="bottom", shrink=0.5, aspect=40, pad=0.02)
    has_psi = any(e in REUSE for e in experiments)
    cbar.set_label(
        r"probability ($\epsilon$: random action"
        + (r"; $\psi$: action of the pre-trained $Q_{single}$)" if has_psi else ")")
    )
    return _save(fig, stem)


def fig5_single_reward(
    runs: Mapping[str, Sequence[str | Path]], stem: str | Path, window: int = MOVING_AVERAGE
) -> tuple[Path, Path]:
    """Fig. 5: average reward of ``single_none`` vs ``single_region`` over the episodes, with the epsilon
    schedule of each (1.0 -> 0.1, reset at every region-growing stage) as a strip beneath."""
    return _reward_figure(
        runs,
        ["single_none", "single_region"],
        stem,
        "Fig. 5 (reproduced): single robot, no curriculum vs region-growing curriculum",
        window,
    )


def fig6_multi_reward(
    runs: Mapping[str, Sequence[str | Path]], stem: str | Path, window: int = MOVING_AVERAGE
) -> tuple[Path, Path]:
    """Fig. 6: average reward of the four curriculum combinations for two robots (``multi_dqn``,
    ``multi_region``, ``multi_reuse``, ``multi_region_reuse``), with epsilon and, for the single- to
    multi-robot runs, psi as a strip beneath."""
    return _reward_figure(
        runs,
        ["multi_dqn", "multi_region", "multi_reuse", "multi_region_reuse"],
        stem,
        "Fig. 6 (reproduced): two robots, region-growing and single- to multi-robot curricula",
        window,
    )


def _ci_err(df: pd.DataFrame) -> np.ndarray:
    """Asymmetric error bars (2, n) from ci_low / ci_high; zero where there is no interval."""
    low = (df["mean"] - df["ci_low"]).to_numpy(dtype=float)
    high = (df["ci_high"] - df["mean"]).to_numpy(dtype=float)
    return np.nan_to_num(np.clip(np.vstack([low, high]), 0.0, None))


def _seed_dots(ax: plt.Axes, x: np.ndarray, df: pd.DataFrame, jitter: float, label: str | None) -> None:
    cols = seed_columns(df)
    offsets = np.linspace(-jitter, jitter, len(cols)) if len(cols) > 1 else np.zeros(1)
    for k, (col, dx) in enumerate(zip(cols, offsets, strict=True)):
        ax.plot(
            x + dx,
            df[col].to_numpy(dtype=float),
            "o",
            ms=4,
            mfc="white",
            mec="0.25",
            mew=0.9,
            ls="none",
            label=label if k == 0 else None,
            zorder=4,
        )


def _seed_count(df: pd.DataFrame) -> str:
    """How many seeds the rows' means are over: ``"3"``, or ``"1-3"`` where rows differ."""
    if "n_seeds" not in df or not len(df):
        return str(len(seed_columns(df)))
    low, high = int(df["n_seeds"].min()), int(df["n_seeds"].max())
    return str(high) if low == high else f"{low}-{high}"


def fig_success_rates(table4_df: pd.DataFrame, stem: str | Path) -> tuple[Path, Path]:
    """Table 4 as bars: the greedy mean success rate over seeds with its bootstrap CI, the seeds as dots,
    the epsilon-greedy means (rows with ``epsilon`` > 0) as open triangles and the paper's Table 4 values
    as black diamonds."""
    epsilon = table4_df["epsilon"] if "epsilon" in table4_df else pd.Series(0.0, index=table4_df.index)
    df = table4_df[epsilon == 0].reset_index(drop=True)
    epsilon_greedy = table4_df[epsilon > 0]
    x = np.arange(len(df), dtype=float)
    names = df["method"] if "method" in df else df["experiment"].map(lambda e: pv.LABELS.get(e, e))
    colors = [COLORS.get(e, "tab:blue") for e in df.get("experiment", [""] * len(df))]

    fig, ax = plt.subplots(figsize=(max(8.5, 1.6 * len(df) + 1), 5.0), layout="constrained")
    mean = df["mean"].to_numpy(dtype=float)
    ours = f"ours: mean over {seeds_phrase(_seed_count(df))}"
    ax.bar(x, np.nan_to_num(mean), width=0.6, color=colors, alpha=0.75, label=ours)
    ax.errorbar(
        x,
        np.nan_to_num(mean),
        yerr=_ci_err(df),
        fmt="none",
        ecolor="k",
        capsize=5,
        lw=1.2,
        label="ours: 95% CI",
    )
    _seed_dots(ax, x, df, 0.12, "ours: per seed")
    ax.plot(
        x,
        df["paper"].to_numpy(dtype=float),
        "D",
        color="k",
        ms=7,
        ls="none",
        label="paper (Table 4)",
        zorder=5,
    )
    position = dict(zip(df["experiment"], x, strict=True)) if "experiment" in df else {}
    for (eps, rows), marker in zip(epsilon_greedy.groupby("epsilon"), itertools.cycle("^v<>")):
        rows = rows[rows["experiment"].isin(list(position))]
        ax.plot(
            rows["experiment"].map(position),
            rows["mean"],
            marker,
            mfc="w",
            mec="k",
            ms=8,
            ls="none",
            label=f"ours: epsilon {eps:g}, mean",
            zorder=6,
        )
    for xi, m in zip(x, mean, strict=True):
        if math.isfinite(m):
            ax.annotate(
                f"{m:.3f}", (xi, m), xytext=(-14, 3), textcoords="offset points", ha="right", fontsize=8
            )
    ax.set_xticks(x, [textwrap.fill(str(s), 18) for s in names])
    ax.set(
        ylim=(-0.015, 1.05),
        ylabel="success rate (successful / test episodes)",
        title="Table 4 (reproduced): success rate of two robots (bars: greedy)",
    )
    ax.grid(axis="y", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    bar = labels.index(ours)
    handles[bar] = Patch(facecolor="0.6", alpha=0.75)  # the bars have one colour per method
    ax.legend(handles, labels, loc="upper left")
    return _save(fig, stem)


def fig_noise(table5_df: pd.DataFrame, stem: str | Path) -> tuple[Path, Path]:
    """Table 5 as curves: success rate against the action-noise sigma of eq. 8 of each evaluation in the
    table (``multi_region_reuse``, and ``q_single_each`` beside it), mean over seeds with its bootstrap CI
    band, the seeds as dots and the paper's curve."""
    df = table5_df.sort_values("sigma").reset_index(drop=True)
    if "experiment" not in df:  # tables written before Table 5 had an experiment column
        df["experiment"] = pv.TABLE5_EXPERIMENT

    fig, ax = plt.subplots(figsize=(7.5, 4.8), layout="constrained")
    all_sigmas = set(df["sigma"].astype(float))
    step = np.min(np.diff(sorted(all_sigmas))) if len(all_sigmas) > 1 else 1.0
    for k, (experiment, rows) in enumerate(df.groupby("experiment", sort=False)):
        rows = rows.reset_index(drop=True)
        sigma = rows["sigma"].to_numpy(dtype=float)
        color = COLORS.get(experiment, "tab:blue")
        name = pv.LABELS.get(experiment, experiment)
        low, high = rows["ci_low"].to_numpy(dtype=float), rows["ci_high"].to_numpy(dtype=float)
        ok = np.isfinite(low) & np.isfinite(high)
        if ok.any():
            ax.fill_between(sigma, low, high, where=ok, color=color, alpha=0.2, lw=0, label=f"{name}: 95% CI")
        ax.plot(sigma, rows["mean"].to_numpy(dtype=float), "o-", color=color, lw=1.8,
                label=f"{name}: mean over {seeds_phrase(_seed_count(rows))}")  # fmt: skip
        _seed_dots(ax, sigma, rows, 0.06 * step, "ours: per seed" if k == 0 else None)
    paper = pd.Series(pv.TABLE5)
    ax.plot(paper.index, paper.to_numpy(), "D--", color="k", ms=6, lw=1.2, label="paper (Table 5)")
    ax.set(
        xlabel=SIGMA_LABEL,
        ylabel="success rate (successful / test episodes)",
        ylim=(-0.02, 1.02),
        title="Table 5 (reproduced): success rate under action noise",
    )
    ax.set_xticks(sorted(all_sigmas | set(paper.index)))
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, stem)


def fig7_sample_paths(
    runs: Sequence[Sequence], stem: str | Path, footprint_every: int = 10
) -> tuple[Path, Path]:
    """Figure 7: evaluation episodes drawn top-down, one panel each: the walls, the goal, the pallet's
    footprint every ``footprint_every`` steps, and the paths of the robots and the pallet.

    ``runs``: for each run, its episodes as :class:`paper_repro.run.record.Trajectory` objects (poses of
    every step). One run's episodes fill two columns; several runs are a row each, so that a column holds
    the same test start of every run.
    """
    from paper_repro import rules

    if not runs or not all(runs):
        raise ValueError("fig7_sample_paths: every run needs at least one trajectory")
    if len(runs) == 1:
        n = len(runs[0])
        cols, rows, panel = min(n, 2), math.ceil(n / 2), (6.2, 5.2)
        panels = list(runs[0])
    else:
        cols, rows, panel = max(len(run) for run in runs), len(runs), (4.6, 4.0)
        panels = [run[k] if k < len(run) else None for run in runs for k in range(cols)]
    fig, axes = plt.subplots(
        rows, cols, figsize=(panel[0] * cols, panel[1] * rows), squeeze=False, constrained_layout=True
    )
    (x0, x1), (y0, y1) = rules.ARENA_X, rules.ARENA_Y
    robot_colors = ("tab:blue", "tab:red", "tab:purple", "tab:cyan")
    for ax, trajectory in zip(axes.flat, panels, strict=False):
        if trajectory is None:
            ax.axis("off")
            continue
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.2", lw=2.5)
        ax.add_patch(
            plt.Circle(tuple(rules.GOAL), rules.D_SUCCESS, color="tab:green", alpha=0.35, label="goal")
        )
        pallet = trajectory.pallet_pose
        for t in range(0, len(pallet), footprint_every):
            corners = rules.pallet_corners(pallet[t])
            shade = 0.25 + 0.6 * t / max(len(pallet) - 1, 1)
            ax.fill(corners[:, 0], corners[:, 1], color=(0.72, 0.53, 0.3), alpha=0.12, lw=0)
            ax.plot(*np.vstack([corners, corners[:1]]).T, color=(0.72, 0.53, 0.3), alpha=shade, lw=0.6)
        ax.plot(pallet[:, 0], pallet[:, 1], color="saddlebrown", lw=2, label="pallet")
        for r in range(trajectory.robot_poses.shape[1]):
            path = trajectory.robot_poses[:, r]
            color = robot_colors[r % len(robot_colors)]
            ax.plot(path[:, 0], path[:, 1], color=color, lw=1.2, label=f"robot {r + 1}")
            ax.plot(*path[0, :2], "o", color=color, ms=6)
            ax.plot(*path[-1, :2], "s", color=color, ms=6)
        outcome = "success" if trajectory.success else "failure"
        title = f"episode {trajectory.episode}: {outcome} after {len(trajectory.reward)} steps"
        ax.set_title(title if len(runs) == 1 else f"{trajectory.experiment}\n{title}")
        ax.set(
            xlim=(x0 - 0.3, x1 + 0.3),
            ylim=(y0 - 0.3, y1 + 0.3),
            xlabel="x [m]",
            ylabel="y [m]",
            aspect="equal",
        )
        ax.grid(True, lw=0.3, alpha=0.5)
    for ax in axes.flat[len(panels) :]:
        ax.axis("off")
    axes.flat[0].legend(loc="upper left", fontsize=8)
    names = " and ".join(f"{run[0].experiment} (seed {run[0].seed})" for run in runs)
    fig.suptitle(
        f"Sample paths of {names}; circles: start, squares: end, "
        f"pallet footprint every {footprint_every} steps"
    )
    return _save(fig, stem)


# one colour per kind of run of report.MANY_ROBOT_METHODS: no two kinds share one
MANY_ROBOT_COLOURS = (
    "tab:olive",
    "tab:red",
    "tab:blue",
    "tab:cyan",
    "tab:brown",
    "tab:green",
    "tab:purple",
    "tab:orange",
    "tab:pink",
)


def fig_many_robots(points: pd.DataFrame, stem: str | Path) -> tuple[Path, Path]:
    """Greedy success against the number of robots (1-4), one line per method: ``points`` has a row per
    evaluation (``kind``, ``fewer_updates``, ``method``, ``num_robots``, ``seed``, ``success_rate``,
    ``episodes``). A colour per kind of run, its runs with fewer updates dotted. Each point is the mean
    over its seeds with the percentile-bootstrap 95% interval over them; where a method has one seed at an
    N, the Wilson 95% interval over its test episodes (dashed), and the seeds as dots."""
    fig, ax = plt.subplots(figsize=(7.5, 6.0), layout="constrained")
    methods = list(dict.fromkeys(points["method"]))
    offsets = np.linspace(-0.15, 0.15, len(methods)) if len(methods) > 1 else np.zeros(1)
    colours = dict(zip(dict.fromkeys(points["kind"]), itertools.cycle(MANY_ROBOT_COLOURS), strict=False))
    for (method, rows), dx in zip(points.groupby("method", sort=False), offsets, strict=True):
        color = colours[rows["kind"].iloc[0]]
        line = ":" if rows["fewer_updates"].iloc[0] else "-"
        by_n = rows.groupby("num_robots")
        n = np.array(sorted(by_n.groups), dtype=float)
        means, lows, highs, single = [], [], [], []
        for k in n:
            group = by_n.get_group(int(k))
            rates = group["success_rate"].to_list()
            mean, low, high = mean_ci(rates)
            if len(rates) == 1:
                low, high = wilson_interval(rates[0], int(group["episodes"].iloc[0]))
            means.append(mean), lows.append(low), highs.append(high), single.append(len(rates) == 1)
            ax.plot(np.full(len(rates), k + dx), rates, "o", ms=3.5, mfc="white", mec=color, ls="none")
        means, lows, highs = (np.array(v) for v in (means, lows, highs))
        ax.plot(n + dx, means, line, marker="D", ms=6, color=color, label=method)
        for k, m, lo, hi, one in zip(n, means, lows, highs, single, strict=True):
            ax.errorbar(k + dx, m, yerr=[[m - lo], [hi - m]], color=color, capsize=4, lw=1.1, ls="none")
            if one:
                ax.plot([k + dx] * 2, [lo, hi], ls="--", color="white", lw=0.8)
    ax.set_xticks([1, 2, 3, 4])
    ax.set(
        xlabel="robots N (each on the pallet that N - 1 robots cannot move)",
        ylabel="greedy success rate (200 test starts)",
        ylim=(-0.02, 1.02),
        title="Success against the number of robots (final networks)",
    )
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncols=2, fontsize=8)  # below the axes: no point hidden
    return _save(fig, stem)
