"""Analyses of an evaluated network, each replaying the fixed test starts exactly as ``evaluate`` does.

- ``anatomy``: why the failed episodes fail (a robot still, at a wall, how far it and the pallet went);
- ``stuck_q``: what a one-robot network believes where its robot is stuck (Q against eq. 7's returns);
- ``prior_scale``: the n-step TD error of each scale of a residual Q_multi's frozen prior P;
- ``pair_geometry``: where two robots driven by Q_single stand at the end of their failed episodes;
- ``cooperation``: where two robots push over each episode (which face, their relation, the goal line).

Each has a command (``python -m paper_repro anatomy|stuck-q|prior-scale|pair-geometry|cooperation``) that
writes its result with :func:`write_json`.
"""

from __future__ import annotations

import json
from pathlib import Path

from paper_repro.run.train import atomic_write


def write_json(path: str | Path, result: dict) -> Path:
    """``result`` as JSON into ``path`` (its folder made), replaced atomically; returns the path. Indented,
    but a top-level list of records (one per episode) holds each record on one line: the per-episode part
    takes a third less room (data/reference's budget) and a record still reads as a line of a table."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda tmp: tmp.write_text(json_text(result)))
    return path


def json_text(result: dict) -> str:
    """What :func:`write_json` writes (``json.loads`` of it equals ``result``)."""

    def value(item: object) -> str:
        if isinstance(item, list) and item and all(isinstance(record, dict) for record in item):
            return "[\n" + ",\n".join(f"    {json.dumps(record)}" for record in item) + "\n  ]"
        return json.dumps(item, indent=2).replace("\n", "\n  ")

    return "{\n" + ",\n".join(f"  {json.dumps(key)}: {value(item)}" for key, item in result.items()) + "\n}\n"
