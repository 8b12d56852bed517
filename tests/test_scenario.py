"""Scenario files: the shipped ones load as documented; bad files give one-line, line-numbered errors."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from rctfc.errors import InputError
from rctfc.quat import from_euler
from rctfc.vehicle import VehicleParams
from sim.scenario import SCENARIO_DIR, list_scenarios, load_scenario


def test_bundled_scenarios_are_listed():
    names = list_scenarios()
    assert {"nominal", "paper", "gusty"} <= set(names)
    for n in names:
        s = load_scenario(n)
        assert s.name == n and s.source == SCENARIO_DIR / f"{n}.yaml"


def test_nominal_scenario():
    s = load_scenario("nominal")
    assert s.nominal == VehicleParams() and s.true == VehicleParams() and s.uncertainty == {}
    assert s.disturbance.is_zero and s.sensors.is_zero and s.motor_tau_s == 0.0
    assert s.ground.enabled and s.ground.z_m == 0.0 and s.crash_speed_m_s == 2.0 and s.crash_tilt_deg == 90.0
    assert (s.physics_rate_hz, s.control_rate_hz, s.failsafe_timeout_s) == (1000, 1000, 0.5)
    assert s.physics_steps_per_control == 1 and s.physics_dt_s == 1e-3
    plant = s.make_plant()
    assert plant.on_ground and plant.disturbance is None and plant.params == s.true
    assert s.make_sensors().measure(plant.vehicle_state()) == plant.vehicle_state()


def test_paper_scenario_true_and_nominal_kept_apart():
    s = load_scenario("paper")
    assert s.nominal == VehicleParams()
    t, n = s.true, s.nominal
    for name in ("mass_kg", "jx_kg_m2", "jy_kg_m2", "jz_kg_m2", "arm_length_m", "k_fm_m"):
        assert getattr(t, name) == pytest.approx(1.4 * getattr(n, name))
    assert t.k_fw_n_s2 == n.k_fw_n_s2 == 1.3e-5
    assert (t.w_min_rad_s, t.w_max_rad_s) == (n.w_min_rad_s, n.w_max_rad_s) == (100.0, 1100.0)
    assert not s.ground.enabled
    plant = s.make_plant()
    assert plant.params == s.true and not plant.on_ground and plant.pos == (0.0, 0.0, 0.0)
    d = plant.disturbance
    assert d is not None
    for tt in (0.3, 1.0, 2.0):
        st = math.sin(tt)
        assert d.force(tt) == pytest.approx((0.2 * st, 0.2 * st, st))
        assert d.torque(tt) == pytest.approx((0.2 * st,) * 3)


def test_paper_plant_with_nominal_hover_command_sinks():
    """The controller's nominal hover command does not hold the 40 % heavier true plant up."""
    s = load_scenario("paper")
    plant = s.make_plant()
    n = s.nominal
    plant.command_rotors((n.hover_w_rad_s**2 / n.w2_max,) * 4)
    for _ in range(1000):
        plant.step(s.physics_dt_s)
    # m_true v_z' = m_true g - m_nominal g + sin t (d_f3); the small torque-driven tilt is negligible
    vz = s.nominal.g_m_s2 * (1 - 2.0 / 2.8) + (1 - math.cos(plant.t_s)) / 2.8
    assert plant.vel[2] == pytest.approx(vz, rel=2e-3)


def test_gusty_scenario_is_seeded():
    s = load_scenario("gusty")
    assert s.motor_tau_s == 0.02 and not s.sensors.is_zero and s.disturbance.ramp_s == 2.0
    assert s.true.k_fw_n_s2 == pytest.approx(0.9 * s.nominal.k_fw_n_s2)
    d1, d2, d3 = (s.make_plant(seed=k).disturbance for k in (s.seed, None, s.seed + 1))
    assert d1 is not None and d2 is not None and d3 is not None
    assert d1.force(5.0) == d2.force(5.0) != d3.force(5.0)
    assert d1.force(0.0) == (0.0, 0.0, 0.0)  # ramped in from zero
    a, b = s.make_sensors(), s.make_sensors()
    st = s.make_plant().vehicle_state()
    assert a.measure(st) == b.measure(st) != st


