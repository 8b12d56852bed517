"""Trajectory segments: continuity, derivative consistency, shapes, the paper's sine ramp-in, minimum snap."""

from __future__ import annotations

import math
from math import factorial
from pathlib import Path

import numpy as np
import pytest

from rctfc.mission import load_mission, mission_from_data, tilt_rad
from rctfc.mission.minsnap import snap_cost, solve_min_snap
from rctfc.mission.segments import Sine
from rctfc.mission.smooth import s7, s7_integral, s9, wrap_pi

MISSION_DIR = Path(__file__).resolve().parents[1] / "mission"
SHIPPED = sorted(p for p in MISSION_DIR.iterdir() if p.suffix in (".yaml", ".plan", ".waypoints"))
UNITS = {"length": "m", "time": "s", "angle": "deg"}


def mission(segments, start="ground", **top):
    return mission_from_data({"version": 1, "frame": "NED", "units": UNITS, "start": start,
                              "segments": segments, **top}, "<test>")


def knots(traj):
    """Times where a derivative above jerk may jump (segment joins, sine envelope ends)."""
    out = []
    for seg, t0 in zip(traj.segments, traj.starts_s, strict=True):
        out += [t0, t0 + seg.duration_s]
        if isinstance(seg, Sine):
            out += [t0 + seg.ramp_in_s, t0 + seg.duration_s - seg.ramp_out_s]
    return out


def vec(r, name):
    return np.array(getattr(r, name))


# ------------------------------------------------------------------ smoothsteps


@pytest.mark.parametrize("fn,order", [(s7, 3), (s9, 4)])
def test_smoothsteps_are_rest_to_rest(fn, order):
    assert fn(0.0)[0] == 0.0 and fn(1.0)[0] == pytest.approx(1.0)
    for u in (1e-12, 1 - 1e-12):
        assert all(abs(d) < 1e-6 for d in fn(u)[1 : order + 1])
    for u in np.linspace(0.05, 0.95, 19):  # derivatives are the derivatives
        h = 1e-6
        lo, hi, mid = fn(u - h), fn(u + h), fn(u)
        for k in range(4):
            assert (hi[k] - lo[k]) / (2 * h) == pytest.approx(mid[k + 1], rel=1e-6, abs=1e-5)
    assert s7_integral(1.0) == pytest.approx(0.5)
    assert (s7_integral(0.6 + 1e-6) - s7_integral(0.6 - 1e-6)) / 2e-6 == pytest.approx(s7(0.6)[0], rel=1e-7)


def test_wrap_pi():
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_pi(-math.pi) == pytest.approx(-math.pi)
    assert wrap_pi(0.3) == pytest.approx(0.3)


# ------------------------------------------------------------------ every shipped mission


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_mission_is_smooth_everywhere(path):
    """Position, velocity, acceleration and jerk never jump: steps over dt stay within dt * max(next deriv)."""
    traj = load_mission(path).trajectory
    dt = 1e-3
    ts = np.arange(0.0, traj.duration_s, dt)
    samples = [traj.sample(float(t)) for t in ts]
    names = ["pos", "vel", "acc", "jerk", "snap"]
    arr = {n: np.array([getattr(r, n) for r in samples]) for n in names}
    for lower, upper in zip(names[:-1], names[1:], strict=True):
        steps = np.linalg.norm(np.diff(arr[lower], axis=0), axis=1)
        bound = dt * np.max(np.linalg.norm(arr[upper], axis=1)) * 1.01 + 1e-9
        assert steps.max() <= bound, f"{lower} jumps by {steps.max():.3g} at t={ts[np.argmax(steps)]:.3f} s"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_mission_derivatives_match_finite_differences(path):
    traj = load_mission(path).trajectory
    avoid = knots(traj)
    h = 1e-4
    checked = 0
    for t in np.linspace(0.013, traj.duration_s - 0.013, 400):
        if min(abs(t - k) for k in avoid) < 10 * h:
            continue
        lo, mid, hi = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
        for a, b in (("pos", "vel"), ("vel", "acc"), ("acc", "jerk"), ("jerk", "snap")):
            fd = (vec(hi, a) - vec(lo, a)) / (2 * h)
            scale = 1.0 + np.max(np.abs(vec(mid, b)))
            assert np.max(np.abs(fd - vec(mid, b))) < 1e-4 * scale, (a, b, t)
        dyaw = wrap_pi(hi.yaw - lo.yaw) / (2 * h)
        assert dyaw == pytest.approx(mid.yaw_rate, abs=1e-5)
        checked += 1
    assert checked > 300


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_mission_starts_at_rest_at_origin_and_holds_after_end(path):
    m = load_mission(path)
    r0 = m.trajectory.sample(0.0)
    for name in ("pos", "vel", "acc"):
        assert np.allclose(vec(r0, name), 0.0, atol=1e-12), name
    assert m.trajectory.sample(-1.0).pos == r0.pos
    end = m.trajectory.sample(m.duration_s + 5.0)
    assert np.allclose(end.pos, m.segments[-1].end_pos) and end.vel == (0.0, 0.0, 0.0)
    if m.start == "ground":
        assert m.segments[0].kind == "takeoff"


