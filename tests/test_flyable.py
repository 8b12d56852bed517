"""Mission vs scenario (issue 14, item 4): a reference that leaves the scenario's flyable space (below the
ground, past the crash tilt, beyond the true plant's rotor thrust) is refused by `rctfc mission check
--scenario` and by `rctfc fly`, with the segment and the time; the check's cost does not grow with the
mission's seconds."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import ROOT

from rctfc.cli import main
from rctfc.mission import flyable, load_mission
from sim.scenario import load_scenario

PAPER = str(ROOT / "mission" / "paper_sine.yaml")
HOVER = str(ROOT / "mission" / "hover.yaml")
NOMINAL = (ROOT / "sim" / "scenarios" / "nominal.yaml").read_text()


def scenario_file(tmp_path: Path, name: str, replace: dict[str, str]) -> str:
    text = NOMINAL.replace("name: nominal", f"name: {name}")
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return str(path)


def test_paper_sine_is_below_the_ground_of_nominal(capsys):
    assert main(["mission", "check", PAPER, "--scenario", "nominal"]) == 2
    err = capsys.readouterr().err
    assert "segments[0] (sine)" in err and "below the ground of scenario nominal" in err and "at t=" in err
    assert main(["mission", "check", PAPER, "--scenario", "paper"]) == 0  # no ground there
    assert "flyable in scenario paper" in capsys.readouterr().out


def test_fly_refuses_it_before_creating_anything(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["fly", PAPER, "--scenario", "nominal"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not flyable" in err[0] and "segments[0] (sine)" in err[0] and "t=" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_too_heavy_for_the_rotors(tmp_path, capsys):
    heavy = scenario_file(tmp_path, "heavy", {"uncertainty: {}": "uncertainty: {mass_kg: 3.15}"})
    problems = flyable.check_flyable(load_mission(HOVER), load_scenario(heavy))
    assert problems and "N of thrust" in problems[0] and "segments[0] (takeoff)" in problems[0], problems
    assert main(["mission", "check", HOVER, "--scenario", heavy]) == 2
    assert "more than scenario heavy's true plant gives" in capsys.readouterr().err


def test_a_descent_that_needs_less_than_the_idle_thrust(tmp_path):
    idle = scenario_file(tmp_path, "idle", {"w_min_rad_s: 100.0": "w_min_rad_s: 605.0"})  # hover is 614 rad/s
    problems = flyable.check_flyable(load_mission(HOVER), load_scenario(idle))
    assert any("less than scenario idle's rotors give at w_min" in p for p in problems), problems


def test_past_the_crash_tilt(tmp_path):
    fragile = scenario_file(tmp_path, "fragile", {"tilt_deg: 90.0": "tilt_deg: 5.0"})
    problems = flyable.check_flyable(load_mission(ROOT / "mission" / "circle.yaml"), load_scenario(fragile))
    assert any("(circle)" in p and "crash tilt" in p for p in problems), problems


@pytest.mark.parametrize("mission", sorted(p.name for p in (ROOT / "mission").iterdir()
                                           if p.suffix in (".yaml", ".plan", ".waypoints")))
def test_every_shipped_mission_flies_in_its_own_scenario(mission):
    m = load_mission(ROOT / "mission" / mission)
    assert flyable.check_flyable(m, load_scenario(m.scenario or "nominal")) == []


def test_the_check_costs_the_same_for_a_long_mission(tmp_path, monkeypatch):
    """Samples taken, not seconds measured: a 10 s and a 3000 s hover are checked with as many samples."""
    counts = []
    for hover_s in (10.0, 3000.0):
        text = Path(HOVER).read_text().replace("duration_s: 10.0", f"duration_s: {hover_s}")
        path = tmp_path / f"hover{hover_s:g}.yaml"
        path.write_text(text.replace("name: hover", f"name: hover{hover_s:g}"))
        m = load_mission(path)
        n = 0
        for seg in m.segments:
            real = seg.sample

            def counting(t, real=real):
                nonlocal n
                n += 1
                return real(t)

            monkeypatch.setattr(seg, "sample", counting)
        assert flyable.check_flyable(m, load_scenario("nominal")) == []
        counts.append(n)
    assert counts[0] == counts[1] > 0
