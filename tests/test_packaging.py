"""Packaging: pyproject.toml declares every direct dependency with a range that holds environment.txt's
pin, and the console script runs."""

import shutil
import subprocess
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_every_pin_is_declared_with_a_range_that_holds_it() -> None:
    project = _project()
    extras = [r for extra in project["optional-dependencies"].values() for r in extra]
    declared = {canonicalize_name(r.name): r for r in map(Requirement, [*project["dependencies"], *extras])}
    pins = [
        Requirement(line.split("#")[0].strip())
        for line in (ROOT / "environment.txt").read_text().splitlines()
        if line.split("#")[0].strip() and not line.startswith("-e")
    ]
    assert len(pins) >= 15
    for pin in pins:
        (version,) = [spec.version for spec in pin.specifier]  # an exact pin
        requirement = declared.get(canonicalize_name(pin.name))
        assert requirement is not None, f"{pin.name} is pinned in environment.txt but not in pyproject.toml"
        assert requirement.specifier.contains(version), f"{pin} is outside pyproject's {requirement}"
    runtime = {canonicalize_name(Requirement(r).name) for r in project["dependencies"]}
    assert {"torch", "mujoco", "dm-control", "numpy", "pandas", "tabulate"} <= runtime


def test_console_script_runs() -> None:
    script = shutil.which("paper-repro")
    assert script is not None, "paper-repro is not on PATH: pip install -e . creates it"
    result = subprocess.run([script, "train", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "--experiment" in result.stdout
