"""The files of a stored run: a per-episode table is ``NAME.csv`` while a run writes it and may be stored
compressed, ``NAME.csv.gz``, in ``data/reference`` (pandas reads either)."""

from __future__ import annotations

from pathlib import Path


def run_file(run: str | Path, name: str) -> Path:
    """``run/name``, or ``run/name.gz`` where only the compressed copy is stored; a clear error naming
    both when neither exists."""
    path = Path(run) / name
    if path.exists():
        return path
    compressed = path.with_name(path.name + ".gz")
    if compressed.exists():
        return compressed
    raise FileNotFoundError(f"{path} not found (nor {compressed.name})")


def has_run_file(run: str | Path, name: str) -> bool:
    """Whether ``run`` holds ``name`` or its compressed copy ``name.gz``."""
    path = Path(run) / name
    return path.exists() or path.with_name(path.name + ".gz").exists()
