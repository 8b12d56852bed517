"""The fixed-rate control clock's pure parts (rctfc/node/clock.py) and the safety limits (node/safety.py)."""

import math

import pytest

from rctfc.node.clock import ControlClock, Propagator, VehicleClock
from rctfc.node.safety import Limits, SafetyMonitor
from rctfc.quat import from_euler, to_euler


def test_timesync_offset_from_a_symmetric_round_trip():
    c = VehicleClock()
    # vehicle clock = local + 5 s; 2 ms each way
    ts1 = 1_000_000_000
    assert c.on_timesync(tc1_ns=ts1 + 5_000_000_000 + 2_000_000, ts1_ns=ts1, now_ns=ts1 + 4_000_000)
    assert c.offset_s == pytest.approx(5.0, abs=1e-9)
    assert c.to_vehicle_s(10.0) == pytest.approx(15.0)
    assert c.rtt_s == pytest.approx(0.004)
    # a slow round trip (queued) is not believed
    assert not c.on_timesync(ts1 + 5_000_000_000 + 90_000_000, ts1, ts1 + 100_000_000)
    assert c.offset_s == pytest.approx(5.0, abs=1e-9)


def test_telemetry_envelope_until_timesync_and_when_it_disagrees():
    c = VehicleClock()
    assert c.to_vehicle_s(1.0) is None and c.source == "none"
    c.on_stamp(stamp_s=100.0, arrival_s=1.010)  # 10 ms latency
    c.on_stamp(stamp_s=100.5, arrival_s=1.503)  # 3 ms: the envelope keeps the fastest
    assert c.source == "telemetry" and c.to_vehicle_s(2.0) == pytest.approx(100.997)
    c.on_timesync(tc1_ns=int(50e9), ts1_ns=int(1e9), now_ns=int(1e9) + 1000)  # another clock (50 s)
    assert not c.timesync_consistent and c.source == "telemetry"  # samples would arrive 50 s late
    assert c.to_vehicle_s(2.0) == pytest.approx(100.997)


def test_propagation_to_the_control_instant():
    p = Propagator(mass_kg=2.0, g_m_s2=9.81)
    assert p.state_at(1.0) is None
    p.on_attitude(1.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.5))
    p.on_position(0.98, (1.0, 2.0, -3.0), (1.0, 0.0, 0.0))
    p.set_thrust(2.0 * 9.81)  # hover: no vertical acceleration
    s = p.state_at(1.02)
    assert s.pos_ned_m == pytest.approx((1.04, 2.0, -3.0))  # 40 ms at 1 m/s
    assert to_euler(s.quat)[2] == pytest.approx(0.01)  # 20 ms at 0.5 rad/s yaw rate
    p.set_thrust(0.0)  # free fall
    s = p.state_at(1.08)
    assert s.vel_ned_m_s[2] == pytest.approx(9.81 * 0.1) and s.pos_ned_m[2] == pytest.approx(-3.0 + 0.5 * 9.81 * 0.01)
    p.on_position(0.5, (9.0, 9.0, 9.0), (0.0, 0.0, 0.0))  # older than what we have: ignored
    assert p.pos.t_s == 0.98
    assert p.state_at(1.3) is None  # beyond max_dt_s: stale, not extrapolated


