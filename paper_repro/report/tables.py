"""Tables 3-5 of the paper from our evaluation JSONs: per-seed values, mean, bootstrap CI, paper value.

Inputs are explicit lists of ``data/eval/{experiment}/seed{seed}_noise{sigma}.json`` paths (the workflow
passes them; nothing here globs the disk). Every table is a long DataFrame with a RangeIndex and the
columns ``<key columns>, seed0, seed0_wilson_low, seed0_wilson_high, seed1, ..., n_seeds, mean, ci_low,
ci_high, paper, paper_inside``, where ``seed<k>_wilson_*`` is the seed's 95% Wilson interval over its test
episodes (success-rate rows; NaN for the other metrics), ``n_seeds`` counts the seeds with a finite value
(``mean_steps_success`` is null for a seed without a success), the interval is
:func:`paper_repro.report.stats.mean_ci` and ``paper_inside`` is True/False, or None where there is no
interval (one seed). The markdown form writes each seed's Wilson interval beside its value.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from paper_repro.report import paper_values as pv
from paper_repro.report.stats import (
    CI_METHOD,
    CONFIDENCE,
    N_RESAMPLES,
    mean_ci,
    paper_inside,
    seeds_phrase,
    wilson_interval,
)

STAT_COLUMNS = ["n_seeds", "mean", "ci_low", "ci_high", "paper", "paper_inside"]
_SEED_COLUMN = re.compile(r"^seed(\d+)$")
_WILSON = ("_wilson_low", "_wilson_high")  # suffixes of a seed column's Wilson interval columns
_SEED_IN_NAME = re.compile(r"seed(\d+)")


def load_eval(path: str | Path) -> dict:
    """One evaluation summary (``data/eval/{experiment}/seed{seed}_noise{sigma}.json``); ``seed`` is taken
    from the file name when the JSON lacks it."""
    path = Path(path)
    summary = json.loads(path.read_text())
    if summary.get("seed") is None:
        match = _SEED_IN_NAME.search(path.name)
        if match is None:
            raise ValueError(f"{path}: no 'seed' key and no seed<N> in the file name")
        summary["seed"] = int(match.group(1))
    summary["seed"] = int(summary["seed"])
    return summary


def evaluation_of(summary: dict) -> str | None:
    """What the tables call an evaluation: its ``evaluation`` name (``evaluate --name``), else the
    experiment it evaluated (files written before the name existed)."""
    return summary.get("evaluation") or summary.get("experiment")


def seed_columns(df: pd.DataFrame) -> list[str]:
    """The per-seed columns (``seed0``, ``seed1``, ...) of a table, in seed order."""
    cols = [c for c in df.columns if _SEED_COLUMN.match(str(c))]
    return sorted(cols, key=lambda c: int(_SEED_COLUMN.match(str(c)).group(1)))


def _by_seed(
    paths: Sequence[str | Path], experiment: str | None = None, sigma: float | None = None
) -> dict[int, dict]:
    """Summaries keyed by seed; checks that each file belongs to ``experiment`` / ``sigma``."""
    out: dict[int, dict] = {}
    for path in paths:
        summary = load_eval(path)
        got = evaluation_of(summary)
        if experiment is not None and got is not None and got != experiment:
            raise ValueError(f"{path} is an evaluation of {got!r}, listed under {experiment!r}")
        noise = summary.get("noise")
        if sigma is not None and noise is not None and not math.isclose(float(noise), float(sigma)):
            raise ValueError(f"{path} was evaluated at noise {noise}, listed under sigma {sigma}")
        if summary["seed"] in out:
            raise ValueError(f"seed {summary['seed']} appears twice ({path})")
        out[summary["seed"]] = summary
    return out


def _value(summary: dict, metric: str) -> float:
    value = summary.get(metric)
    return math.nan if value is None else float(value)


def _episodes(by_seed: Mapping[int, dict]) -> dict[int, int]:
    """Each seed's number of test episodes (the Wilson interval's n)."""
    return {s: int(summary["episodes"]) for s, summary in by_seed.items()}


def _stat_row(
    values: Mapping[int, float], paper: float | None, episodes: Mapping[int, int] | None = None
) -> dict:
    """Per-seed cells and the statistics of one table row; with ``episodes`` (a success rate's test
    episodes per seed) each seed's Wilson interval."""
    mean, low, high = mean_ci(list(values.values()))
    row: dict = {}
    for s in sorted(values):
        row[f"seed{s}"] = values[s]
        wilson = wilson_interval(values[s], episodes[s]) if episodes is not None else (math.nan, math.nan)
        row.update({f"seed{s}{suffix}": bound for suffix, bound in zip(_WILSON, wilson, strict=True)})
    row["n_seeds"] = int(np.isfinite(np.array(list(values.values()), dtype=float)).sum())
    row.update(
        mean=mean,
        ci_low=low,
        ci_high=high,
        paper=math.nan if paper is None else float(paper),
        paper_inside=paper_inside(paper, low, high),
    )
    return row


