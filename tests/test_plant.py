"""The plant against closed-form cases of eqs (1)-(5)."""

from __future__ import annotations

import math

import pytest

from rctfc.quat import from_euler, qconj, qmul, rotate
from rctfc.vehicle import VehicleParams
from sim.disturbance import Constant, Disturbance, Vec3Signal, Zero
from sim.plant import GroundConfig, InitialState, Plant

P = VehicleParams()
DT = 1e-3
NO_GROUND = GroundConfig(enabled=False)


def run(plant: Plant, seconds: float, dt: float = DT) -> None:
    for _ in range(round(seconds / dt)):
        plant.step(dt)


def hover_cmd(p: VehicleParams = P) -> float:
    return p.hover_w_rad_s**2 / p.w2_max


def test_free_fall_matches_g_t2_over_2():
    plant = Plant(P, ground=NO_GROUND)
    plant.command_rotors(None)
    run(plant, 1.5)
    t = plant.t_s
    assert t == pytest.approx(1.5)
    assert plant.pos[2] == pytest.approx(0.5 * P.g_m_s2 * t * t, rel=1e-9)
    assert plant.vel[2] == pytest.approx(P.g_m_s2 * t, rel=1e-9)
    assert plant.pos[0] == plant.pos[1] == 0.0
    assert plant.rotor_w == (0.0, 0.0, 0.0, 0.0)
    assert not plant.armed


def test_hover_at_predicted_rotor_speed_stays_put():
    plant = Plant(P, ground=NO_GROUND)
    plant.command_rotors((hover_cmd(),) * 4)
    run(plant, 5.0)
    w_hover = math.sqrt(P.mass_kg * P.g_m_s2 / (4 * P.k_fw_n_s2))
    assert plant.rotor_w == pytest.approx((w_hover,) * 4, rel=1e-12)
    assert plant.thrust_n == pytest.approx(P.mass_kg * P.g_m_s2, rel=1e-12)
    assert max(abs(a) for a in plant.pos) < 1e-9
    assert max(abs(a) for a in plant.vel) < 1e-9
    assert plant.quat == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12)
    assert plant.accel_ned == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_full_thrust_climb_acceleration():
    plant = Plant(P, ground=NO_GROUND)
    plant.command_rotors((1.0,) * 4)
    run(plant, 1.0)
    a = 4 * P.k_fw_n_s2 * P.w_max_rad_s**2 / P.mass_kg - P.g_m_s2  # upward, so NED z decreases
    assert plant.vel[2] == pytest.approx(-a * 1.0, rel=1e-9)
    assert plant.pos[2] == pytest.approx(-0.5 * a, rel=1e-9)
    assert plant.accel_ned[2] == pytest.approx(-a, rel=1e-9)


# rotor i raised above the others -> sign of angular acceleration (roll, pitch, yaw), eq (3)
TORQUE_SIGNS = {0: (0, 1, 1), 1: (1, 0, -1), 2: (0, -1, 1), 3: (-1, 0, -1)}


@pytest.mark.parametrize("rotor", [0, 1, 2, 3])
def test_single_rotor_torque_sign_and_size(rotor: int):
    plant = Plant(P, ground=NO_GROUND)
    c = [hover_cmd()] * 4
    c[rotor] *= 1.2
    plant.command_rotors(tuple(c))
    plant.step(DT)
    df = P.k_fw_n_s2 * P.w2_max * (c[rotor] - hover_cmd())  # extra thrust of that rotor, N
    l_rc, k = P.arm_length_m, P.k_fm_m
    expected_tau = [
        (0.0, l_rc * df, k * df),
        (l_rc * df, 0.0, -k * df),
        (0.0, -l_rc * df, k * df),
        (-l_rc * df, 0.0, -k * df),
    ][rotor]
    inertia = (P.jx_kg_m2, P.jy_kg_m2, P.jz_kg_m2)
    for axis in range(3):
        sign = TORQUE_SIGNS[rotor][axis]
        w = plant.omega[axis]
        if sign == 0:
            assert abs(w) < 1e-9
        else:
            assert math.copysign(1, w) == sign
            assert w == pytest.approx(expected_tau[axis] / inertia[axis] * DT, rel=1e-6)