def test_with_uncertainty_rescales_only_the_true_plant():
    s = load_scenario("nominal").with_uncertainty(mass_kg=1.2, k_fw_n_s2=0.8)
    assert s.nominal == VehicleParams()
    assert s.true.mass_kg == pytest.approx(2.4) and s.true.k_fw_n_s2 == pytest.approx(0.8 * 1.3e-5)
    with pytest.raises(InputError, match="unknown parameter 'g_m_s2'"):
        s.with_uncertainty(g_m_s2=2.0)


def test_initial_attitude_from_euler_and_quat(tmp_path: Path):
    p = write(tmp_path, "ground: {enabled: false}\ninitial:\n  roll_deg: 10\n  yaw_deg: -30\n")
    s = load_scenario(p)
    assert s.initial.quat == pytest.approx(from_euler(math.radians(10), 0.0, math.radians(-30)))
    p = write(tmp_path, "initial:\n  quat: [0.0, 0.0, 0.0, 1.0]\n  pos_m: [1, 2, -3]\n  omega_rad_s: [0, 0, 1]\n")
    s = load_scenario(p)
    assert s.initial.quat == (0.0, 0.0, 0.0, 1.0) and s.initial.pos_m == (1.0, 2.0, -3.0)
    assert s.initial.omega_rad_s == (0.0, 0.0, 1.0) and s.name == "x"


def test_defaults_and_numbers_without_a_dot(tmp_path: Path):
    s = load_scenario(write(tmp_path, "vehicle:\n  k_fw_n_s2: 2e-5\nsensors:\nseed: 3\n"))
    assert s.nominal.k_fw_n_s2 == 2e-5 and s.seed == 3 and s.sensors.is_zero
    assert s.control_rate_hz == 1000 and s.ground.enabled


# ------------------------------------------------------------------------------------------ errors
def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "x.yaml"
    p.write_text(text, encoding="utf-8")
    return p


