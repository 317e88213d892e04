"""The package's layers (docs/architecture.md): nothing imports upwards. The learner (``paper_repro/learn``)
sits below the workflow-config layer ``paper_repro.config``: it takes its settings from
``learn.settings`` and reads only the layers under it."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "paper_repro"
LEARN_MAY_IMPORT = ("paper_repro.learn", "paper_repro.rules", "paper_repro.scene", "paper_repro.sim")


def _package_imports(path: Path, root: Path = PACKAGE.parent) -> list[tuple[int, str]]:
    """(line, module) of every import of a ``paper_repro`` module in ``path`` (a file under ``root``), at
    any depth (a function's own imports too); ``from paper_repro import x`` counts as ``paper_repro.x``, a
    relative import as the absolute module it names."""
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            modules = [f"{base}.{alias.name}" for alias in node.names] if base == "paper_repro" else [base]
            found += [(node.lineno, module) for module in modules]
    return [(line, m) for line, m in found if m == "paper_repro" or m.startswith("paper_repro.")]


def _within(module: str, layers: tuple[str, ...]) -> bool:
    return any(module == layer or module.startswith(f"{layer}.") for layer in layers)


def test_learn_imports_no_layer_above_it() -> None:
    """No module under paper_repro/learn imports paper_repro.config (or run, report, bench): only
    learn itself, rules, scene and sim."""
    upward = [
        f"{path.relative_to(PACKAGE.parent)}:{line} imports {module}"
        for path in sorted((PACKAGE / "learn").rglob("*.py"))
        for line, module in _package_imports(path)
        if not _within(module, LEARN_MAY_IMPORT)
    ]
    assert not upward, "upward imports: " + "; ".join(upward)


def test_the_import_check_sees_every_form(tmp_path: Path) -> None:
    """The check finds ``import``, ``from paper_repro import config``, a function's own import and a
    relative one (in a file laid out as paper_repro/learn/x.py)."""
    learn = tmp_path / "paper_repro" / "learn"
    learn.mkdir(parents=True)
    source = learn / "x.py"
    source.write_text(
        "import paper_repro.config\nfrom paper_repro import config, rules\n"
        "def f():\n    from ..config import Experiment\nfrom . import dqn\n"
    )
    assert sorted(_package_imports(source, root=tmp_path)) == [
        (1, "paper_repro.config"),
        (2, "paper_repro.config"),
        (2, "paper_repro.rules"),
        (4, "paper_repro.config"),
        (5, "paper_repro.learn"),
    ]
