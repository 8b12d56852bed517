"""The CI guard against absolute paths of the build machine in tracked files (tools/check_machine_paths.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import check_machine_paths as guard  # noqa: E402


def git_repo(tmp_path: Path, files: dict[str, str]) -> Path:
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    subprocess.run(["git", "-C", str(tmp_path), "add", "."], check=True)
    return tmp_path


def test_this_repository_names_no_path_of_this_machine():
    assert guard.find_machine_paths(ROOT) == []


def test_a_planted_venv_path_is_found_with_file_and_line(tmp_path):
    repo = git_repo(tmp_path, {"ok.md": "uses /usr/bin/env and /proc/cpuinfo\n",
                               "bad.py": f'X = 1\nRCTFC = "{tmp_path}/venv/bin/rctfc"\n'})
    hits = guard.find_machine_paths(repo)
    assert hits == [f"bad.py:2: {tmp_path}/venv/bin/rctfc"]


def test_home_and_interpreter_prefix_count_as_this_machine(tmp_path):
    home = str(Path.home())
    repo = git_repo(tmp_path, {"a.txt": f"{home}/x/y\n", "b.txt": f"run {sys.base_prefix}/bin/python\n"})
    assert sorted(h.split(":")[0] for h in guard.find_machine_paths(repo)) == ["a.txt", "b.txt"]


def test_the_command_exits_1_on_a_hit(tmp_path):
    repo = git_repo(tmp_path, {"bad.md": f"see {tmp_path}/notes\n"})
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "check_machine_paths.py"), str(repo)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "bad.md:1:" in r.stdout
