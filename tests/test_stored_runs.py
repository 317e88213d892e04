"""The committed runs under data/reference/: every stored experiment loads with the strict
``Experiment.from_dict`` (a stored run is never completed with today's defaults), no stored file holds an
absolute path (a run directory moves with its project), and the directory keeps its budget: its size,
nothing executable, each network once, every per-episode table compressed (``paper_repro.run.store``)."""

import json
import lzma
import os
import re
from pathlib import Path

import torch

from paper_repro.config import Experiment, load_config, resolve, screened_config
from paper_repro.learn.policy import PRIOR_FROM, load_model
from paper_repro.run.store import is_per_episode_table

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "data" / "reference"
TEXT_SUFFIXES = {".json", ".csv", ".tsv", ".md", ".txt", ".log", ".xz"}  # .xz: a compressed .csv
BUDGET_BYTES = 80_000_000  # data/reference, each symlink counted as its own size
ARCHIVE = REFERENCE / "archive"  # superseded defaults: their small files (data/reference/archive/README.md)
# an absolute path of a machine: /work/..., /root/..., /tmp/..., /home/..., and the like
ABSOLUTE = re.compile(r"(?<![\w.~-])/(?:work|root|tmp|home|Users|mnt|scratch|opt|var|usr)/")


def test_every_stored_experiment_loads_strictly() -> None:
    loaded = 0
    for path in sorted(REFERENCE.rglob("config.json")):
        stored = json.loads(path.read_text())
        if "experiment" in stored:
            Experiment.from_dict(stored["experiment"], where=str(path.relative_to(ROOT)))
            loaded += 1
    for path in sorted(p for p in REFERENCE.rglob("*.pt") if not p.is_symlink()):
        stored = torch.load(path, map_location="cpu", weights_only=True)
        Experiment.from_dict(stored["experiment"], where=str(path.relative_to(ROOT)))
        loaded += 1
    assert loaded > 100


def test_no_stored_file_holds_an_absolute_path() -> None:
    found = []
    files = [p for p in sorted(REFERENCE.rglob("*")) if p.is_file() and p.suffix in TEXT_SUFFIXES]
    assert len(files) > 100
    for path in files:
        data = lzma.decompress(path.read_bytes()) if path.suffix == ".xz" else path.read_bytes()
        for number, line in enumerate(data.decode(errors="replace").splitlines(), start=1):
            if ABSOLUTE.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:120]}")
    assert found == [], "absolute paths (store them relative to the project root):\n" + "\n".join(found)


# Runs made under defaults older than the calibrated default that preceded today's (Table 2's gamma 0.999
# with one-step returns, or DQfD's margin 0.8 before it became 0.05): their config.json is the only record.
OLDER_DEFAULTS = {
    "heavy_pallet_scene/single_region/seed0",
    "heavy_pallet_scene/single_region_gamma0.95/seed0",
    "screening/multi_region_reuse/seed0",
    "screening/multi_region_reuse/seed1",
}


def test_every_stored_run_resolves_as_it_ran() -> None:
    """Each committed run's experiment, by its name, resolves to what its config.json records: under
    today's config/extensions.yaml, or for a run made under the calibrated default that preceded it (the
    screenings) under that default (so either retrains it). The archives' runs are left to the commit that
    holds their config."""
    today = load_config(ROOT / "config" / "extensions.yaml")
    configs = [today, screened_config(today)]  # the screens' default: config screening.default
    mismatched, resolved = [], 0
    for path in sorted(REFERENCE.rglob("config.json")):
        if path.is_relative_to(ARCHIVE):
            continue
        stored = json.loads(path.read_text())["experiment"]
        run = str(path.parent.relative_to(REFERENCE))
        if any(resolve(c, stored["name"]).to_dict() == stored for c in configs):
            resolved += 1
        elif run not in OLDER_DEFAULTS:
            mismatched.append(run)
    assert mismatched == [] and resolved > 80


def _stored() -> list[Path]:
    """Every file and symlink under data/reference."""
    return sorted(p for p in REFERENCE.rglob("*") if p.is_symlink() or p.is_file())


def test_data_reference_keeps_its_budget() -> None:
    """At most BUDGET_BYTES in all, a symlink counted as its own size (not its target's)."""
    total = sum(os.lstat(path).st_size for path in _stored())
    assert total <= BUDGET_BYTES, f"data/reference holds {total / 1e6:.1f} MB > {BUDGET_BYTES / 1e6:.0f} MB"


def test_nothing_under_data_is_executable() -> None:
    """No script under data/: a record of how something was run is quoted in a README instead."""
    scripts = sorted(
        str(path.relative_to(ROOT)) for path in (ROOT / "data").rglob("*") if path.suffix in (".py", ".sh")
    )
    assert scripts == []


def test_each_model_pt_is_a_file_or_a_symlink_to_a_sibling() -> None:
    """model.pt names the network file it is (model_last.pt or model_best.pt, each stored once) or, where
    it equals neither, is the file itself."""
    models = sorted(REFERENCE.rglob("model.pt"))
    assert len(models) > 80
    for path in models:
        if path.is_symlink():
            target = os.readlink(path)
            assert "/" not in target and (path.parent / target).is_file(), f"{path} -> {target}"
        else:
            assert path.is_file(), path


def test_each_stored_residual_model_names_a_stored_q_single_that_is_its_prior() -> None:
    """A residual Q_multi's model file names the committed Q_single it was trained on (inside
    data/reference, relative to itself) instead of holding its weights again, and loads from it (the
    weights' digest checked)."""
    named = 0
    for path in sorted(p for p in REFERENCE.rglob("*.pt") if not p.is_symlink()):
        stored = torch.load(path, map_location="cpu", weights_only=True)
        assert ("prior" in stored) == (PRIOR_FROM in stored), f"{path} holds its prior's weights again"
        if PRIOR_FROM in stored:
            assert (path.parent / stored[PRIOR_FROM]).resolve().is_relative_to(REFERENCE), path
            load_model(path)
            named += 1
    assert named >= 21


def test_every_stored_per_episode_table_is_compressed() -> None:
    """episodes.csv, updates.csv and each evaluation's per-episode CSV are stored as NAME.csv.xz (evals.csv,
    the small validation log, stays as it is)."""
    plain = [str(p.relative_to(ROOT)) for p in REFERENCE.rglob("*.csv") if is_per_episode_table(p)]
    assert plain == []
    assert len(list(REFERENCE.rglob("episodes.csv.xz"))) > 80
