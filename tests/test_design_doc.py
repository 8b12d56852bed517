"""docs/DESIGN.md holds the design decisions the code cites (issue 14, item 2): no tracked file cites the
notes that are not in the repository, and every citation of a DESIGN.md anchor names a real section."""

from __future__ import annotations

import re
import subprocess

from conftest import ROOT

DESIGN = ROOT / "docs" / "DESIGN.md"
OLD = re.compile(r"\bNOTE" + r"S\b")  # split so that this file does not cite it either


def tracked_text_files() -> list:
    try:
        names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        paths = [ROOT / n for n in names.split()]
    except (OSError, subprocess.CalledProcessError):  # not a git checkout: every file but the venv
        paths = [p for p in ROOT.rglob("*") if p.is_file() and ".venv" not in p.parts and ".git" not in p.parts]
    out = []
    for p in paths:
        try:
            out.append((p, p.read_text(encoding="utf-8")))
        except (UnicodeDecodeError, FileNotFoundError):
            pass  # binary (figures) or deleted in the work tree
    return out


def anchor(heading: str) -> str:
    """GitHub's heading anchor: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_no_tracked_file_cites_the_missing_notes():
    offenders = [f"{p.relative_to(ROOT)}:{text[:m.start()].count(chr(10)) + 1}"
                 for p, text in tracked_text_files() for m in OLD.finditer(text)]
    assert offenders == [], offenders


def test_every_design_citation_names_a_section():
    anchors = {anchor(m.group(1)) for m in re.finditer(r"^#+ (.+)$", DESIGN.read_text(), re.M)}
    cited = {(p.relative_to(ROOT), a) for p, text in tracked_text_files()
             for a in re.findall(r"DESIGN\.md#([\w\-]+)", text)}
    assert len(cited) > 20  # the code, YAMLs and docs do cite it
    missing = sorted(str(c) for c in cited if c[1] not in anchors)
    assert missing == [], missing


def test_the_decisions_are_numbered():
    headings = re.findall(r"^### (D\d+):", DESIGN.read_text(), re.M)
    assert headings == [f"D{i}" for i in range(1, len(headings) + 1)] and len(headings) >= 9
