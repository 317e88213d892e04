"""What each table of the workflow holds: the config's ``workflow.tables`` (config/extensions.yaml), the one
place that names the experiments of Tables 3-5, their rows beyond the paper and the remedies. The workflow
(workflow/rules/common.smk), the report, the figures and the generated blocks of docs/ read it from here."""

from __future__ import annotations

from dataclasses import dataclass

Q_SINGLE_EACH = "q_single_each"  # the baseline: each seed's Q_single on each of two robots, untrained
SINGLE_ON_HEAVY = "single_region_heavy"  # the premise of Sec. 7.3: one robot's Q_single on the heavy pallet


@dataclass(frozen=True)
class Tables:
    """The experiments of each table, in the order the tables print them."""

    table3: tuple[str, ...]
    """Table 3's two columns, the paper's (no curriculum, region growing; Fig. 5)."""
    table3_beyond: tuple[str, ...]
    """One-robot rows beyond the paper, every seed."""
    table3_as_written: tuple[str, ...]
    """Table 3's experiments with eq. 4 and Table 2 exactly as written, every seed."""
    table4: tuple[str, ...]
    """Table 4's five methods, in the paper's order."""
    remedies: tuple[str, ...]
    """Region growing + reuse with a remedy (beyond the paper): rows of Tables 4 and 5, every seed."""
    table4_as_written: tuple[str, ...]
    """Table 4's methods as written, beside it (the workflow's as_written_seeds only)."""
    table5: str
    """The experiment of Table 5's noise sweep (region growing + reuse)."""

    @property
    def table3_rows(self) -> tuple[str, ...]:
        return (*self.table3, *self.table3_beyond, *self.table3_as_written)

    @property
    def table4_rows(self) -> tuple[str, ...]:
        return (*self.table4, *self.remedies, *self.table4_as_written)

    @property
    def table5_rows(self) -> tuple[str, ...]:
        return (self.table5, *self.remedies)

    @property
    def fig6(self) -> tuple[str, ...]:
        """Fig. 6's curves: the four curriculum combinations of one Q_multi (not IQL), and the remedies."""
        return (*(e for e in self.table4 if e != "multi_iql"), *self.remedies)

    @property
    def beyond(self) -> tuple[str, ...]:
        """The experiments beyond the paper (a reference rebuild may lack their runs)."""
        return (*self.table3_beyond, *self.remedies, *self.table3_as_written, *self.table4_as_written)


def tables_of(config: dict) -> Tables:
    """The tables of a resolved workflow config (``config["workflow"]["tables"]``)."""
    t = config["workflow"]["tables"]
    lists = {key: tuple(value) for key, value in t.items() if key != "table5"}
    return Tables(table5=t["table5"], **lists)


@dataclass(frozen=True)
class Screen:
    """A named screen (config ``screening.screens``): experiments beyond the tables, each on its seeds,
    resolved on the default they were screened on: ``screening.default`` (``config.screened_config``), or
    the config's own (``on_current_default``)."""

    name: str
    directory: str
    """Its directory: data/reference/{directory} (the committed runs), data/screens/{directory} (trained)."""
    seeds: dict[str, tuple[int, ...]]
    """Each experiment's seeds, in the config's order."""
    on_current_default: bool = False
    """Its experiments resolve on the config's own default, a policy-reuse run's Q_single is the
    workflow's run of its q_single_source, and its two-robot runs face the workflow's pair."""
    noise: tuple[float, ...] = ()
    """Eq. 8 sigmas its runs are also evaluated at, greedy (beside greedy and eval_epsilons)."""


def screens_of(config: dict) -> dict[str, Screen]:
    """The screens of a config, by name (none without a ``screening`` section)."""
    screens = (config.get("screening") or {}).get("screens") or {}
    return {
        name: Screen(
            name,
            s["dir"],
            {e["name"]: tuple(e["seeds"]) for e in s["experiments"]},
            s.get("on_current_default", False),
            tuple(s.get("noise", ())),
        )
        for name, s in screens.items()
    }
