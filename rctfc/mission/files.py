"""Where the shipped missions (mission/*.yaml, .plan, .waypoints) are, so that `rctfc compare` and
`rctfc fly mission/paper_sine.yaml` work from any folder.

A source checkout (also an editable install) reads them from the repository's `mission/`; an
installed wheel carries them as data files in `<prefix>/share/rctfc/mission/` (pyproject.toml).
"""

from __future__ import annotations

import sys
from pathlib import Path

SUFFIXES = (".yaml", ".plan", ".waypoints")


def shipped_dir() -> Path | None:
    source = Path(__file__).resolve().parents[2] / "mission"
    for d in (source, Path(sys.prefix) / "share" / "rctfc" / "mission"):
        if d.is_dir():
            return d
    return None


def find_mission(arg: str) -> str:
    """`arg` itself if it names an existing file; else the shipped mission of that file name (`paper_sine`,
    `paper_sine.yaml` or `mission/paper_sine.yaml` from another folder); else `arg` unchanged, for the
    loader to report as missing."""
    p = Path(arg)
    if p.exists():
        return arg
    d = shipped_dir()
    if d is None:
        return arg
    names = [p.name] if p.suffix in SUFFIXES else [p.name + s for s in SUFFIXES]
    for name in names:
        if (d / name).is_file():
            return str(d / name)
    return arg