def test_joins_are_continuous_in_a_mixed_mission():
    """All segment types back to back: pos, vel, acc equal on both sides of every join."""
    m = mission([
        {"type": "takeoff", "altitude_m": 2.0},
        {"type": "line", "by_m": [2.0, 1.0, 0.0], "yaw_deg": 45},
        {"type": "circle", "radius_m": 1.5, "speed_m_s": 1.0, "turns": 1.25, "center_bearing_deg": 30},
        {"type": "figure8", "length_m": 4, "width_m": 2, "period_s": 10, "loops": 1, "heading_deg": 20},
        {"type": "helix", "radius_m": 1.0, "period_s": 8, "turns": 1.5, "climb_m": 1.0, "direction": "ccw"},
        {"type": "sine", "duration_s": 12, "amplitude_m": [0.5, 0.3, 0.2], "omega_rad_s": [1, 2, 1.5],
         "phase_deg": [30, 0, 90], "ramp_in_s": 3, "ramp_out_s": 3},
        {"type": "waypoints", "points_m": [[1, 1, -3], [3, 0, -2.5], [0, 0, -2]], "speed_m_s": 1.2},
        {"type": "hover", "duration_s": 1.0, "yaw_deg": -170},
        {"type": "land"},
    ])
    traj = m.trajectory
    eps = 1e-7
    for t0 in traj.starts_s[1:]:
        a, b = traj.sample(t0 - eps), traj.sample(t0 + eps)
        for name in ("pos", "vel", "acc"):
            assert np.max(np.abs(vec(a, name) - vec(b, name))) < 1e-5, (name, t0)
        assert abs(wrap_pi(a.yaw - b.yaw)) < 1e-6
        assert np.allclose(vec(b, "vel"), 0.0, atol=1e-5)  # each segment starts at rest
    for seg in m.segments[1:]:  # each starts where the previous ended
        assert seg.start_pos is not None
    for prev, nxt in zip(m.segments, m.segments[1:], strict=False):
        assert np.allclose(prev.end_pos, nxt.start_pos, atol=1e-9)


# ------------------------------------------------------------------ individual shapes


def test_paper_sine_ramps_in_from_rest_and_is_sin_t_afterwards():
    m = load_mission(MISSION_DIR / "paper_sine.yaml")
    assert m.start == "air" and m.scenario == "paper" and m.duration_s == pytest.approx(30.0)
    traj = m.trajectory
    r0 = traj.sample(0.0)
    for name in ("pos", "vel", "acc", "jerk"):
        assert np.allclose(vec(r0, name), 0.0, atol=1e-12), name
    for t in np.linspace(4.0, 30.0, 101):
        r = traj.sample(float(t))
        assert np.allclose(r.pos, [math.sin(t)] * 3, atol=1e-12)
        assert np.allclose(r.vel, [math.cos(t)] * 3, atol=1e-12)
        assert np.allclose(r.acc, [-math.sin(t)] * 3, atol=1e-12)
        assert np.allclose(r.jerk, [-math.cos(t)] * 3, atol=1e-12)
        assert r.yaw == 0.0 and r.yaw_rate == 0.0
    mid = traj.sample(2.0).pos[0]  # inside the ramp: a smooth blend, below the raw sine
    assert 0.0 < mid < math.sin(2.0)


