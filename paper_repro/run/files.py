"""The files of a stored run: a per-episode table is ``NAME.csv`` while a run writes it and may be stored
compressed, ``NAME.csv.xz``, in ``data/reference`` (pandas reads either)."""

from __future__ import annotations

from pathlib import Path

COMPRESSED = ".xz"  # the suffix of a stored per-episode table (``run.store``: xz, LZMA at preset 9)
TRAIN_LOG = "train.log"  # the run's log (``run.train`` writes it, ``run.store`` stores it)


def run_file(run: str | Path, name: str) -> Path:
    """``run/name``, or ``run/name.xz`` where only the compressed copy is stored; a clear error naming
    both when neither exists."""
    path = Path(run) / name
    if path.exists():
        return path
    compressed = path.with_name(path.name + COMPRESSED)
    if compressed.exists():
        return compressed
    raise FileNotFoundError(f"{path} not found (nor {compressed.name})")


def has_run_file(run: str | Path, name: str) -> bool:
    """Whether ``run`` holds ``name`` or its compressed copy ``name.xz``."""
    path = Path(run) / name
    return path.exists() or path.with_name(path.name + COMPRESSED).exists()
