"""The committed runs under data/reference/: no stored file holds an absolute path (a run directory
moves with its project)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "data" / "reference"
TEXT_SUFFIXES = {".json", ".csv", ".tsv", ".md", ".txt", ".log"}
# an absolute path of a machine: /work/..., /root/..., /tmp/..., /home/..., and the like
ABSOLUTE = re.compile(r"(?<![\w.~-])/(?:work|root|tmp|home|Users|mnt|scratch|opt|var|usr)/")


def test_no_stored_file_holds_an_absolute_path() -> None:
    found = []
    files = [p for p in sorted(REFERENCE.rglob("*")) if p.is_file() and p.suffix in TEXT_SUFFIXES]
    assert len(files) > 100
    for path in files:
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
            if ABSOLUTE.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:120]}")
    assert found == [], "absolute paths (store them relative to the project root):\n" + "\n".join(found)