def test_sine_phase_and_ramp_out_end_at_rest_at_the_start_point():
    m = mission([{"type": "sine", "duration_s": 20, "amplitude_m": 0.5, "frequency_hz": 0.25,
                  "phase_rad": [0.0, 1.0, 2.0], "ramp_in_s": 4, "ramp_out_s": 4},
                 {"type": "hover", "duration_s": 1}], start="air")
    seg = m.segments[0]
    end = seg.sample(seg.duration_s)
    assert np.allclose(end.pos, 0.0, atol=1e-12) and np.allclose(end.vel, 0.0, atol=1e-12)
    r = seg.sample(10.0)
    w = 2 * math.pi * 0.25
    assert np.allclose(r.pos, [0.5 * math.sin(w * 10 + ph) for ph in (0.0, 1.0, 2.0)], atol=1e-12)


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_circle_radius_speed_and_direction(direction):
    m = mission([{"type": "takeoff", "altitude_m": 1.0},
                 {"type": "circle", "radius_m": 2.0, "speed_m_s": 1.5, "turns": 2, "direction": direction,
                  "center_bearing_deg": 90, "ramp_s": 3}])
    seg = m.segments[1]
    center = np.array([0.0, 2.0, -1.0])  # 2 m east of the start
    for tau in np.linspace(0.0, seg.duration_s, 500):
        r = seg.sample(float(tau))
        assert np.linalg.norm(np.array(r.pos) - center) == pytest.approx(2.0, abs=1e-12)
    for tau in np.linspace(3.0, seg.duration_s - 3.0, 100):  # cruise: constant speed, centripetal v^2/r
        r = seg.sample(float(tau))
        assert np.linalg.norm(r.vel) == pytest.approx(1.5, rel=1e-12)
        acc = np.array(r.acc)
        assert np.linalg.norm(acc) == pytest.approx(1.5**2 / 2.0, rel=1e-9)
        assert np.dot(acc, center - np.array(r.pos)) > 0  # points at the centre
    assert np.allclose(seg.end_pos, seg.start_pos, atol=1e-9)  # whole turns end at the start
    r = seg.sample(1.0)  # leaving the start point (due west of the centre): cw heads north, ccw south
    assert (r.vel[0] > 0) == (direction == "cw")
    # time: two turns of 2 pi r at 1.5 m/s plus half of each ramp
    assert seg.duration_s == pytest.approx(2 * 2 * math.pi * 2.0 / 1.5 + 3.0)


def test_helix_climbs_by_climb_m_at_constant_radius():
    m = mission([{"type": "takeoff", "altitude_m": 1.0},
                 {"type": "helix", "radius_m": 1.5, "speed_m_s": 1.2, "turns": 3, "climb_m": 3.0}])
    seg = m.segments[1]
    assert seg.end_pos[2] == pytest.approx(-4.0)
    zs = [seg.sample(float(t)).pos[2] for t in np.linspace(0, seg.duration_s, 300)]
    assert all(b <= a + 1e-12 for a, b in zip(zs, zs[1:], strict=False))  # monotonic climb (z decreasing)
    center = np.array([1.5, 0.0])  # bearing 0: centre north of the start
    for t in np.linspace(0, seg.duration_s, 50):
        p = seg.sample(float(t)).pos
        assert np.linalg.norm(np.array(p[:2]) - center) == pytest.approx(1.5, abs=1e-12)


