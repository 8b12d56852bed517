"""Careless and hostile input files: each is refused with one line `file:line: field: ...` and exit 2
(issue 10.5). Before the limits, these hung, used gigabytes, or ended in a RecursionError traceback."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rctfc.cli import main
from rctfc.mission import load_mission
from rctfc.mission.builders import MAX_MISSION_S, MAX_WAYPOINTS
from sim.scenario import MAX_SEED, load_scenario

RCTFC = str(Path(sys.executable).with_name("rctfc"))
HEADER = "version: 1\nframe: NED\nunits: {length: m, time: s, angle: deg}\nstart: air\n"


def bomb(levels: int = 9, width: int = 9) -> str:
    """A 'billion laughs' YAML: width^levels strings from a few hundred bytes."""
    lines = ['a0: &a0 ["lol"]']
    for k in range(1, levels + 1):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def one_line_refusal(capsys, args: list[str]) -> str:
    rc = main(args)
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    lines = err.splitlines()
    # one problem line (`rctfc mission check` adds its "INVALID (1 problem)" tally)
    assert len(lines) == 1 or (len(lines) == 2 and lines[1].endswith("INVALID (1 problem)")), err
    assert "Traceback" not in err
    return lines[0]


def mission(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "m.yaml"
    p.write_text(HEADER + body)
    return p


@pytest.mark.parametrize("levels,width", [(9, 9), (3, 40)])
def test_yaml_alias_bomb_is_refused(tmp_path, capsys, levels, width):
    p = mission(tmp_path, bomb(levels, width) + "segments: [{type: hover, duration_s: 1}]\n")
    err = one_line_refusal(capsys, ["mission", "check", str(p)])
    assert err.startswith(f"{p}:") and "aliases:" in err


def test_self_referencing_alias_is_refused(tmp_path, capsys):
    p = mission(tmp_path, "x: &x [*x, *x]\nsegments: [{type: hover, duration_s: 1}]\n")
    err = one_line_refusal(capsys, ["mission", "check", str(p)])
    assert "aliases:" in err


@pytest.mark.parametrize("deep", ["[" * 5000 + "]" * 5000, "\n" + "\n".join("  " * (i + 1) + "k:" for i in range(200))])
def test_deep_nesting_is_refused_in_missions_and_scenarios(tmp_path, capsys, deep):
    p = mission(tmp_path, "x: " + deep + "\nsegments: [{type: hover, duration_s: 1}]\n")
    err = one_line_refusal(capsys, ["mission", "check", str(p)])
    assert err.startswith(f"{p}:") and "nesting:" in err
    s = tmp_path / "s.yaml"
    s.write_text("description: " + deep + "\n")
    err = one_line_refusal(capsys, ["sim", "--scenario", str(s), "--duration", "0.01"])
    assert err.startswith(f"rctfc sim: error: {os.path.relpath(s)}:")  # scenarios are named relative to cwd
    assert "nesting:" in err


def test_file_above_the_size_limit_is_refused_before_parsing(tmp_path, capsys):
    p = mission(tmp_path, "segments:\n" + "  - {type: hover, duration_s: 1}\n" * 40_000)
    err = one_line_refusal(capsys, ["mission", "check", str(p)])
    assert "larger than" in err


@pytest.mark.parametrize("body,field", [
    ("segments: [{type: hover, duration_s: 1000000000000.0}]", "segments[0].duration_s"),
    ("segments: [{type: sine, duration_s: 1.0e+12, amplitude_m: 1, omega_rad_s: 1}]", "segments[0].duration_s"),
    ("segments: [{type: circle, radius_m: 1, speed_m_s: 1, turns: 1.0e+12}]", "segments[0] (circle)"),
    ("segments: [{type: line, by_m: [1, 0, 0], speed_m_s: 1.0e-9}]", "segments[0] (line)"),
    ("segments: [{type: circle, radius_m: 1, speed_m_s: 1, ramp_s: 1.0e+9, turns: 1.0e+9}]", "segments[0].ramp_s"),
    ("segments:\n" + "  - {type: hover, duration_s: 3000}\n" * 2, "segments[1] (hover)"),
])
def test_durations_above_the_maximum_are_refused(tmp_path, capsys, body, field):
    p = mission(tmp_path, body + "\n")
    err = one_line_refusal(capsys, ["mission", "check", str(p)])
    assert f": {field}: " in err, err
    assert f"{MAX_MISSION_S:g}" in err or "60" in err


def test_too_many_waypoints_are_refused(tmp_path, capsys):
    pts = ", ".join(f"[{i * 0.5}, 0, -2]" for i in range(1, 1001))
    p = mission(tmp_path, f"segments:\n  - type: waypoints\n    points_m: [{pts}]\n")
    err = one_line_refusal(capsys, ["mission", "check", str(p)])
    assert ":7: segments[0].points_m: has 1000 points" in err and f"at most {MAX_WAYPOINTS}" in err


def test_long_missions_are_checked_at_a_cost_independent_of_their_duration(tmp_path):
    """A 3000 s circle/sine/figure-8 is checked from bounded sample windows: count the samples."""
    body = ("segments:\n  - {type: sine, duration_s: 1500, amplitude_m: 0.5, omega_rad_s: [1, 2, 1]}\n"
            "  - {type: circle, radius_m: 2, speed_m_s: 1, turns: 100}\n"
            "  - {type: figure8, length_m: 4, width_m: 2, period_s: 10, loops: 50}\n")
    m = load_mission(mission(tmp_path, body))
    assert m.duration_s > 3000
    calls = []
    for seg in m.segments:
        seg.sample = (lambda f: lambda t: calls.append(t) or f(t))(seg.sample)
    m.stats()
    assert len(calls) < 40_000  # every 0.01 s over the whole mission would be > 500,000


def test_long_sine_with_incommensurate_frequencies_uses_the_bound(tmp_path):
    """x at 2 rad/s and y at 2 sqrt(2) rad/s never repeat: a cruise longer than the sampled window is
    judged by the analytic peak sqrt((a w_x^2)^2 + (a w_y^2)^2), which the real flight approaches."""
    body = ("segments: [{type: sine, duration_s: 600, amplitude_m: [0.4, 0.4, 0], "
            "omega_rad_s: [2, 2.8284271247, 1], ramp_in_s: 20}]\n")
    m = load_mission(mission(tmp_path, body))
    bound = math.hypot(0.4 * 4, 0.4 * 8)
    assert m.stats().acc_m_s2.value == pytest.approx(bound, rel=1e-6)
    short = load_mission(mission(tmp_path, body.replace("600", "90")))
    assert short.stats().acc_m_s2.value < bound  # sampled whole: no bound needed


def test_scenario_directory_is_named_as_a_directory(tmp_path, capsys):
    err = one_line_refusal(capsys, ["sim", "--scenario", str(tmp_path), "--duration", "0.01"])
    assert "is a directory" in err


def test_seed_range_is_checked(tmp_path, capsys):
    s = tmp_path / "s.yaml"
    s.write_text(f"seed: {MAX_SEED + 1}\n")
    err = one_line_refusal(capsys, ["sim", "--scenario", str(s), "--duration", "0.01"])
    assert f"{os.path.relpath(s)}:1: seed: {MAX_SEED + 1} out of range" in err
    s.write_text(f"seed: {MAX_SEED}\n")
    assert load_scenario(str(s)).seed == MAX_SEED
    err = one_line_refusal(capsys, ["sim", "--seed", "-1", "--duration", "0.01"])
    assert "--seed: -1 is out of range" in err
    runs = tmp_path / "runs"
    hover = Path(__file__).resolve().parents[1] / "mission" / "hover.yaml"
    err = one_line_refusal(capsys, ["fly", str(hover), "--seed", str(2**40), "--log-dir", str(runs)])
    assert "--seed:" in err and not runs.exists()  # refused before anything is created


def test_refusal_as_a_real_process(tmp_path):
    p = mission(tmp_path, bomb() + "segments: [{type: hover, duration_s: 1}]\n")
    r = subprocess.run([RCTFC, "mission", "check", str(p)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "aliases:" in r.stderr.splitlines()[0], r.stderr