def test_rotor_geometry_matches_cross_product():
    """tau = r_i x F_i for a "+" frame with rotor 1 front, 2 left, 3 behind, 4 right (FRD)."""
    f, l_rc = 1.0, P.arm_length_m
    arms = [(l_rc, 0.0, 0.0), (0.0, -l_rc, 0.0), (-l_rc, 0.0, 0.0), (0.0, l_rc, 0.0)]
    for i, r in enumerate(arms):
        fx, fy, fz = (0.0, 0.0, -f)  # thrust along body -z
        tau = (r[1] * fz - r[2] * fy, r[2] * fx - r[0] * fz, r[0] * fy - r[1] * fx)
        for axis in (0, 1):
            assert math.copysign(1, tau[axis]) * (abs(tau[axis]) > 0) == TORQUE_SIGNS[i][axis]


def test_thrust_tilts_with_attitude():
    """Nose up (pitch > 0) points the thrust backwards: NED x acceleration -f_T sin(pitch) / m."""
    pitch = math.radians(10.0)
    plant = Plant(P, ground=NO_GROUND, initial=InitialState(quat=from_euler(0.0, pitch, 0.0)))
    plant.command_rotors((hover_cmd(),) * 4)
    ax, ay, az = plant.accel_ned
    assert ax == pytest.approx(-P.g_m_s2 * math.sin(pitch), rel=1e-12)
    assert ay == pytest.approx(0.0, abs=1e-12)
    assert az == pytest.approx(P.g_m_s2 * (1 - math.cos(pitch)), rel=1e-12)


def test_torque_free_spin_conserves_energy_and_momentum():
    p = VehicleParams(jx_kg_m2=1.0, jy_kg_m2=2.0, jz_kg_m2=3.0)
    w0 = (0.3, 1.0, 0.2)  # close to the unstable intermediate axis: it tumbles
    plant = Plant(p, ground=NO_GROUND, initial=InitialState(omega_rad_s=w0), crash_tilt_rad=None)
    inertia = (p.jx_kg_m2, p.jy_kg_m2, p.jz_kg_m2)

    def energy() -> float:
        return 0.5 * sum(j * w * w for j, w in zip(inertia, plant.omega, strict=True))

    def momentum_ned() -> tuple[float, float, float]:
        return rotate(plant.quat, tuple(j * w for j, w in zip(inertia, plant.omega, strict=True)))

    e0, l0 = energy(), momentum_ned()
    max_norm_err = 0.0
    w_seen = []
    for _ in range(20):
        run(plant, 1.0)
        max_norm_err = max(max_norm_err, abs(math.sqrt(sum(a * a for a in plant.quat)) - 1.0))
        w_seen.append(plant.omega[1])
    assert energy() == pytest.approx(e0, rel=1e-9)
    assert momentum_ned() == pytest.approx(l0, rel=1e-8, abs=1e-9)
    assert max_norm_err < 1e-12
    assert min(w_seen) < 0.0 < max(w_seen)  # it did tumble (omega_y changed sign)
    assert plant.crashed is None


def test_quaternion_kinematics_constant_rate():
    """Eq (2) with a constant body rate: q(t) = q0 (x) exp(w t / 2)."""
    w = (0.4, -0.7, 1.1)
    p = VehicleParams(jx_kg_m2=1.0, jy_kg_m2=1.0, jz_kg_m2=1.0)  # spherical J: rate stays constant
    q0 = from_euler(0.1, 0.2, 0.3)
    plant = Plant(p, ground=NO_GROUND, initial=InitialState(quat=q0, omega_rad_s=w), crash_tilt_rad=None)
    run(plant, 3.0)
    n = math.sqrt(sum(a * a for a in w))
    t = plant.t_s
    s = math.sin(0.5 * n * t) / n
    expected = qmul(q0, (math.cos(0.5 * n * t), w[0] * s, w[1] * s, w[2] * s))
    assert plant.quat == pytest.approx(expected, abs=1e-10)
    assert plant.omega == pytest.approx(w, abs=1e-12)


def test_starts_at_rest_on_the_ground_and_cannot_sink():
    plant = Plant(P)
    assert plant.on_ground
    plant.command_rotors(None)
    run(plant, 1.0)
    assert plant.on_ground and plant.pos == (0.0, 0.0, 0.0) and plant.vel == (0.0, 0.0, 0.0)
    assert plant.crashed is None


def test_stays_on_ground_below_weight_lifts_off_above():
    plant = Plant(P)
    plant.command_rotors((0.95 * hover_cmd(),) * 4)
    run(plant, 1.0)
    assert plant.on_ground and plant.pos[2] == 0.0
    plant.command_rotors((1.1 * hover_cmd(),) * 4)
    t_lift = plant.t_s
    run(plant, 1.0)
    assert not plant.on_ground
    a_up = 0.1 * P.g_m_s2  # 10 % more thrust than weight
    assert plant.vel[2] == pytest.approx(-a_up * (plant.t_s - t_lift), rel=1e-9)
    assert plant.pos[2] == pytest.approx(-0.5 * a_up * (plant.t_s - t_lift) ** 2, rel=1e-9)


