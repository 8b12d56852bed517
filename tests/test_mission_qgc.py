"""QGroundControl .plan and QGC WPL 110 import: local NED coordinates, segments, errors, the import command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rctfc.cli import main
from rctfc.errors import InputError
from rctfc.mission import load_mission
from rctfc.mission.qgc import import_text

MISSION_DIR = Path(__file__).resolve().parents[1] / "mission"
HOME = (47.397742, 8.545594, 488.0)


def haversine_m(lat1, lon1, lat2, lon2, r=6378137.0):
    """Great-circle distance: an independent check of the flat-earth conversion."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * r * math.asin(math.sqrt(a))


def offset(n_m, e_m, lat0=HOME[0], lon0=HOME[1]):
    """lat/lon n_m north and e_m east of (lat0, lon0), spherical small-offset formula."""
    r = 6378137.0
    return lat0 + math.degrees(n_m / r), lon0 + math.degrees(e_m / (r * math.cos(math.radians(lat0))))


def item(cmd, lat=0.0, lon=0.0, alt=10.0, frame=3, p1=0.0, yaw=None):
    return {"type": "SimpleItem", "command": cmd, "frame": frame, "autoContinue": True,
            "params": [p1, 0, 0, yaw, lat, lon, alt]}


def plan_file(tmp_path, items, home=HOME, hover_speed=3.0, name="t.plan"):
    mission = {"items": items, "hoverSpeed": hover_speed, "cruiseSpeed": 15, "version": 2}
    if home is not None:
        mission["plannedHomePosition"] = list(home)
    p = tmp_path / name
    p.write_text(json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                             "mission": mission}, indent=2))
    return p


def check(capsys, path):
    rc = main(["mission", "check", str(path)])
    return rc, capsys.readouterr().err


# ------------------------------------------------------------------ shipped files


def test_shipped_plan_local_coordinates():
    path = MISSION_DIR / "qgc_survey.plan"
    doc = json.loads(path.read_text())
    m = load_mission(path)
    assert [s.kind for s in m.segments] == ["takeoff", "waypoints", "hover", "waypoints", "land"]
    assert m.segments[0].end_pos == pytest.approx((0.0, 0.0, -5.0))
    expected = [(20, 0, -5), (20, 8, -5), (0, 8, -5), (0, 16, -5), (20, 16, -5)]
    given = m.segments[1].given[1:]
    assert np.allclose(given, expected, atol=2e-3)
    for it, p in zip(doc["mission"]["items"][1:6], given, strict=True):  # against great-circle distance
        lat, lon = it["params"][4], it["params"][5]
        assert math.hypot(p[0], p[1]) == pytest.approx(haversine_m(HOME[0], HOME[1], lat, lon), rel=1e-3)
    assert m.segments[2].duration_s == 2.0  # param1 hold time of the last survey waypoint
    assert m.segments[3].end_pos == pytest.approx((0.0, 0.0, -5.0), abs=2e-3)  # land item at home
    assert m.segments[4].end_pos == pytest.approx((0.0, 0.0, 0.0), abs=2e-3)
    assert m.origin == {"lat_deg": HOME[0], "lon_deg": HOME[1], "alt_amsl_m": HOME[2]}
    assert m.stats().speed_m_s.value == pytest.approx(3.0, rel=1e-2)  # the plan's hoverSpeed


def test_shipped_wpl_home_amsl_yaw_and_hold():
    m = load_mission(MISSION_DIR / "qgc_square.waypoints")
    assert [s.kind for s in m.segments] == ["takeoff", "waypoints", "hover", "land"]
    assert m.segments[0].end_pos == pytest.approx((0.0, 0.0, -4.0))  # line 0 is home, not flown
    expected = [(10, 0, -4), (10, 10, -6), (0, 10, -6), (-5, 5, -4)]  # the last one is AMSL 492 m - home 488 m
    assert np.allclose(m.segments[1].given[1:], expected, atol=2e-3)
    assert m.segments[1].end_yaw == pytest.approx(math.radians(90))  # its param4
    assert m.segments[2].duration_s == 3.0
    assert m.segments[3].end_pos == pytest.approx((-5.0, 5.0, 0.0), abs=2e-3)  # lands where it is


