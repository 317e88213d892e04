"""README.md and docs/: every generated block is what `python -m paper_repro report docs` rebuilds from
data/reference, no result number in prose comes from nowhere, and every relative link resolves."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from paper_repro.report import docs

ROOT = Path(__file__).resolve().parent.parent
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_report_docs_check_passes_on_the_committed_docs():
    result = subprocess.run(
        [sys.executable, "-m", "paper_repro", "report", "docs", "--check", "--root", str(ROOT)],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr


def test_check_names_a_stale_block_and_writes_nothing(tmp_path):
    page = tmp_path / "docs" / "page.md"
    page.parent.mkdir()
    (tmp_path / "README.md").write_text("# readme\n")
    text = "# page\n\n<!-- generated: table4 -->\n| stale |\n<!-- end: table4 -->\n\nIt reached 0.999.\n"
    page.write_text(text)
    for path in ("config", "data"):
        (tmp_path / path).symlink_to(ROOT / path)
    problems = docs.update_docs(tmp_path, check=True)
    assert "docs/page.md: block 'table4' differs from the committed runs" in problems
    assert "docs/page.md: 0.999 in the prose is in none of its generated blocks" in problems
    assert page.read_text() == text  # --check writes nothing
    docs.update_docs(tmp_path)
    rebuilt = page.read_text()
    assert docs.blocks(ROOT)["table4"]() in rebuilt and "| stale |" not in rebuilt


def test_a_block_without_a_builder_is_an_error_naming_it(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("<!-- generated: no_such_block -->\n<!-- end: no_such_block -->\n")
    for path in ("config", "data"):
        (tmp_path / path).symlink_to(ROOT / path)
    with pytest.raises(ValueError, match="README.md: no builder for the generated block 'no_such_block'"):
        docs.update_docs(tmp_path, check=True)


def test_prose_numbers_must_be_in_a_block_of_the_same_page():
    text = "0.727 here\n<!-- generated: x -->\n| 0.727 |\n<!-- end: x -->\n0.660 there, 17.61 h, 1.26 x\n"
    assert docs.unsourced_numbers(text) == ["0.660"]


@pytest.mark.parametrize("page", docs.pages(ROOT), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve_inside_the_repository(page):
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        resolved = (page.parent / target).resolve()
        assert resolved.is_relative_to(ROOT), f"{page.name} links outside the repository: {target}"
        assert resolved.exists(), f"{page.name} links a missing file: {target}"


@pytest.mark.parametrize("page", docs.pages(ROOT), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_page_is_too_long(page):
    """A map, not a notebook: README.md at most 170 lines, each page of docs/ at most 300."""
    limit = 170 if page == ROOT / "README.md" else 300
    assert len(page.read_text().splitlines()) <= limit


def test_decisions_are_named_by_what_they_are_not_by_an_issue_number():
    """No issue numbers in the docs, the config, the code, the workflow or the tests: the repository has no
    tracker a reader could look one up in."""
    issue = re.compile(r"\b[Ii]ssues?[ -]?#?\d+")
    files = [*docs.pages(ROOT), ROOT / "Snakefile"]
    for folder, pattern in (("config", "*"), ("paper_repro", "*.py"), ("tests", "*.py"), ("workflow", "*")):
        files += [path for path in (ROOT / folder).rglob(pattern) if path.is_file()]
    found = [
        f"{path.relative_to(ROOT)}:{n}"
        for path in files
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if issue.search(line)
    ]
    assert found == []
