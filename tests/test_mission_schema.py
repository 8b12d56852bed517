"""Mission files: every shipped one passes `rctfc mission check`; bad input gives one-line file:line messages
and exit code 2 (in-process through rctfc.cli.main, and once as a real subprocess)."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rctfc.cli import main
from rctfc.errors import InputError
from rctfc.mission import Limits, check_mission, load_mission

MISSION_DIR = Path(__file__).resolve().parents[1] / "mission"
SHIPPED = sorted(p for p in MISSION_DIR.iterdir() if p.suffix in (".yaml", ".plan", ".waypoints"))
# The installed console script of the interpreter running the tests (never a path of one machine).
RCTFC = str(Path(sys.executable).with_name("rctfc"))
HEADER = "version: 1\nframe: NED\nunits: {length: m, time: s, angle: deg}\n"


def write(tmp_path: Path, body: str, name: str = "m.yaml", header: str = HEADER) -> Path:
    p = tmp_path / name
    p.write_text(header + textwrap.dedent(body))
    return p


def check_cli(capsys, *files) -> tuple[int, str, str]:
    rc = main(["mission", "check", *map(str, files)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_every_shipped_mission_passes_check(capsys):
    names = {p.name for p in SHIPPED}
    for required in ("paper_sine.yaml", "hover.yaml", "circle.yaml", "figure8.yaml", "helix.yaml",
                     "waypoint_tour.yaml", "qgc_survey.plan", "qgc_square.waypoints"):
        assert required in names
    rc, out, err = check_cli(capsys, *SHIPPED)
    assert rc == 0, err
    assert err == ""
    for p in SHIPPED:
        assert f"{p}: ok:" in out
    assert "max speed" in out and "max tilt" in out and "takeoff" in out


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_mission_within_its_limits(path):
    m = load_mission(path)
    st = m.stats(dt_s=0.005)
    tol = 1 + 1e-9  # the checker's own tolerance (a cruise exactly at the limit samples as 5.000000000000001)
    assert st.speed_m_s.value <= m.limits.max_speed_m_s * tol
    assert st.acc_m_s2.value <= m.limits.max_acc_m_s2 * tol
    assert st.tilt_rad.value <= m.limits.max_tilt_rad * tol
    if m.start == "ground":
        assert st.max_z_m.value <= 1e-9  # never below the ground (NED z down)
    assert m.name and m.source == path


def test_hover_mission_shape():
    m = load_mission(MISSION_DIR / "hover.yaml")
    assert [s.kind for s in m.segments] == ["takeoff", "hover", "land"]
    assert m.segments[0].end_pos == (0.0, 0.0, -1.0)
    assert m.segments[-1].end_pos == (0.0, 0.0, 0.0)
    assert m.limits == Limits() and m.scenario == "nominal"


def test_paper_metadata_and_metrics_window(tmp_path):
    m = load_mission(MISSION_DIR / "paper_sine.yaml")
    assert (m.start, m.scenario, m.metrics_from_s) == ("air", "paper", 5.0)
    p = write(tmp_path, """\
        metrics_from_s: 99
        segments:
          - type: takeoff
            altitude_m: 1
        """)
    with pytest.raises(InputError, match=r"m.yaml:4: metrics_from_s: 99 s is not before the end of the mission"):
        load_mission(p)


def test_limits_from_the_file_are_used(tmp_path):
    p = write(tmp_path, """\
        limits: {max_speed_m_s: 2.5, max_acc_m_s2: 3, max_tilt_deg: 20}
        segments:
          - type: takeoff
            altitude_m: 1
        """)
    lim = load_mission(p).limits
    assert (lim.max_speed_m_s, lim.max_acc_m_s2) == (2.5, 3.0)
    assert lim.max_tilt_rad == pytest.approx(math.radians(20))


# ------------------------------------------------------------------ bad input


BAD = {
    "malformed_yaml": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
           - type: land
        """, 7, "malformed YAML"),
    "unknown_segment_type": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
          - type: spiral
            radius_m: 2
        """, 7, "segments[1].type: is 'spiral' (allowed: takeoff, hover, line, circle, helix, figure8, sine"),
    "missing_field": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
          - type: circle
            speed_m_s: 1
        """, 7, "segments[1].radius_m: missing (allowed: a number in m)"),
    "wrong_type": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
          - type: circle
            speed_m_s: 1
            radius_m: two
        """, 9, "segments[1].radius_m: is text ('two') (allowed: a number > 0 in m)"),
    "negative_value": ("""\
        segments:
          - type: takeoff
            altitude_m: -1
        """, 6, "segments[0].altitude_m: -1 is out of range (allowed: a number > 0 in m)"),
    "unknown_key": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
            altitde_m: 2
        """, 7, "segments[0].altitde_m: unknown key (allowed: type, yaw_deg, yaw_rad, altitude_m"),
    "impossible_acceleration": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
          - type: circle
            radius_m: 1
            speed_m_s: 4
            turns: 3
        """, 7, "segments[1] (circle): acceleration 16 m/s^2"),
    "impossible_speed": ("""\
        limits: {max_speed_m_s: 1}
        segments:
          - type: takeoff
            altitude_m: 3
            speed_m_s: 2
        """, 6, "segments[0] (takeoff): speed 2 m/s at t="),
    "impossible_tilt": ("""\
        limits: {max_tilt_deg: 5, max_acc_m_s2: 10}
        segments:
          - type: takeoff
            altitude_m: 1
          - type: line
            by_m: [3, 0, 0]
            duration_s: 2
        """, 8, "segments[1] (line): tilt"),
    "limit_out_of_range": ("""\
        limits: {max_tilt_deg: 120}
        segments:
          - type: takeoff
            altitude_m: 1
        """, 4, "limits.max_tilt_deg: 120 is out of range (allowed: a number > 0 and <= 89 in deg)"),
    "below_ground": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
          - type: line
            by_m: [0, 0, 1.5]
        """, 7, "segments[1] (line): goes 0.5 m below the ground"),
    "no_takeoff": ("""\
        segments:
          - type: hover
            duration_s: 3
        """, 5, "segments[0].type: a mission with start: ground must begin with takeoff, not hover"),
    "wrong_version": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
        """, 1, "version: unsupported schema version 2 (allowed: 1)"),
    "sine_left_moving": ("""\
        start: air
        segments:
          - type: sine
            duration_s: 10
            amplitude_m: 1
            omega_rad_s: 1
            ramp_out_s: 0
          - type: hover
            duration_s: 1
        """, 10, "segments[0].ramp_out_s: 0 leaves the sine moving but another segment follows"),
    "duplicate_key": ("""\
        segments:
          - type: takeoff
            altitude_m: 1
            altitude_m: 2
        """, 7, "segments[0].altitude_m: duplicate key"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_mission_gives_one_line_with_file_line_field(tmp_path, capsys, case):
    body, line, expected = BAD[case]
    header = HEADER.replace("version: 1", "version: 2") if case == "wrong_version" else HEADER
    p = write(tmp_path, body, header=header)
    with pytest.raises(InputError) as e:
        load_mission(p)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(f"{p}:{line}: "), msg
    assert expected in msg
    assert "(allowed: " in msg or case == "malformed_yaml"
    rc, out, err = check_cli(capsys, p)
    assert rc == 2
    assert f"{p}:{line}: " in err and expected in err
    assert "INVALID" in err and out == ""


def test_check_lists_every_problem(tmp_path, capsys):
    p = write(tmp_path, """\
        frame: ENU
        segments:
          - type: takeoff
            altitude_m: 1
          - type: spiral
          - type: circle
            speed_m_s: 1
          - type: hover
            duration_s: soon
        """, header="version: 1\n")
    mission, problems = check_mission(p)
    assert mission is None
    fields = [msg.split(": ")[1] for msg in problems]
    assert fields == ["frame", "units", "segments[1].type", "segments[2].radius_m", "segments[3].duration_s"]
    rc, _, err = check_cli(capsys, p)
    assert rc == 2 and all(msg in err for msg in problems)
    with pytest.raises(InputError, match=r"\(and 4 more; see rctfc mission check\)"):
        load_mission(p)


def test_good_and_bad_files_together_exit_2(tmp_path, capsys):
    bad = write(tmp_path, "segments: []\n")
    rc, out, err = check_cli(capsys, MISSION_DIR / "hover.yaml", bad)
    assert rc == 2
    assert "hover.yaml: ok:" in out
    assert f"{bad}:4: segments: missing or empty" in err


def test_missing_file_and_non_mapping(tmp_path, capsys):
    rc, _, err = check_cli(capsys, tmp_path / "nope.yaml")
    assert rc == 2 and "nope.yaml: cannot read: No such file or directory" in err
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match=r"list.yaml:1: \(top level\): is a list"):
        load_mission(p)
    (tmp_path / "empty.yaml").write_text("")
    with pytest.raises(InputError, match="empty.yaml:1: empty file"):
        load_mission(tmp_path / "empty.yaml")


def test_real_subprocess_check_exit_codes(tmp_path):
    bad = write(tmp_path, """\
        segments:
          - type: takeoff
            altitude_m: 1
          - type: circle
            radius_m: 1
            speed_m_s: 4
            turns: 3
        """)
    proc = subprocess.run([RCTFC, "mission", "check", str(bad)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    first = proc.stderr.splitlines()[0]
    assert first.startswith(f"{bad}:7: segments[1] (circle): acceleration 16 m/s^2")
    assert "exceeds limits.max_acc_m_s2 (allowed: <= 4 m/s^2" in first
    good = subprocess.run([RCTFC, "mission", "check", str(MISSION_DIR / "paper_sine.yaml")],
                          capture_output=True, text=True, timeout=60)
    assert good.returncode == 0, good.stderr
    assert "paper_sine: 30.00 s, 1 segments, start air, scenario paper" in good.stdout


def test_sample_cli_prints_the_reference(capsys):
    rc = main(["mission", "sample", str(MISSION_DIR / "paper_sine.yaml"), "--dt", "1"])
    out = capsys.readouterr().out.splitlines()
    assert rc == 0 and out[0].startswith("t_s,n_m,e_m,d_m")
    assert len(out) == 1 + 31
    t, n, e, d = (float(x) for x in out[11].split(",")[:4])
    assert t == 10.0 and n == pytest.approx(math.sin(10.0), abs=1e-5) and d == pytest.approx(n)