def _frame(rows: list[dict], key_columns: list[str], caption: str) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    seeds = sorted(
        {c for r in rows for c in r if _SEED_COLUMN.match(c)}, key=lambda c: int(c.removeprefix("seed"))
    )
    seed_cells = [c for seed in seeds for c in (seed, *(seed + suffix for suffix in _WILSON))]
    df = df.reindex(columns=[*key_columns, *seed_cells, *STAT_COLUMNS])
    df["paper_inside"] = df["paper_inside"].astype(object).where(df["paper_inside"].notna(), None)
    df.attrs["caption"] = caption
    return df


def _ordered(keys: Sequence[str], known: Sequence[str], table: str) -> list[str]:
    unknown = [k for k in keys if k not in known]
    if unknown:
        raise ValueError(f"{table} has no experiment(s) {unknown}; expected some of {list(known)}")
    return [k for k in known if k in keys]


def _by_epsilon(paths: Sequence[str | Path]) -> dict[float, list[str | Path]]:
    """Evaluation files grouped by the epsilon they were evaluated with (0: greedy)."""
    groups: dict[float, list[str | Path]] = {}
    for path in paths:
        groups.setdefault(float(load_eval(path).get("epsilon") or 0.0), []).append(path)
    return dict(sorted(groups.items()))


def table3(evals: Mapping[str, Sequence[str | Path]]) -> pd.DataFrame:
    """Table 3 (single robot, Sec. 7.2): one row per (metric, experiment, evaluation epsilon) for
    ``single_none``, ``single_region`` and their ``*_paper_as_written`` variants; metrics success_rate,
    mean_pallet_distance, mean_robot_distance [m] and mean_steps_success, in the paper's order; greedy
    (epsilon 0) before any epsilon-greedy evaluation of the same runs."""
    experiments = _ordered(list(evals), list(pv.TABLE3), "Table 3")
    summaries = {
        (e, eps): _by_seed(paths, experiment=e)
        for e in experiments
        for eps, paths in _by_epsilon(evals[e]).items()
    }
    rows = []
    for metric in pv.TABLE3_METRICS:
        for (e, eps), by_seed in summaries.items():
            values = {s: _value(summary, metric) for s, summary in by_seed.items()}
            episodes = _episodes(by_seed) if metric == "success_rate" else None
            rows.append(
                {"metric": metric, "experiment": e, "method": pv.LABELS[e], "epsilon": eps}
                | _stat_row(values, pv.TABLE3[e][metric], episodes)
            )
    return _frame(
        rows,
        ["metric", "experiment", "method", "epsilon"],
        "Table 3. Single robot (Sec. 7.2); distances in m, steps averaged over successful episodes",
    )


def table4(evals: Mapping[str, Sequence[str | Path]]) -> pd.DataFrame:
    """Table 4 (two robots, Sec. 7.3): success rate of ``multi_iql``, ``multi_dqn``, ``multi_region``,
    ``multi_reuse`` and ``multi_region_reuse``, one row per (method, evaluation epsilon) in the paper's
    order, greedy (epsilon 0) first; then ours: the remedies of policy reuse (``pv.REMEDIES``, beside the
    paper's value of region growing + reuse), ``q_single_each`` (Q_single on each robot, no Q_multi: no
    paper value) and the ``*_paper_as_written`` variants (beside the paper's value of their method)."""
    experiments = _ordered(list(evals), list(pv.TABLE4_ROWS), "Table 4")
    rows = []
    for e in experiments:
        for eps, paths in _by_epsilon(evals[e]).items():
            by_seed = _by_seed(paths, experiment=e)
            values = {s: _value(summary, "success_rate") for s, summary in by_seed.items()}
            row = _stat_row(values, pv.TABLE4_PAPER.get(e), _episodes(by_seed))
            rows.append({"experiment": e, "method": pv.LABELS[e], "epsilon": eps} | row)
    return _frame(rows, ["experiment", "method", "epsilon"], "Table 4. Success rate of two robots (Sec. 7.3)")