def test_figure8_extent_and_crossing():
    m = mission([{"type": "takeoff", "altitude_m": 2.0},
                 {"type": "figure8", "length_m": 6.0, "width_m": 3.0, "period_s": 12, "loops": 2,
                  "heading_deg": 90}])
    seg = m.segments[1]
    ps = np.array([seg.sample(float(t)).pos for t in np.linspace(0, seg.duration_s, 4000)])
    # heading 90: the long axis is east, the width is along north
    assert np.max(np.abs(ps[:, 1])) == pytest.approx(3.0, abs=1e-3)
    assert np.max(np.abs(ps[:, 0])) == pytest.approx(1.5, abs=1e-3)
    assert np.allclose(ps[:, 2], -2.0)
    assert np.allclose(seg.end_pos, (0.0, 0.0, -2.0), atol=1e-9)


def test_yaw_turns_the_short_way_and_rate_integrates():
    m = mission([{"type": "takeoff", "altitude_m": 1.0, "yaw_deg": 170},
                 {"type": "hover", "duration_s": 4.0, "yaw_deg": -170}])
    seg = m.segments[1]
    assert seg.sample(0.0).yaw == pytest.approx(math.radians(170))
    mid = seg.sample(2.0).yaw  # passes through 180 deg, not through 0
    assert abs(abs(mid) - math.pi) < 1e-9
    assert seg.sample(4.0).yaw == pytest.approx(math.radians(-170))
    rates = [seg.sample(float(t)).yaw_rate for t in np.linspace(0, 4, 4001)]
    assert np.trapezoid(rates, dx=1e-3) == pytest.approx(math.radians(20), rel=1e-6)


def test_tilt_from_acceleration():
    assert tilt_rad((0.0, 0.0, 0.0)) == 0.0
    assert tilt_rad((9.81 * math.tan(math.radians(30)), 0.0, 0.0)) == pytest.approx(math.radians(30))
    assert tilt_rad((1.0, 0.0, 9.81)) == pytest.approx(math.pi / 2)  # free fall: no thrust direction up


# ------------------------------------------------------------------ minimum snap


def independent_min_snap(points, durations, degree=9, knot1_vel=None):
    """Reference QP: minimise the snap integral over degree-9 legs with only C3 joins (KKT, numpy);
    knot1_vel optionally pins the velocity at the first interior waypoint (another admissible path)."""
    n, nc = len(durations), degree + 1

    def row(s, m):
        r = np.zeros(nc)
        for k in range(m, nc):
            r[k] = factorial(k) / factorial(k - m) * s ** (k - m)
        return r

    hess = np.zeros((nc * n, nc * n))
    for i, t in enumerate(durations):  # in normalised time s = tau / T: cost = T^-7 int (d4p/ds4)^2 ds
        for a in range(4, nc):
            for b in range(4, nc):
                ca, cb = factorial(a) / factorial(a - 4), factorial(b) / factorial(b - 4)
                hess[nc * i + a, nc * i + b] = ca * cb / (a + b - 7) / t**7
    rows, rhs = [], []

    def add(entries, value):
        r = np.zeros(nc * n)
        for leg, vals in entries:
            r[nc * leg : nc * (leg + 1)] += vals
        rows.append(r)
        rhs.append(value)

    pts = np.asarray(points, float)
    for i in range(n):
        add([(i, row(0, 0))], pts[i])
        add([(i, row(1, 0))], pts[i + 1])
    for m in (1, 2, 3):
        add([(0, row(0, m) / durations[0] ** m)], np.zeros(3))
        add([(n - 1, row(1, m) / durations[-1] ** m)], np.zeros(3))
    for j in range(1, n):
        for m in (1, 2, 3):
            add([(j - 1, row(1, m) / durations[j - 1] ** m), (j, -row(0, m) / durations[j] ** m)], np.zeros(3))
    if knot1_vel is not None:
        add([(1, row(0, 1) / durations[1])], np.asarray(knot1_vel, float))
    a = np.array(rows)
    kkt = np.block([[2 * hess, a.T], [a, np.zeros((len(a), len(a)))]])
    sol = np.linalg.solve(kkt, np.vstack([np.zeros((nc * n, 3)), np.array(rhs)]))[: nc * n]
    return [sol[nc * i : nc * (i + 1)] * np.array([t**-k for k in range(nc)])[:, None]
            for i, t in enumerate(durations)]


