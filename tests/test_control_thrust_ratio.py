"""The specific-thrust estimate rho (rctfc/control/thrust_ratio.py, T1): the step rule, its guards, that in
closed loop it converges to the plant's true (k_fw / m) / (k_fw^N / m^N), and when tuning=auto uses it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.thrust_ratio import ThrustRatio
from rctfc.study.common import PAPER_MISSION, load_trajectory
from sim.scenario import load_scenario

G = 9.81
ROOT = Path(__file__).resolve().parents[1]


def test_one_step_moves_rho_towards_one_plus_v_over_s():
    tr = ThrustRatio(1000.0, 1000.0, G)  # a = 1 - exp(-1): one step moves 63 % of the way
    rho = tr.update(G, -0.5 * G)  # the RCT says the plant falls short by half its thrust: rho -> 0.5
    assert rho == pytest.approx(1.0 - 0.5 * (1.0 - 0.36787944117144233))


def test_rho_is_held_on_the_ground_clamped_and_off_at_zero_bandwidth():
    tr = ThrustRatio(5.0, 1000.0, G, lo=0.5, hi=2.0)
    assert tr.update(0.4 * G, 100.0) == 1.0  # under half the weight: sitting on the ground, no update
    for _ in range(20000):
        tr.update(G, 100.0)
    assert tr.rho == pytest.approx(2.0)  # clamped
    off = ThrustRatio(0.0, 1000.0, G)
    assert off.update(G, -5.0) == 1.0
    with pytest.raises(ValueError):
        ThrustRatio(1.0, 1000.0, G, lo=1.5, hi=2.0)


@pytest.mark.parametrize("k_fw, mass", [(1.3, 0.8), (0.8, 1.3)])
def test_in_closed_loop_rho_finds_the_true_ratio(k_fw: float, mass: float):
    """Paper scenario on a plant with k_fw and m off nominal: over the last period of its 1 rad/s
    disturbances (t = 12-18.3 s) rho averages within 2 % of the true ratio, and the unknown 1 N vertical
    sine moves it by under 8 %; without the option rho stays exactly 1."""
    sc = load_scenario("paper")
    sc = sc.with_uncertainty(**{**sc.uncertainty, "k_fw_n_s2": k_fw, "mass_kg": mass})
    true_rho = (sc.true.k_fw_n_s2 / sc.true.mass_kg) / (sc.nominal.k_fw_n_s2 / sc.nominal.mass_kg)
    traj = load_trajectory(PAPER_MISSION)
    on = make_controller("rct", sc.nominal, 1000, thrust_estimator_rad_s=1.0)
    rho: list[float] = []

    class Probe:
        name = on.name

        def reset(self) -> None:
            on.reset()

        def update(self, state, ref):  # noqa: ANN001, ANN202
            out = on.update(state, ref)
            if state.t_s >= 12.0:
                rho.append(on.position.thrust_ratio.rho)
            return out

    res = run_closed_loop(sc, Probe(), traj, 12.0 + 6.2832, t_from_s=5.0)
    assert not res.crashed
    assert sum(rho) / len(rho) == pytest.approx(true_rho, rel=0.02)
    assert max(abs(r / true_rho - 1.0) for r in rho) < 0.08
    assert abs(true_rho - 1.0) > 0.3  # the test plant really is off nominal
    off = make_controller("rct", sc.nominal, 1000, thrust_estimator_rad_s=0.0)
    run_closed_loop(sc, off, traj, 2.0, t_from_s=1.0)
    assert off.position.thrust_ratio.rho == 1.0


def test_on_by_default_off_in_the_paper_preset_and_where_r1_filters_the_velocity():
    """tuning=auto R4: the stated white 2 cm/s velocity noise of gusty (R1 without R2) turns it off."""
    nominal = load_scenario("paper").nominal
    assert make_controller("rct", nominal, 1000).position.thrust_ratio.w_rad_s == 1.0
    assert make_controller("rct", nominal, 1000, preset="paper").position.thrust_ratio.w_rad_s == 0.0
    noisy = make_controller("rct", nominal, 1000, sensor_vel_std_m_s=0.02)
    assert noisy.auto_tuned["thrust_estimator_rad_s"] == 0.0
    assert noisy.position.thrust_ratio.w_rad_s == 0.0
    kept = make_controller("rct", nominal, 1000, sensor_vel_std_m_s=0.02, thrust_estimator_rad_s=2.0)
    assert kept.position.thrust_ratio.w_rad_s == 2.0  # an option set by the caller is left as set


def test_a_real_flight_reports_the_estimate_in_run_json(tmp_path):
    """Through the real simulator and controller processes (lockstep): the paper scenario's true plant is
    1.4x heavier with the nominal k_fw, so rho = 1/1.4; run.json's controller_estimates reports it."""
    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", "mission/paper_sine.yaml", "--scenario", "paper",
                        "--duration", "12", "--log-dir", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    (run,) = tmp_path.glob("*/run.json")
    est = json.loads(run.read_text())["summary"]["controller_estimates"]
    assert est["thrust_estimator_rad_s"] == 1.0
    assert est["thrust_ratio_rho"] == pytest.approx(1.0 / 1.4, rel=0.05)
