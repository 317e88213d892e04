"""The committed runs under data/reference/: every stored experiment loads with the strict
``Experiment.from_dict`` (a stored run is never completed with today's defaults), and no stored file
holds an absolute path (a run directory moves with its project)."""

import json
import re
from pathlib import Path

import torch

from paper_repro.config import Experiment, load_config, resolve

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "data" / "reference"
TEXT_SUFFIXES = {".json", ".csv", ".tsv", ".md", ".txt", ".log"}
# an absolute path of a machine: /work/..., /root/..., /tmp/..., /home/..., and the like
ABSOLUTE = re.compile(r"(?<![\w.~-])/(?:work|root|tmp|home|Users|mnt|scratch|opt|var|usr)/")


def test_every_stored_experiment_loads_strictly() -> None:
    loaded = 0
    for path in sorted(REFERENCE.rglob("config.json")):
        stored = json.loads(path.read_text())
        if "experiment" in stored:
            Experiment.from_dict(stored["experiment"], where=str(path.relative_to(ROOT)))
            loaded += 1
    for path in sorted(REFERENCE.rglob("*.pt")):
        stored = torch.load(path, map_location="cpu", weights_only=True)
        Experiment.from_dict(stored["experiment"], where=str(path.relative_to(ROOT)))
        loaded += 1
    assert loaded > 100


def test_no_stored_file_holds_an_absolute_path() -> None:
    found = []
    files = [p for p in sorted(REFERENCE.rglob("*")) if p.is_file() and p.suffix in TEXT_SUFFIXES]
    assert len(files) > 100
    for path in files:
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
            if ABSOLUTE.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:120]}")
    assert found == [], "absolute paths (store them relative to the project root):\n" + "\n".join(found)


# Runs made under defaults older than config/before_issue25.yaml (Table 2's gamma 0.999 with one-step
# returns, or DQfD's margin 0.8 before it became 0.05): their config.json is the only record of them.
OLDER_DEFAULTS = {
    "heavy_pallet_scene/single_region/seed0",
    "heavy_pallet_scene/single_region_gamma0.95/seed0",
    "multi_region_conservative/seed0",
    "multi_region_reuse_conservative/seed0",
    "multi_region_reuse_conservative/seed1",
    "multi_reuse_conservative/seed0",
    "screening/multi_region_reuse/seed0",
    "screening/multi_region_reuse/seed1",
}


def test_every_stored_run_resolves_as_it_ran() -> None:
    """Each committed run's experiment, by its name, resolves to what its config.json records: under
    today's config/extensions.yaml, or for a run made before issue 25 moved the calibrated default under
    config/before_issue25.yaml (so either retrains it)."""
    configs = [load_config(ROOT / "config" / name) for name in ("extensions.yaml", "before_issue25.yaml")]
    mismatched, resolved = [], 0
    for path in sorted(REFERENCE.rglob("config.json")):
        stored = json.loads(path.read_text())["experiment"]
        run = str(path.parent.relative_to(REFERENCE))
        if any(resolve(c, stored["name"]).to_dict() == stored for c in configs):
            resolved += 1
        elif run not in OLDER_DEFAULTS:
            mismatched.append(run)
    assert mismatched == [] and resolved > 80
