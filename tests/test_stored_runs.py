"""The committed runs under data/reference/: every stored experiment loads with the strict
``Experiment.from_dict`` (a stored run is never completed with today's defaults), and no stored file
holds an absolute path (a run directory moves with its project)."""

import json
import re
from pathlib import Path

import torch

from paper_repro.config import Experiment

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
