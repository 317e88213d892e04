"""Analyses of an evaluated network, each replaying the fixed test starts exactly as ``evaluate`` does.

- ``anatomy``: why the failed episodes fail (a robot still, at a wall, how far it and the pallet went);
- ``stuck_q``: what a one-robot network believes where its robot is stuck (Q against eq. 7's returns);
- ``prior_scale``: the n-step TD error of each scale of a residual Q_multi's frozen prior P;
- ``pair_geometry``: where two robots driven by Q_single stand at the end of their failed episodes.

Each has a command (``python -m paper_repro anatomy|stuck-q|prior-scale|pair-geometry``) that writes its
result with :func:`write_json`.
"""

from __future__ import annotations

import json
from pathlib import Path

from paper_repro.run.train import atomic_write


def write_json(path: str | Path, result: dict) -> Path:
    """``result`` as indented JSON into ``path`` (its folder made), replaced atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(result, indent=2) + "\n"))
    return path
