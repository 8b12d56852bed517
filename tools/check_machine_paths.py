"""Fail when a tracked file names an absolute path of the machine it is checked on (run by `.ci/run`).

    python tools/check_machine_paths.py [REPO]

A path "of this machine" is one that starts with the repository's own folder, the home folder, the
interpreter's prefix, or a top-level folder that exists here but is not part of a standard Linux
file-system layout (for example a workspace mount). Standard locations (`/usr`, `/proc`, `/dev`,
`/tmp`, ...) are fine to name: every machine has them. Exit 1 with one `file:line: path` per hit.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

STANDARD_TOP = {"bin", "boot", "dev", "etc", "home", "root", "lib", "lib32", "lib64", "libx32", "media", "mnt", "opt",
                "proc", "run", "sbin", "srv", "sys", "tmp", "usr", "var", "lost+found"}
ABS_PATH = re.compile(r"(?<![\w.~$-])/(?:[\w.+-]+/)*[\w.+-]+")


def machine_roots(repo: Path) -> list[str]:
    """The absolute-path prefixes that belong to this machine (longest first)."""
    roots = {str(repo.resolve()), str(Path.home()), sys.prefix, sys.base_prefix, os.path.realpath(sys.base_prefix)}
    roots |= {f"/{p.name}" for p in Path("/").iterdir() if p.is_dir() and p.name not in STANDARD_TOP}
    return sorted((r for r in roots if r not in ("", "/")), key=len, reverse=True)


def tracked_files(repo: Path) -> list[Path]:
    out = subprocess.run(["git", "-C", str(repo), "ls-files", "-z"], capture_output=True, check=True).stdout
    return [repo / name for name in out.decode().split("\0") if name]


def find_machine_paths(repo: Path, roots: list[str] | None = None) -> list[str]:
    """`file:line: path` for every absolute path of this machine named in a tracked text file."""
    roots = machine_roots(repo) if roots is None else roots
    hits = []
    for path in tracked_files(repo):
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue  # binary (figures) or deleted in the work tree
        for lineno, line in enumerate(text.splitlines(), 1):
            for m in ABS_PATH.finditer(line):
                p = m.group(0)
                if any(p == r or p.startswith(r + "/") for r in roots):
                    hits.append(f"{path.relative_to(repo)}:{lineno}: {p}")
    return hits


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    repo = Path(args[0] if args else Path(__file__).resolve().parents[1])
    hits = find_machine_paths(repo)
    for h in hits:
        print(f"{h}: absolute path of this machine (name it relative to the repo, or find it at run time)")
    return 1 if hits else 0


if __name__ == "__main__":
    sys.exit(main())