def table5(evals: Mapping[str, Mapping[float, Sequence[str | Path]]]) -> pd.DataFrame:
    """Table 5 (action noise, Sec. 7.4): success rate at each eq. 8 noise level sigma of
    ``multi_region_reuse`` (the paper's row), of its remedies and of ``q_single_each`` (ours, beside it),
    one row per (experiment, sigma) in increasing sigma; ``paper`` (the paper's row, also beside each
    remedy) is NaN for a sigma the paper did not test and for ``q_single_each``."""
    rows = []
    for e in _ordered(list(evals), list(pv.TABLE5_ROWS), "Table 5"):
        for sigma in sorted(evals[e], key=float):
            by_seed = _by_seed(evals[e][sigma], experiment=e, sigma=float(sigma))
            values = {s: _value(summary, "success_rate") for s, summary in by_seed.items()}
            paper = pv.TABLE5.get(float(sigma)) if e == pv.TABLE5_EXPERIMENT or e in pv.REMEDIES else None
            row = _stat_row(values, paper, _episodes(by_seed))
            rows.append({"experiment": e, "sigma": float(sigma)} | row)
    return _frame(rows, ["experiment", "sigma"], "Table 5. Success rate under action noise sigma (eq. 8)")


def _fmt(value: object) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(value)
    if isinstance(value, float | np.floating):
        return f"{value:.3f}" if abs(value) < 10 else f"{value:.2f}"
    return str(value)


def caption(df: pd.DataFrame) -> str:
    """The one-line caption of a table: what the interval is and over how many seeds."""
    title = df.attrs.get("caption", "Table")
    n = df["n_seeds"].dropna().astype(int) if "n_seeds" in df else pd.Series(dtype=int)
    count = "no" if n.empty else (str(n.max()) if n.min() == n.max() else f"{n.min()}-{n.max()}")
    return (
        f"**{title}.** Per-seed values (a success rate with its {CONFIDENCE:.0%} Wilson interval over the "
        f"seed's test episodes), mean over {seeds_phrase(count)}, and [ci_low, ci_high] = "
        f"{CONFIDENCE:.0%} {CI_METHOD} bootstrap CI of the mean over seeds (scipy.stats.bootstrap, "
        f"{N_RESAMPLES} resamples; n/a with one seed); paper = the value the paper reports, "
        "paper_inside = paper value within the CI; each seed is evaluated on the same fixed test episodes."
    )


def markdown(df: pd.DataFrame, caption_text: str | None = None) -> str:
    """A table as ``stem.md`` holds it: a one-line caption (default :func:`caption`), a blank line and a
    GitHub-markdown table, each seed's value beside its Wilson interval."""
    text = df.astype(object).map(_fmt) if not df.empty else df.astype(str)
    for seed in seed_columns(df):  # "0.610 [0.541, 0.675]": the value and its Wilson interval in one cell
        low, high = (df[seed + suffix] for suffix in _WILSON)
        bounds = zip(low, high, strict=True)
        wilson = [f" [{lo:.3f}, {hi:.3f}]" if math.isfinite(lo) else "" for lo, hi in bounds]
        text[seed] = text[seed] + wilson
        text = text.drop(columns=[seed + suffix for suffix in _WILSON])
    if "sigma" in df and not df.empty:
        text["sigma"] = [f"{float(v):g}" for v in df["sigma"]]
        text = text.rename(columns={"sigma": "sigma (eq. 8)"})
    body = text.to_markdown(index=False, tablefmt="github", disable_numparse=True)
    return f"{caption_text or caption(df)}\n\n{body}\n"


def write_table(df: pd.DataFrame, stem: str | Path, caption_text: str | None = None) -> tuple[Path, Path]:
    """Writes ``stem.csv`` (raw numbers) and ``stem.md`` (:func:`markdown`); returns both paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = stem.with_name(stem.name + ".csv"), stem.with_name(stem.name + ".md")
    df.to_csv(csv_path, index=False)
    md_path.write_text(markdown(df, caption_text))
    return csv_path, md_path
