"""No work-tracking words in the product: the code, docs and data say what a thing is.

A reader of the repository does not know which issue, session or pass of work made something, so
the product must not refer to them ("issue 14", "issue 13's sixth pass", "before-issue11", "this
session"). It names the capability ("adaptive CoMC"), the file (``experiments/first-design.toml``)
or a date ("the safety rules of 2026-12-15") instead. SUMO's own bug numbers stay ("SUMO #12224").
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

AREAS = ("README.md", "docs", "src", "scenarios", "experiments", "scripts", "examples")
"""What is scanned: the product's text, every file in these folders (and the README)."""

WORK_TRACKING = re.compile(
    r"issue ?#?[0-9]"  # "issue 14", "issue #14", "issue14", "before-issue11"
    r"|before-issue"
    r"|this issue"
    r"|\bthe issue'?s\b"  # "the target"
    r"|issue'?s( [a-z]+)? (pass|check)"  # "issue's sixth pass", "the checks"
    r"|\bsessions?\b",  # "this session", "over two sessions"
    re.IGNORECASE,
)
"""Words that refer to the work that made the product rather than to the product."""

SUMO_BUG = re.compile(r"\bsumo(/sumo)?( issue)? ?#[0-9]+", re.IGNORECASE)
"""A citation of SUMO's own issue tracker ("SUMO #12224", "sumo #18031", "eclipse-sumo/sumo#4842")."""


def hits_in_line(line: str) -> list[str]:
    """The work-tracking words in one line of text, SUMO's bug citations left out."""
    return [m.group(0) for m in WORK_TRACKING.finditer(SUMO_BUG.sub("", line))]


def product_files(areas: tuple[str, ...] = AREAS) -> list[Path]:
    """The text files of the given areas (paths relative to the repository root).

    Files git knows (tracked, or new and not ignored); outside a git checkout, every file under
    the areas. Binary files (a NUL byte, or not UTF-8) are left out.
    """
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "--", *areas],
            cwd=ROOT,
            capture_output=True,
            check=True,
        ).stdout.decode()
        candidates = sorted({Path(p) for p in listed.split("\0") if p})
    except (OSError, subprocess.CalledProcessError):
        candidates = []
        for area in areas:
            path = ROOT / area
            found = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
            candidates += [p.relative_to(ROOT) for p in found]
    return [p for p in candidates if (ROOT / p).is_file() and read_text(ROOT / p) is not None]


def read_text(path: Path) -> str | None:
    """The file's text, or None for a binary file."""
    data = path.read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def work_tracking_hits(areas: tuple[str, ...] = AREAS) -> list[str]:
    """Every work-tracking word in the given areas, as ``file:line: text``."""
    found = []
    for rel in product_files(areas):
        text = read_text(ROOT / rel) or ""
        for number, line in enumerate(text.splitlines(), start=1):
            if hits_in_line(line):
                found.append(f"{rel.as_posix()}:{number}: {line.strip()}")
    return found


@pytest.mark.parametrize(
    ("line", "hit"),
    [
        ("Issue 14's figures", True),
        ("docs: issue 13's sixth pass: the paper batch", True),
        ("the controller before issue 11 (scenarios/before-issue11/)", True),
        ("against the model, the issue's checks", True),
        ("**The issue's target for 2C** cannot be met", True),
        ("measured at the start of this session", True),
        ("in seven timings over two sessions", True),
        ("see SUMO #12224", False),
        ("values far above 1 (6 in sumo #18031, #4842)", False),
        ("eclipse-sumo/sumo#4842 and SUMO issue #12224", False),
        ("an issue with the queue", False),
        ("the safety rules of 2026-12-15 (experiments/first-design.toml)", False),
        ("a session_id column", False),
    ],
)
def test_the_matcher(line: str, hit: bool) -> None:
    assert bool(hits_in_line(line)) is hit


def test_a_hit_names_file_line_and_text(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "notes.md").write_text("fine\nmade in issue 9\n")
    (tmp_path / "docs" / "blob.bin").write_bytes(b"issue 9\0")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert work_tracking_hits(("docs",)) == ["docs/notes.md:2: made in issue 9"]


def test_the_scan_sees_the_readme_and_the_docs() -> None:
    files = {p.as_posix() for p in product_files(("README.md", "docs"))}
    assert "README.md" in files
    assert "docs/architecture.md" in files


@pytest.mark.parametrize("area", AREAS)
def test_no_work_tracking_words(area: str) -> None:
    hits = work_tracking_hits((area,))
    assert not hits, (
        f"work-tracking words in {area} (say what the thing is: the capability, the file or a date):\n"
        + "\n".join(hits)
    )
