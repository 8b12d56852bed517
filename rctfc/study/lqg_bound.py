"""What any linear controller could do in a gusty scenario: an LQG bound on the horizontal tracking error.

Issue 12 asks gusty for 3D RMS <= 0.03 m with <= 1 % of the control cycles saturated. This study asks
whether that is possible at all, for a controller far better informed than ours: one that knows the true
plant exactly and is the optimal linear controller (LQG) for its gusts and sensor noise. Per horizontal
axis, linearised about hover (NED; the y axis is flown by roll, the x axis by pitch):

    p' = v,   v' = g th + d,   th' = w,   w' = a + d_w,   a' = (u - a) / tau_m
    u: the commanded angular acceleration (rad/s^2), a: the rotors' (first-order motor lag tau_m; a = u when
    the scenario has none); d = the gust force / m: an Ornstein-Uhlenbeck process (std, corr_time_s) through
    (w_s / (s + w_s))^2; d_w = the torque gust / J, taken as white with the OU's low-frequency density (a
    little rougher than the simulated gust: the bound moves by about 3 % without it);
    measured: p, v, th, w with the scenario's white noise per sample at the control rate (density std^2 T).
    Scenarios with anything else (an estimated velocity, biases, random walks, latency, transport delay,
    other disturbance types) are refused: the model would misread them.

sim.disturbance.Gust interpolates its OU grid points (every corr_time_s / 4) with a Catmull-Rom spline:
its spectrum follows the OU's to about 5 rad/s and falls fast above 8 rad/s. w_s = SMOOTH_PER_GRID /
grid_s gives a model no rougher than the spline from 1 to 11.5 rad/s (tests/test_lqg_bound.py), where
the error lives (above, the model keeps < 0.1 % of its low-frequency density); `smooth_rad_s` lets a
caller try others (gusty: w_s 8 rad/s; 12 rad/s is rougher than the spline from 8 rad/s up).

For a penalty lambda the LQG controller minimises E[p^2] + lambda E[u^2]; sweeping lambda traces the least
RMS p for each RMS u (for Gaussian signals no causal controller, linear or not, does better for a given
E[u^2]). The rotors saturate when |u| passes the axis's authority a = 2 l (f_hover - f_min) / J (the
prioritised mixer holds the thrust; f_max - f_hover when that is the smaller room). A linear
controller's u is Gaussian, so an axis saturates a share erfc(a / (sqrt2 sigma_u)) of the cycles; the
bound is the least sqrt(rms_x^2 + rms_y^2) over the two axes' lambdas with the shares' sum within the cap
(saturation judged on the command u, as the simulator counts rotor commands at a limit). Left out, each
of which only makes the real problem harder: the z axis, the mission's own tilt, the thrust the z loop
moves, yaw, the plant's uncertainty (the real controller knows only the nominal vehicle), the take-off.
A nonlinear controller that keeps u bounded is not bounded by this (its u is not Gaussian). A bound
below a target says the target is not excluded, not that any given structure reaches it. The model and
the LQG design live in rctfc/control/lqg_model.py: the controller's xy_law=lqg flies the same design
from the nominal vehicle and the stated specs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rctfc.control.lqg_model import (  # noqa: F401  (the model's names, as the study's API)
    N_STATES,
    SMOOTH_PER_GRID,
    AxisModel,
    care,
    lqg_gains,
    lqg_point,
    lyapunov,
    pair_torque_room_n_m,
    plant,
    saturated_share,
)

if TYPE_CHECKING:
    from sim.scenario import Scenario



def axis_models(sc: Scenario, smooth_rad_s: float | None = None) -> tuple[AxisModel, AxisModel]:
    """(x axis, y axis) of a scenario whose force disturbances are gusts (or none), torque gusts (or none),
    white sensor noise on a measured velocity and no transport delay; ValueError names anything else."""
    s = sc.sensors
    unsupported = [name for name, bad in (
        ("sensors.vel_source estimated", s.vel_source != "measured"),
        ("sensor biases", bool(s.pos_bias_m or s.att_bias_rad or s.rate_bias_rad_s)),
        ("sensor random walks", bool(s.pos_walk_m_sqrt_s or s.rate_walk_rad_s_sqrt_s)),
        ("sensors.latency_s", s.latency_s > 0.0),
        ("transport delay", sc.sensor_delay_s > 0.0 or sc.actuator_delay_s > 0.0),
        ("motor slew limit", sc.motor_slew_rad_s2 > 0.0),
        ("a disturbance other than gust", any(a.type not in ("gust", "none")
                                              for a in (*sc.disturbance.force, *sc.disturbance.torque))),
    ) if bad]
    if unsupported:
        raise ValueError(f"lqg bound: scenario {sc.name!r} has {', '.join(unsupported)} (allowed: gust or no "
                         "disturbances, white noise on measured position, velocity, attitude and rates)")
    p = sc.true
    room = pair_torque_room_n_m(p)
    out = []
    for force, torque, inertia in ((sc.disturbance.force[0], sc.disturbance.torque[1], p.jy_kg_m2),
                                   (sc.disturbance.force[1], sc.disturbance.torque[0], p.jx_kg_m2)):
        corr = force.corr_time_s if force.type == "gust" else 1.0
        grid = force.grid_s if force.type == "gust" and force.grid_s else corr / 4.0
        t_corr = torque.corr_time_s if torque.type == "gust" else 1.0
        out.append(AxisModel(
            p.g_m_s2, (force.std if force.type == "gust" else 0.0) / p.mass_kg, corr,
            smooth_rad_s if smooth_rad_s is not None else SMOOTH_PER_GRID / grid,
            (torque.std if torque.type == "gust" else 0.0) / inertia, t_corr,
            s.pos_std_m, s.vel_std_m_s, s.att_std_rad, s.rate_std_rad_s, float(sc.control_rate_hz),
            room / inertia, sc.motor_tau_s))
    return out[0], out[1]


@dataclass(frozen=True)
class Bound:
    rms_3d_m: float  # sqrt(rms_x^2 + rms_y^2): the horizontal part of the 3D RMS
    rms_x_m: float
    rms_y_m: float
    rms_u_x_rad_s2: float  # RMS commanded angular acceleration
    rms_u_y_rad_s2: float
    saturated_share: float  # of the control cycles, 0..1


def bound(models: tuple[AxisModel, AxisModel], cap: float, lams: np.ndarray | None = None) -> Bound:
    """The least horizontal RMS with the two axes' saturated shares summing to at most cap."""
    lams = np.logspace(-7, 1, 161) if lams is None else lams
    curves = []  # per axis: (rms p, rms u, saturated share) for each penalty
    for m in models:
        points = (lqg_point(m, float(lam)) for lam in lams)
        curves.append([(p, u, saturated_share(m.authority_rad_s2, u)) for p, u in points])
    best: Bound | None = None
    for px, ux, sx in curves[0]:
        if sx > cap:
            continue
        for py, uy, sy in curves[1]:
            r = math.hypot(px, py)
            if sx + sy <= cap and (best is None or r < best.rms_3d_m):
                best = Bound(r, px, py, ux, uy, sx + sy)
    if best is None:
        raise ValueError(f"no penalty keeps the saturated share within {cap}")
    return best