def test_ground_holds_level_attitude_and_keeps_yaw():
    q = from_euler(math.radians(5), math.radians(-3), math.radians(40))
    plant = Plant(P, initial=InitialState(quat=q))
    assert plant.on_ground
    assert plant.quat == pytest.approx(from_euler(0.0, 0.0, math.radians(40)), abs=1e-12)
    c = [hover_cmd() * 0.5] * 4
    c[0] *= 1.5  # differential thrust on the ground does not rotate it
    plant.command_rotors(tuple(c))
    run(plant, 0.5)
    assert plant.omega == (0.0, 0.0, 0.0)


def test_soft_landing_is_not_a_crash():
    drop = 0.1  # m above the ground: impact at sqrt(2 g h) = 1.4 m/s < 2 m/s
    plant = Plant(P, initial=InitialState(pos_m=(0.0, 0.0, -drop)))
    assert not plant.on_ground
    plant.command_rotors(None)
    lowest = -1.0
    for _ in range(1000):
        plant.step(DT)
        lowest = max(lowest, plant.pos[2])
    assert lowest <= 0.0
    assert plant.on_ground and plant.crashed is None
    assert plant.pos[2] == 0.0 and plant.vel == (0.0, 0.0, 0.0)


def test_hard_landing_is_a_crash_and_never_sinks():
    ground = GroundConfig(z_m=0.5, crash_speed_m_s=2.0)  # ground plane moved 0.5 m down
    plant = Plant(P, ground=ground, initial=InitialState(pos_m=(0.0, 0.0, -1.0)))  # 1.5 m drop: 5.4 m/s
    plant.command_rotors(None)
    for _ in range(1500):
        plant.step(DT)
        assert plant.pos[2] <= 0.5
    assert plant.on_ground and plant.pos[2] == 0.5
    assert plant.crashed is not None and "ground" in plant.crashed
    speed = float(plant.crashed.split(" at ")[1].split()[0])
    assert speed == pytest.approx(math.sqrt(2 * P.g_m_s2 * 1.5), rel=0.01)
    # a crashed vehicle's rotors are cut: full thrust does nothing
    plant.command_rotors((1.0,) * 4)
    run(plant, 0.5)
    assert plant.on_ground and plant.rotor_w == (0.0, 0.0, 0.0, 0.0)


def test_crash_speed_is_configurable():
    ground = GroundConfig(crash_speed_m_s=10.0)
    plant = Plant(P, ground=ground, initial=InitialState(pos_m=(0.0, 0.0, -1.5)))
    run(plant, 1.0)
    assert plant.on_ground and plant.crashed is None


def test_tilt_past_90_deg_is_a_crash():
    plant = Plant(P, ground=NO_GROUND, initial=InitialState(omega_rad_s=(3.0, 0.0, 0.0)))
    plant.command_rotors((hover_cmd(),) * 4)
    crashed_at = None
    for _ in range(1000):
        plant.step(DT)
        if plant.crashed and crashed_at is None:
            crashed_at = plant.t_s
    assert plant.crashed is not None and "tilt" in plant.crashed
    assert crashed_at == pytest.approx((math.pi / 2) / 3.0, abs=2 * DT)
    assert plant.rotor_w == (0.0, 0.0, 0.0, 0.0)


def test_initial_state_below_ground_is_rejected():
    with pytest.raises(ValueError, match="below the ground"):
        Plant(P, initial=InitialState(pos_m=(0.0, 0.0, 0.2)))


def test_motor_lag_time_constant():
    tau = 0.05
    plant = Plant(P, ground=NO_GROUND, motor_tau_s=tau)
    plant.command_rotors((1.0,) * 4)
    W = P.w_max_rad_s
    for _ in range(3):
        run(plant, tau)
        t = plant.t_s
        assert plant.rotor_w[0] == pytest.approx(W * (1 - math.exp(-t / tau)), rel=1e-9)
    # velocity: v_z(t) = g t - (4 k_fw / m) int_0^t w(s)^2 ds, w = W (1 - e^(-s/tau)) (RK4 sees the lag)
    t = plant.t_s
    integral = W * W * (t - 2 * tau * (1 - math.exp(-t / tau)) + 0.5 * tau * (1 - math.exp(-2 * t / tau)))
    vz = P.g_m_s2 * t - 4 * P.k_fw_n_s2 / P.mass_kg * integral
    assert plant.vel[2] == pytest.approx(vz, rel=1e-7)
    # spin-down after disarm follows the same lag
    w_before = plant.rotor_w[0]
    plant.command_rotors(None)
    run(plant, tau)
    assert plant.rotor_w[0] == pytest.approx(w_before * math.exp(-1.0), rel=1e-9)


