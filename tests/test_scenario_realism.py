"""Scenario realism (issue 12.1): transport delays, sensor/estimator model, motor air start and slew,
disturbance onset in the studies, a raw step segment, the shipped stress scenarios."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.tuning import stated_options
from rctfc.errors import InputError
from rctfc.mission import load_mission
from rctfc.plot import load_log
from rctfc.study.common import PAPER_MISSION, Float32Link, load_trajectory
from rctfc.study.montecarlo import draw, perturbed_scenario
from rctfc.types import VehicleState
from rctfc.vehicle import VehicleParams
from sim.plant import GroundConfig, Plant
from sim.rig import DelayLine
from sim.scenario import load_scenario, parse_scenario
from sim.sensors import SensorModel, SensorNoiseConfig, VelocityEstimator

ROOT = Path(__file__).resolve().parents[1]
STRESS = ("paper_mocap", "paper_noisy", "paper_delay", "paper_lag")


def test_delay_line_returns_the_value_pushed_n_calls_earlier() -> None:
    d = DelayLine(3, fill="x")
    assert [d.push(i) for i in range(6)] == ["x", "x", "x", 0, 1, 2]
    assert [DelayLine(0).push(i) for i in range(3)] == [0, 1, 2]


def _free_air(sc_name: str, **changes):  # noqa: ANN202
    return replace(load_scenario(sc_name), **changes)


def test_actuator_delay_switches_the_rotors_exactly_that_late() -> None:
    sc = _free_air("paper", actuator_delay_s=0.005, disturbance=load_scenario("nominal").disturbance)
    rig = sc.make_rig()
    hover = rig.plant.rotor_w
    rig.command((0.6, 0.6, 0.6, 0.6))
    seen = []
    for _ in range(8):
        rig.advance(1, 0.001)
        seen.append(rig.plant.rotor_w[0])
    w = math.sqrt(0.6) * sc.true.w_max_rad_s
    # the command given at t = 0 reaches the rotors at t = 5 ms: steps 0..4 still at hover speed
    assert seen[:5] == [hover[0]] * 5 and seen[5:] == [pytest.approx(w)] * 3


def test_sensor_delay_reports_the_true_state_of_that_long_ago_stamped_now() -> None:
    sc = _free_air("paper", sensor_delay_s=0.003)
    rig = sc.make_rig()
    truth = [rig.plant.vehicle_state()]
    for _ in range(10):
        rig.command((0.2, 0.3, 0.4, 0.5))
        rig.advance(1, 0.001)
        truth.append(rig.plant.vehicle_state())
    m = rig.measure()
    assert m.t_s == pytest.approx(0.010)
    assert m.pos_ned_m == truth[7].pos_ned_m and m.omega_frd_rad_s == truth[7].omega_frd_rad_s
    assert m.pos_ned_m != truth[10].pos_ned_m


def test_no_delay_rig_is_the_plain_exchange() -> None:
    sc = load_scenario("paper")
    rig, plant = sc.make_rig(), sc.make_plant()
    for k in range(50):
        c = (0.3 + 0.001 * k, 0.31, 0.32, 0.33)
        rig.command(c)
        plant.command_rotors(c)
        rig.advance(1, 0.001)
        plant.step(0.001)
    assert rig.measure() == plant.vehicle_state()


def test_delays_must_be_whole_physics_steps_with_a_one_line_error() -> None:
    text = "physics_rate_hz: 1000\ntransport:\n  sensor_delay_s: 0.0025\n"
    with pytest.raises(InputError, match=r"^s.yaml:3: transport.sensor_delay_s: 0.0025 s is not a whole number"):
        parse_scenario(text, "s.yaml")
    with pytest.raises(InputError, match=r"transport.bogus_s: unknown key"):
        parse_scenario("transport:\n  bogus_s: 0.001\n", "s.yaml")
    with pytest.raises(InputError, match=r"sensors.vel_source: unknown value 'magic'"):
        parse_scenario("sensors:\n  vel_source: magic\n", "s.yaml")
    with pytest.raises(InputError, match=r"sensors.estimator_bandwidth_rad_s: 600 too fast"):
        parse_scenario("sensors:\n  estimator_bandwidth_rad_s: 600\n", "s.yaml")
    with pytest.raises(InputError, match=r"motor.slew_rad_s2: -1 out of range"):
        parse_scenario("motor:\n  slew_rad_s2: -1\n", "s.yaml")


STILL = VehicleState(0.0, (1.0, 2.0, -3.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_sensor_bias_is_constant_per_flight_and_seeded() -> None:
    cfg = SensorNoiseConfig(pos_bias_m=0.01, rate_bias_rad_s=0.002)
    a, b = SensorModel(cfg, seed=1), SensorModel(cfg, seed=2)
    ma = [a.measure(STILL) for _ in range(5)]
    assert len({m.pos_ned_m for m in ma}) == 1 and ma[0].pos_ned_m != STILL.pos_ned_m
    assert b.measure(STILL).pos_ned_m != ma[0].pos_ned_m
    assert SensorModel(cfg, seed=1).measure(STILL) == ma[0]


def test_random_walk_grows_like_sqrt_time() -> None:
    walk, rate, n = 0.01, 1000.0, 400
    ends = []
    for seed in range(60):
        s = SensorModel(SensorNoiseConfig(pos_walk_m_sqrt_s=walk), seed=seed, rate_hz=rate)
        for _ in range(n):
            m = s.measure(STILL)
        ends.extend(np.subtract(m.pos_ned_m, STILL.pos_ned_m))
    expected = walk * math.sqrt(n / rate)
    assert 0.8 * expected < float(np.std(ends)) < 1.2 * expected


def _estimator_vel_std(sigma: float, w: float, rate: float) -> float:
    """Steady-state std of the estimator's velocity for white position noise: discrete Lyapunov equation
    of the filter's error dynamics, solved by iteration (independent of VelocityEstimator's code)."""
    dt = 1.0 / rate
    gain = np.array([[math.sqrt(2.0) * w * dt], [w * w * dt]])  # predict (constant velocity), then correct
    a = (np.eye(2) - gain @ np.array([[1.0, 0.0]])) @ np.array([[1.0, dt], [0.0, 1.0]])
    b = gain
    p = np.zeros((2, 2))
    for _ in range(20000):
        p = a @ p @ a.T + sigma**2 * (b @ b.T)
    return float(math.sqrt(p[1, 1]))


def test_velocity_estimate_noise_follows_from_the_position_noise() -> None:
    sigma, w, rate = 0.01, 20.0, 1000.0
    cfg = SensorNoiseConfig(pos_std_m=sigma, vel_source="estimated", estimator_bandwidth_rad_s=w)
    s = SensorModel(cfg, seed=3, rate_hz=rate)
    vel = np.array([s.measure(STILL).vel_ned_m_s for _ in range(20000)])[2000:]
    expected = _estimator_vel_std(sigma, w, rate)
    assert 0.85 * expected < float(np.std(vel)) < 1.15 * expected
    assert abs(float(np.mean(vel))) < 0.2 * expected
    # and it follows a real motion (constant acceleration) without lag once settled
    est = VelocityEstimator(w, rate)
    for k in range(3000):
        t = k / rate
        v = est.update((0.5 * t * t, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert v[0] == pytest.approx(t, abs=1e-6)


def test_air_start_rotors_spin_at_hover_so_a_lagging_vehicle_does_not_drop() -> None:
    sc = replace(load_scenario("paper_lag"), disturbance=load_scenario("nominal").disturbance)
    p = sc.true
    hover = math.sqrt(p.mass_kg * p.g_m_s2 / (4.0 * p.k_fw_n_s2))
    c = hover * hover / p.w2_max
    air = sc.make_plant()
    cold = Plant(p, motor_tau_s=sc.motor_tau_s, ground=sc.ground)  # rotors from 0 rad/s, as before
    assert air.rotor_w == pytest.approx((hover,) * 4) and cold.rotor_w == (0.0,) * 4
    for plant in (air, cold):
        for _ in range(500):
            plant.command_rotors((c, c, c, c))
            plant.step(0.001)
    assert abs(air.pos[2]) < 1e-9 and cold.pos[2] > 0.03


def _lag_slew_euler(w0: float, wc: float, t: float, tau: float, slew: float, n: int = 200000) -> float:
    w, h = w0, t / n
    for _ in range(n):
        w += h * max(-slew, min(slew, (wc - w) / tau))
    return w


@pytest.mark.parametrize("tau", [0.0, 0.02])
def test_rotor_slew_limit_is_exact(tau: float) -> None:
    params = VehicleParams()
    plant = Plant(params, motor_tau_s=tau, motor_slew_rad_s2=5000.0, ground=GroundConfig(enabled=False))
    plant.command_rotors((1.0, 1.0, 1.0, 1.0))
    w0 = plant.rotor_w[0]
    plant.step(0.02)
    w_max = params.w_max_rad_s
    if tau == 0.0:
        assert plant.rotor_w[0] == pytest.approx(w0 + 5000.0 * 0.02)
    else:
        assert plant.rotor_w[0] == pytest.approx(_lag_slew_euler(w0, w_max, 0.02, tau, 5000.0), rel=1e-4)
        for _ in range(100):
            plant.step(0.01)
        assert plant.rotor_w[0] == pytest.approx(w_max, rel=1e-6)


def test_montecarlo_onset_step_starts_the_disturbance_at_full_size() -> None:
    base = load_scenario("paper")
    d = draw(0, 0)
    ramp = perturbed_scenario(base, d, "ramp").make_plant().disturbance
    step = perturbed_scenario(base, d, "step").make_plant().disturbance
    assert ramp.force(0.0) == (0.0, 0.0, 0.0)
    assert all(abs(f) > 1e-3 for f in step.force(0.0))


def test_step_segment_jumps_and_holds(tmp_path: Path) -> None:
    f = tmp_path / "step.yaml"
    f.write_text("version: 1\nframe: NED\nunits: {length: m, time: s, angle: deg}\nsegments:\n"
                 "  - type: takeoff\n    altitude_m: 1.0\n  - type: step\n    by_m: [0.1, 0, 0]\n"
                 "    duration_s: 3\n")
    m = load_mission(f)
    traj = m.trajectory
    t0 = traj.starts_s[1]
    assert traj.sample(t0 - 1e-6).pos == pytest.approx((0.0, 0.0, -1.0), abs=1e-6)
    after = traj.sample(t0 + 1e-6)
    assert after.pos == pytest.approx((0.1, 0.0, -1.0)) and after.vel == (0.0, 0.0, 0.0)
    f.write_text(f.read_text().replace("by_m: [0.1, 0, 0]", "by_m: [0, 0, 0]"))
    with pytest.raises(InputError, match="zero-size step"):
        load_mission(f)


@pytest.mark.parametrize("name", STRESS)
def test_shipped_stress_scenarios_load_with_their_feature(name: str) -> None:
    sc = load_scenario(name)
    paper = load_scenario("paper")
    assert sc.true == paper.true and sc.disturbance == paper.disturbance
    feature = {
        "paper_mocap": sc.sensors.pos_std_m == 0.001 and sc.sensors.rate_std_rad_s == 0.003
        and sc.sensors.att_std_rad == pytest.approx(math.radians(0.05), rel=1e-3),
        "paper_noisy": sc.sensors.pos_std_m == 0.01 and sc.sensors.rate_std_rad_s == 0.03,
        "paper_delay": sc.sensor_delay_s == 0.005 and sc.actuator_delay_s == 0.005,
        "paper_lag": sc.motor_tau_s == 0.04,
    }[name]
    assert feature


def test_lockstep_processes_honour_the_transport_delay_like_the_in_process_loop(tmp_path: Path) -> None:
    """The same Rig in both loops: the real processes fly paper_delay as the in-process loop does (float32
    state), and differently from the undelayed paper scenario."""
    proc = subprocess.run(
        [sys.executable, "-m", "rctfc", "fly", "mission/paper_sine.yaml", "--scenario", "paper_delay",
         "--duration", "8", "--log-dir", str(tmp_path), "--no-color"],
        cwd=ROOT, capture_output=True, text=True, timeout=240,
    )
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    d = load_log(folder)
    lockstep = np.stack([d.cols[f"c{i}"] for i in range(1, 5)], axis=1)[: len(d.t) - 1]
    traj = load_trajectory(PAPER_MISSION)

    def in_process(name: str) -> np.ndarray:
        sc = load_scenario(name)
        told = stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s)  # what rctfc fly tells the node
        return run_closed_loop(sc, Float32Link(make_controller("rct", sc.nominal, 1000, **told)), traj, 8.0).rotor_cmd

    # measured: 1e-5 (the CSV's 9 digits) against paper_delay, 0.59 against paper
    assert lockstep.shape == (8000, 4)
    assert np.max(np.abs(lockstep - in_process("paper_delay"))) < 1e-4
    assert np.max(np.abs(lockstep - in_process("paper"))) > 1e-2