def test_tilted_thrust_accelerates_sideways():
    p = Propagator(mass_kg=1.0, g_m_s2=9.81)
    q = from_euler(0.0, 0.1, 0.0)  # nose up: thrust (body -z) points backwards, -x
    p.on_attitude(0.0, q, (0.0, 0.0, 0.0))
    p.on_position(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    p.set_thrust(10.0)
    s = p.state_at(0.1)
    assert s.vel_ned_m_s[0] == pytest.approx(-10.0 * math.sin(0.1) * 0.1)


def test_control_clock_keeps_its_phase_and_counts_late_ticks():
    c = ControlClock(100.0)
    assert c.due(0.0) and not c.due(0.005) and c.due(0.0101) and not c.due(0.0150)
    assert c.due(0.0201) and c.late == 0
    assert c.due(0.1) and c.late == 1 and not c.due(0.105)  # fell behind: no burst of catch-up ticks


def test_geofence_and_tilt_limits():
    s = SafetyMonitor(Limits(fence_radius_m=2.0, fence_height_m=1.0, tilt_max_rad=math.radians(30)))
    level = (1.0, 0.0, 0.0, 0.0)
    assert s.update((0.0, 0.0, -5.0), level) is None  # sets the origin
    assert s.update((1.9, 0.0, -5.9), level) is None
    assert s.update((1.5, 1.5, -5.0), level).startswith("geofence: 2.12 m from the start")
    t = SafetyMonitor(s.limits)
    t.set_origin((0.0, 0.0, 0.0))
    assert t.update((0.0, 0.0, -1.2), level).startswith("geofence: 1.20 m above")
    u = SafetyMonitor(s.limits)
    assert u.update((0.0, 0.0, 0.0), from_euler(0.6, 0.0, 0.0)).startswith("tilt 34.4 deg")


def test_envelope_follows_a_vehicle_clock_that_falls_behind():
    c = VehicleClock()
    c.on_stamp(10.0, 0.0)  # offset 10 s
    c.on_stamp(10.5, 0.5)
    for k in range(30):  # the vehicle clock now runs 10 % slow
        t = 1.0 + 0.1 * k
        c.on_stamp(10.0 + 0.9 * t + 0.1, t)
    # stamp - arrival is now 10.1 - 0.1 t; the envelope keeps the last two 1 s windows' maximum (t ~ 2 s),
    # not the old 10.0 s, which would put the control instant ahead of the vehicle's clock
    assert 9.75 < c.envelope_s < 9.95


def test_a_clock_estimate_running_ahead_does_not_make_fresh_samples_stale():
    p = Propagator(mass_kg=2.0)
    p.set_thrust(2.0 * 9.81)
    p.on_attitude(10.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), arrival_s=100.0)
    p.on_position(10.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), arrival_s=100.0)
    assert p.state_at(10.5) is None  # by the vehicle clock alone: 0.5 s old
    s = p.state_at(10.5, now_s=100.01)  # but it arrived 10 ms ago: at most 60 ms of propagation
    assert s is not None and s.pos_ned_m[0] == pytest.approx(0.06)
    assert p.state_at(10.5, now_s=100.3) is None  # really old by the local clock as well


def test_a_sample_stamped_ahead_goes_stale_by_its_arrival():
    # One sample stamped 990 s ahead: newer samples (smaller stamps) cannot replace it; by the local clock
    # it is stale after max_dt_s instead of being served, unpropagated, as fresh forever.
    p = Propagator(mass_kg=2.0, max_dt_s=0.2)
    p.on_attitude(1000.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), arrival_s=0.0)
    p.on_position(1000.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), arrival_s=0.0)
    p.on_position(10.0, (5.0, 0.0, 0.0), (0.0, 0.0, 0.0), arrival_s=0.1)  # older stamp: ignored
    assert p.state_at(10.1, now_s=0.1) is not None
    assert p.state_at(10.5, now_s=0.5) is None


def test_fixed_clock_refuses_implausible_state_samples():
    """The fixed clock's gate before the vehicle clock and the propagator (node/fixed_loop.py): a stamp far
    ahead of the vehicle clock or a non-finite value is refused and counted; a normal sample is used."""
    from conftest import ROOT

    from rctfc.link import open_link
    from rctfc.mission import load_mission
    from rctfc.node.fixed_loop import FixedRateLoop
    from rctfc.node.offboard import NodeConfig, OffboardNode

    trajectory = load_mission(str(ROOT / "mission/hover.yaml")).trajectory
    node = OffboardNode(NodeConfig(), controller=None, trajectory=trajectory, output=object())
    node.link = open_link("udpin:127.0.0.1:0")
    try:
        loop = FixedRateLoop(node, 100.0, 2.0, quiet=True)
        mav = node.link.mav
        ok = mav.attitude_quaternion_encode(10_000, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        ok.time_boot_ms = 10_000
        loop._on_message(ok, now=100.0)
        assert loop.prop.att is not None and loop.vclock.to_vehicle_s(100.0) == pytest.approx(10.0)
        ahead = mav.attitude_quaternion_encode(990_000, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # +980 s
        nan = mav.local_position_ned_encode(10_010, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
        loop._on_message(ahead, now=100.01)
        loop._on_message(nan, now=100.01)
        assert loop.prop.att.t_s == pytest.approx(10.0) and loop.prop.pos is None
        assert node.link.counters.implausible == 2 and loop.vclock.to_vehicle_s(100.0) == pytest.approx(10.0)
        assert sum("implausible" in e for e in node.events) == 2
    finally:
        node.link.close()