def test_min_snap_is_the_optimum_of_an_independent_qp():
    pts = [(0, 0, -2), (4, 0, -2), (4, 4, -3), (0, 4, -2.5), (-2, 2, -2), (0, 0, -2)]
    durations = [3.0, 3.5, 3.0, 2.2, 2.5]
    ours, ref = solve_min_snap(pts, durations), independent_min_snap(pts, durations)
    assert snap_cost(ours, durations) == pytest.approx(snap_cost(ref, durations), rel=1e-8)
    for c_ours, c_ref, t in zip(ours, ref, durations, strict=True):
        for tau in np.linspace(0, t, 9):
            p1 = np.polynomial.polynomial.polyval(tau, c_ours)
            p2 = np.polynomial.polynomial.polyval(tau, c_ref)
            assert np.allclose(p1, p2, atol=1e-8)
    # any other admissible path costs more, e.g. one with the velocity at a waypoint pinned differently
    v1 = np.polynomial.polynomial.polyval(0.0, np.polynomial.polynomial.polyder(ours[1]))
    other = independent_min_snap(pts, durations, knot1_vel=v1 + np.array([0.3, -0.2, 0.1]))
    assert snap_cost(other, durations) > snap_cost(ours, durations) * 1.01


def test_waypoints_pass_through_points_at_rest_ends():
    pts = [[4.0, 0.0, -2.0], [4.0, 4.0, -3.0], [0.0, 4.0, -2.5]]
    m = mission([{"type": "takeoff", "altitude_m": 2.0},
                 {"type": "waypoints", "points_m": pts, "durations_s": [4.0, 4.0, 4.0]}])
    seg = m.segments[1]
    t = 0.0
    for p, d in zip(pts, seg.durations_s, strict=True):
        t += d
        assert np.allclose(seg.sample(t).pos, p, atol=1e-9)
    for tau in (0.0, seg.duration_s):
        r = seg.sample(tau)
        for name in ("vel", "acc", "jerk"):
            assert np.allclose(vec(r, name), 0.0, atol=1e-9)


def distance_to_polyline(p, pts):
    best = math.inf
    for a, b in zip(pts, pts[1:], strict=False):
        a, b = np.asarray(a, float), np.asarray(b, float)
        u = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
        best = min(best, float(np.linalg.norm(p - a - u * (b - a))))
    return best


def test_waypoint_corridor_bounds_the_overshoot_and_speed_is_the_peak():
    square = [[10.0, 0.0, -4.0], [10.0, 10.0, -6.0], [0.0, 10.0, -6.0], [-5.0, 5.0, -4.0]]
    devs = {}
    for corridor in (None, 0.5):
        m = mission([{"type": "takeoff", "altitude_m": 4.0},
                     {"type": "waypoints", "points_m": square, "speed_m_s": 2.0, "max_deviation_m": corridor}])
        seg = m.segments[1]
        poly = [(0.0, 0.0, -4.0), *map(tuple, square)]
        ts = np.linspace(0, seg.duration_s, 3000)
        samples = [seg.sample(float(t)) for t in ts]
        devs[corridor] = max(distance_to_polyline(np.array(r.pos), poly) for r in samples)
        assert max(np.linalg.norm(r.vel) for r in samples) == pytest.approx(2.0, rel=1e-3)
        for p in square:  # the given waypoints are still passed through exactly
            assert min(np.linalg.norm(np.array(r.pos) - p) for r in samples) < 0.01
        assert all(tuple(p) in seg.points for p in square)
    assert devs[None] > 2.0  # pure minimum snap swings wide around these corners
    assert devs[0.5] <= 0.5 + 1e-3