def test_lines_style_flies_straight_to_each_point(tmp_path, capsys):
    out = tmp_path / "sq.yaml"
    rc = main(["mission", "import", str(MISSION_DIR / "qgc_square.waypoints"), "--style", "lines", "-o", str(out)])
    assert rc == 0 and "wrote" in capsys.readouterr().out
    m = load_mission(out)
    lines = [s for s in m.segments if s.kind == "line"]
    assert np.allclose([s.end_pos for s in lines], [(10, 0, -4), (10, 10, -6), (0, 10, -6), (-5, 5, -4)], atol=2e-3)
    for s in lines:  # straight: every sample on the chord
        a, b = np.array(s.start_pos), np.array(s.end_pos)
        for tau in np.linspace(0, s.duration_s, 20):
            p = np.array(s.sample(float(tau)).pos)
            assert np.linalg.norm(np.cross(p - a, b - a)) / np.linalg.norm(b - a) < 1e-9


def test_import_round_trip_gives_the_same_trajectory(tmp_path, capsys):
    src = MISSION_DIR / "qgc_survey.plan"
    out = tmp_path / "survey.yaml"
    assert main(["mission", "import", str(src), "-o", str(out)]) == 0
    capsys.readouterr()
    text = out.read_text()
    assert text.startswith("# rctfc mission: imported from qgc_survey.plan")
    assert "version: 1" in text and "frame: NED" in text
    a, b = load_mission(src).trajectory, load_mission(out).trajectory
    assert a.duration_s == pytest.approx(b.duration_s, rel=1e-9)
    for t in np.linspace(0, a.duration_s, 200):
        assert np.allclose(a.sample(float(t)).pos, b.sample(float(t)).pos, atol=1e-9)
    assert main(["mission", "import", str(src)]) == 0  # to standard output
    assert capsys.readouterr().out == text


# ------------------------------------------------------------------ conversions


def test_flat_earth_about_home_with_relative_and_amsl_altitudes(tmp_path):
    n1, e1 = offset(30.0, -40.0)
    n2, e2 = offset(-10.0, 25.0)
    p = plan_file(tmp_path, [item(22, alt=8), item(16, n1, e1, alt=8),
                             item(16, n2, e2, alt=HOME[2] + 12, frame=0), item(21)])
    data = import_text(p.read_text(), str(p))
    pts = data["segments"][1]["points_m"]
    assert np.allclose(pts, [[30, -40, -8], [-10, 25, -12]], atol=2e-3)
    assert data["segments"][-1] == {"type": "land", "__where__": f"{p}: mission.items[3]"}


def test_origin_is_the_first_item_without_a_home_and_takeoff_is_added(tmp_path):
    lat0, lon0 = 40.0, -3.0
    n1, e1 = offset(15.0, 5.0, lat0, lon0)
    p = plan_file(tmp_path, [item(16, lat0, lon0, alt=6), item(16, n1, e1, alt=6)], home=None)
    m = load_mission(p)
    assert [s.kind for s in m.segments] == ["takeoff", "waypoints"]
    assert m.segments[0].end_pos == (0.0, 0.0, -6.0)
    assert m.segments[1].end_pos == pytest.approx((15.0, 5.0, -6.0), abs=2e-3)
    assert m.origin == {"lat_deg": lat0, "lon_deg": lon0}


def test_fast_plan_is_slowed_to_meet_the_limits(tmp_path):
    pts = [offset(40, 0), offset(40, 40), offset(0, 40)]
    p = plan_file(tmp_path, [item(22, alt=10)] + [item(16, a, b, alt=10) for a, b in pts] + [item(21)],
                  hover_speed=15.0)
    m = load_mission(p)
    st = m.stats()
    assert st.speed_m_s.value <= m.limits.max_speed_m_s and st.acc_m_s2.value <= m.limits.max_acc_m_s2
    assert st.speed_m_s.value > 0.5 * m.limits.max_speed_m_s  # slowed, not crawling