def test_ideal_rotors_follow_the_command_at_once():
    plant = Plant(P, ground=NO_GROUND)
    plant.command_rotors((0.25, 0.5, 0.75, 1.0))
    plant.step(DT)
    assert plant.rotor_w == pytest.approx(tuple(math.sqrt(c) * P.w_max_rad_s for c in (0.25, 0.5, 0.75, 1.0)))


def test_command_clipping_and_validation():
    plant = Plant(P, ground=NO_GROUND)
    plant.command_rotors((0.0, -1.0, 2.0, 0.5))
    plant.step(DT)
    assert plant.rotor_w[:3] == pytest.approx((P.w_min_rad_s, P.w_min_rad_s, P.w_max_rad_s))
    assert plant.cmd_saturated and plant.armed
    plant.command_rotors((0.5,) * 4)
    assert not plant.cmd_saturated
    with pytest.raises(ValueError):
        plant.command_rotors((0.5, math.nan, 0.5, 0.5))
    with pytest.raises(ValueError):
        plant.command_rotors((0.5, 0.5, 0.5))
    with pytest.raises(ValueError):
        plant.step(0.0)


def test_constant_disturbances_inertial_force_and_body_torque():
    """d_f acts in NED whatever the attitude, d_tau about body axes (yawed 90 deg here)."""
    dist = Disturbance(Vec3Signal(Constant(1.0), Zero(), Zero()), Vec3Signal(Constant(0.1), Zero(), Zero()))
    q = from_euler(0.0, 0.0, math.pi / 2)
    plant = Plant(P, ground=NO_GROUND, disturbance=dist, initial=InitialState(quat=q), crash_tilt_rad=None)
    plant.command_rotors((hover_cmd(),) * 4)
    plant.step(DT)
    assert plant.omega[0] == pytest.approx(0.1 / P.jx_kg_m2 * DT, rel=1e-9)
    assert abs(plant.omega[1]) < 1e-15 and abs(plant.omega[2]) < 1e-15
    force_only = Disturbance(dist.force, Vec3Signal(Zero(), Zero(), Zero()))
    plant2 = Plant(P, ground=NO_GROUND, disturbance=force_only, initial=InitialState(quat=q))
    plant2.command_rotors((hover_cmd(),) * 4)
    run(plant2, 1.0)
    assert plant2.pos[0] == pytest.approx(0.5 * 1.0 / P.mass_kg, rel=1e-9)
    assert abs(plant2.pos[1]) < 1e-12


def test_snapshot_restore_and_reset_are_exact():
    dist = Disturbance(
        Vec3Signal(Constant(0.3), Zero(), Constant(-0.2)), Vec3Signal(Zero(), Constant(0.05), Zero())
    )
    plant = Plant(P, ground=NO_GROUND, disturbance=dist, motor_tau_s=0.02)
    plant.command_rotors((0.33, 0.32, 0.31, 0.30))
    run(plant, 0.2)
    snap = plant.snapshot()
    run(plant, 0.3)
    after = plant.snapshot()
    plant.restore(snap)
    run(plant, 0.3)
    assert plant.snapshot() == after
    plant.reset()
    assert plant.t_s == 0.0 and plant.pos == (0.0, 0.0, 0.0) and plant.rotor_w == (0.0, 0.0, 0.0, 0.0)
    assert not plant.armed and plant.crashed is None


def test_vehicle_state_is_the_true_state():
    q = from_euler(0.1, 0.0, 0.0)
    plant = Plant(P, ground=NO_GROUND, initial=InitialState(quat=q, omega_rad_s=(0.1, 0.2, 0.3)))
    plant.command_rotors((hover_cmd(),) * 4)
    run(plant, 0.1)
    s = plant.vehicle_state()
    assert (s.t_s, s.pos_ned_m, s.vel_ned_m_s, s.quat, s.omega_frd_rad_s) == (
        plant.t_s, plant.pos, plant.vel, plant.quat, plant.omega
    )
    assert qmul(qconj(s.quat), s.quat) == pytest.approx((1.0, 0.0, 0.0, 0.0))