BAD = [
    # (file text, line, message after "file:line: ")
    (
        "seed: 1\ndisturbance:\n  force:\n    z: {type: foo}\n",
        4, "disturbance.force.z.type: unknown value 'foo' (allowed: none, constant, sine, gust)",
    ),
    ("seed: 1\nspeed: 3\n", 2, "speed: unknown key (allowed: name, description, seed, vehicle,"),
    ("vehicle:\n  mass_kg: 2\n  massa: 3\n", 3, "vehicle.massa: unknown key (allowed: mass_kg,"),
    ("vehicle:\n  mass_kg: heavy\n", 2, "vehicle.mass_kg: expected a number, got 'heavy'"),
    ("vehicle:\n  mass_kg: -2\n", 2, "vehicle.mass_kg: -2 out of range (allowed: > 0)"),
    ("vehicle:\n  mass_kg: true\n", 2, "vehicle.mass_kg: expected a number, got 'true'"),
    ("vehicle:\n  mass_kg: .nan\n", 2, "vehicle.mass_kg: expected a finite number"),
    ("vehicle:\n  mass_kg: 20\n", 1, "vehicle: cannot hover: full thrust"),
    ("vehicle:\n  w_min_rad_s: 900\n  w_max_rad_s: 800\n", 3, "vehicle.w_max_rad_s: 800 must exceed w_min_rad_s"),
    ("uncertainty:\n  g_m_s2: 1.4\n", 2, "uncertainty.g_m_s2: unknown key (allowed: mass_kg, jx_kg_m2,"),
    ("uncertainty:\n  mass_kg: 0\n", 2, "uncertainty.mass_kg: 0 out of range (allowed: > 0 and <= 10)"),
    ("physics_rate_hz: 1000\ncontrol_rate_hz: 300\n", 2, "control_rate_hz: 300 does not divide physics_rate_hz"),
    ("physics_rate_hz: 250.5\n", 1, "physics_rate_hz: expected an integer, got '250.5'"),
    ("physics_rate_hz: 0\n", 1, "physics_rate_hz: 0 out of range (allowed: >= 1 and <= 100000)"),
    ("failsafe_timeout_s: -1\n", 1, "failsafe_timeout_s: -1 out of range (allowed: > 0 and <= 3600)"),
    ("ground:\n  enabled: maybe\n", 2, "ground.enabled: expected true or false, got 'maybe'"),
    ("ground: 5\n", 1, "ground: expected a mapping (keys: enabled, z_m), got '5'"),
    ("crash:\n  tilt_deg: 200\n", 2, "crash.tilt_deg: 200 out of range (allowed: > 0 and <= 180)"),
    ("initial:\n  pos_m: [0, 0, 1]\n", 2, "initial.pos_m: z = 1 m is below the ground at ground.z_m = 0"),
    ("initial:\n  pos_m: [0, 0]\n", 2, "initial.pos_m: expected a list of 3 numbers, got a list of 2"),
    ("initial:\n  vel_m_s: [0, x, 0]\n", 2, "initial.vel_m_s[1]: expected a number, got 'x'"),
    ("initial:\n  quat: [1, 0, 0, 0]\n  yaw_deg: 3\n", 3, "initial.yaw_deg: give either quat or roll/pitch/yaw"),
    ("initial:\n  quat: [2, 0, 0, 0]\n", 2, "initial.quat: not a unit quaternion (norm 2"),
    ("initial:\n  pitch_deg: 95\n", 2, "initial.pitch_deg: 95 out of range"),
    ("motor:\n  tau_s: -0.1\n", 2, "motor.tau_s: -0.1 out of range (allowed: >= 0 and <= 10)"),
    (
        "disturbance:\n  torque:\n    x: {type: sine, value: 1}\n",
        3, "disturbance.torque.x.value: not a parameter of type sine (allowed: amplitude, freq_rad_s,",
    ),
    ("disturbance:\n  torque:\n    x: {amplitude: 1}\n", 3, "disturbance.torque.x: missing key 'type'"),
    ("disturbance:\n  force:\n    y:\n      type: gust\n      std: 1\n", 4, "disturbance.force.y: type gust needs key"),
    (
        "disturbance:\n  force:\n    y: {type: gust, std: 1, corr_time_s: 0}\n",
        3, "disturbance.force.y.corr_time_s: 0 out of range (allowed: > 0)",
    ),
    ("disturbance:\n  force:\n    w: {type: none}\n", 3, "disturbance.force.w: unknown key (allowed: x, y, z)"),
    ("sensors:\n  pos_std_m: -0.1\n", 2, "sensors.pos_std_m: -0.1 out of range (allowed: >= 0)"),
    ("seed: -1\n", 1, "seed: -1 out of range (allowed: >= 0 and <= 4294967295)"),
    ("seed: 1\nseed: 2\n", 2, "seed: duplicate key"),
    ("name: [a]\n", 1, "name: expected a string, got a list"),
    ("vehicle:\n  mass_kg: [2\n", 3, "YAML syntax error"),
    ("", 1, "empty scenario file"),
    ("- 1\n- 2\n", 1, "expected a mapping"),
]


@pytest.mark.parametrize(("text", "line", "message"), BAD, ids=[b[2][:40] for b in BAD])
def test_bad_scenario_gives_one_line_error(tmp_path: Path, text: str, line: int, message: str):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(f"{os.path.relpath(path)}:{line}: "), msg
    assert message in msg, msg


def test_unknown_name_and_missing_file():
    with pytest.raises(InputError, match=r"unknown scenario 'nope' \(available: .*nominal.*paper"):
        load_scenario("nope")
    with pytest.raises(InputError, match="no such scenario file"):
        load_scenario("/nonexistent/dir/s.yaml")


def test_shipped_files_document_every_key():
    """Every key accepted by the loader appears in nominal.yaml (the commented reference file)."""
    text = (SCENARIO_DIR / "nominal.yaml").read_text()
    keys = ["name", "description", "seed", "vehicle", "uncertainty", "motor", "tau_s", "disturbance", "ramp_s",
            "force", "torque", "sensors", "ground", "enabled", "z_m", "crash", "speed_m_s", "tilt_deg", "initial",
            "pos_m", "vel_m_s", "roll_deg", "pitch_deg", "yaw_deg", "quat", "omega_rad_s", "physics_rate_hz",
            "control_rate_hz", "failsafe_timeout_s", "constant", "sine", "gust", "amplitude", "freq_rad_s",
            "phase_rad", "offset", "mean", "std", "corr_time_s", "grid_s", "pos_std_m", "vel_std_m_s",
            "att_std_rad", "rate_std_rad_s", *(f for f in VehicleParams.__dataclass_fields__)]
    for k in keys:
        assert k in text, k