# ------------------------------------------------------------------ errors


def test_unsupported_plan_item_names_file_index_and_command(tmp_path, capsys):
    p = plan_file(tmp_path, [item(22), item(16, *offset(5, 5)), item(178), item(21)])
    expected = (f"{p}: mission.items[2]: command 178 (DO_CHANGE_SPEED) is not supported "
                "(allowed: 16 NAV_WAYPOINT, 21 NAV_LAND, 22 NAV_TAKEOFF)")
    with pytest.raises(InputError) as e:
        load_mission(p)
    assert str(e.value) == expected
    rc, err = check(capsys, p)
    assert rc == 2 and expected in err
    rc = main(["mission", "import", str(p), "-o", str(tmp_path / "x.yaml")])
    err = capsys.readouterr().err
    assert rc == 2 and err.strip() == f"rctfc mission: error: {expected}"
    assert not (tmp_path / "x.yaml").exists()


def test_complex_survey_item_is_rejected(tmp_path, capsys):
    p = plan_file(tmp_path, [item(22), {"type": "ComplexItem", "complexItemType": "survey", "version": 5}])
    rc, err = check(capsys, p)
    assert rc == 2
    assert f"{p}: mission.items[1]: ComplexItem survey is not supported (allowed: SimpleItem with 16" in err


def test_unsupported_frame(tmp_path):
    p = plan_file(tmp_path, [item(22), item(16, *offset(5, 5), frame=10)])
    with pytest.raises(InputError, match=r"mission.items\[1\]: frame: 10 with command 16 \(NAV_WAYPOINT\) is not "
                       r"supported \(allowed: 0/5 GLOBAL \(AMSL\), 3/6 GLOBAL_RELATIVE_ALT\)"):
        load_mission(p)


def test_malformed_plan_json(tmp_path):
    p = tmp_path / "bad.plan"
    p.write_text('{\n  "fileType": "Plan",\n  "mission": {\n    "items": [,]\n  }\n}\n')
    with pytest.raises(InputError, match=rf"^{p}:4: malformed JSON: .* \(allowed: a QGroundControl .plan file\)$"):
        load_mission(p)
    p.write_text('{"fileType": "Mission"}')
    with pytest.raises(InputError, match="fileType: is 'Mission' \\(allowed: Plan"):
        load_mission(p)


def wpl(tmp_path, rows, header="QGC WPL 110"):
    p = tmp_path / "t.waypoints"
    p.write_text(header + "\n" + "".join("\t".join(str(v) for v in r) + "\n" for r in rows))
    return p


def test_wpl_unsupported_command_names_the_line(tmp_path, capsys):
    lat, lon = offset(10, 0)
    p = wpl(tmp_path, [(0, 1, 0, 16, 0, 0, 0, 0, HOME[0], HOME[1], HOME[2], 1),
                       (1, 0, 3, 22, 0, 0, 0, 0, 0, 0, 5, 1),
                       (2, 0, 3, 20, 0, 0, 0, 0, lat, lon, 5, 1)])
    rc, err = check(capsys, p)
    assert rc == 2
    assert f"{p}:4: command 20 (NAV_RETURN_TO_LAUNCH) is not supported (allowed: 16 NAV_WAYPOINT" in err


def test_wpl_bad_header_and_fields(tmp_path):
    p = wpl(tmp_path, [], header="QGC WPL 120")
    with pytest.raises(InputError, match=r"t.waypoints:1: header: is 'QGC WPL 120' \(allowed: QGC WPL 110\)"):
        load_mission(p)
    p = wpl(tmp_path, [(0, 1, 0, 16, 0, 0)])
    with pytest.raises(InputError, match=r"t.waypoints:2: expected 12 fields, got 6 \(allowed: INDEX CURRENT"):
        load_mission(p)


def test_import_refuses_to_overwrite_its_input(capsys):
    src = MISSION_DIR / "qgc_survey.plan"
    assert main(["mission", "import", str(src), "-o", str(src)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert json.loads(src.read_text())["fileType"] == "Plan"
