"""Normalized setpoints shared by the controller's output stages and the simulator's input stages.

One definition, used on both sides of the link (issue 11), for a "+" quadrotor with the rotor command
c_i in [0, 1] meaning w_i^2 = c_i w_max^2 (rctfc/vehicle.py), so that thrust is linear in c_i:

- Collective thrust (SET_ATTITUDE_TARGET.thrust, group-0 control 3): T in [0, 1] is the mean rotor
  command, f_T = T f_max with f_max = 4 k_fw w_max^2 (N). The hover throttle is T_hover = m g / f_max;
  it is what PX4 publishes as MPC_THR_HOVER and ArduPilot as MOT_THST_HOVER. A controller that only
  knows T_hover (a real vehicle) maps f_T -> T = T_hover f_T / (m g) with its nominal mass.
- Group-0 torques (SET_ACTUATOR_CONTROL_TARGET group 0 as PX4 <= 1.13 defines it; controls 0-2 =
  roll, pitch, yaw in [-1, 1], control 3 = thrust in [0, 1]). The mixer of a "+" frame is
        c1 = T + p/2 + y/2,  c2 = T + r/2 - y/2,  c3 = T - p/2 + y/2,  c4 = T - r/2 - y/2
  (rotor 1 front, 2 left, 3 behind, 4 right), so that full roll r = 1 at T = 1/2 drives one rotor to
  w_max and its opposite to zero. In physical units (eqs 3-5):
        tau_x = r l k_fw w_max^2,  tau_y = p l k_fw w_max^2,  tau_z = y 2 k_fm k_fw w_max^2.
  Any four rotor commands in [0, 1] have group-0 values in range (mix_group0 inverts unmix_group0
  exactly). A real PX4 mixer also desaturates; that is the simulator's business (sim/).

Pure functions, plain floats, SI units, FRD body torques.
"""

from __future__ import annotations

from rctfc.quat import Vec3
from rctfc.vehicle import VehicleParams

Rotor4 = tuple[float, float, float, float]


def max_thrust_n(p: VehicleParams) -> float:
    """f_max = 4 k_fw w_max^2 (N): the collective thrust at T = 1."""
    return 4.0 * p.k_fw_n_s2 * p.w2_max


def hover_throttle(p: VehicleParams) -> float:
    """T_hover = m g / f_max: the normalized thrust that carries the weight (MPC_THR_HOVER, MOT_THST_HOVER)."""
    return p.mass_kg * p.g_m_s2 / max_thrust_n(p)


def thrust_to_normalized(thrust_n: float, mass_kg: float, hover: float, g_m_s2: float = 9.81) -> float:
    """f_T (N) -> T = T_hover f_T / (m g), unclipped (the caller clips into [0, 1] and reports it)."""
    return hover * thrust_n / (mass_kg * g_m_s2)


def normalized_to_thrust(t: float, mass_kg: float, hover: float, g_m_s2: float = 9.81) -> float:
    """Inverse of thrust_to_normalized: T -> f_T (N)."""
    return t * mass_kg * g_m_s2 / hover


def max_torque_nm(p: VehicleParams) -> Vec3:
    """Body torque (N m, FRD) at group-0 roll, pitch, yaw = 1: (l k_fw w_max^2, l k_fw w_max^2, 2 k_fm k_fw w_max^2)."""
    lk = p.arm_length_m * p.k_fw_n_s2 * p.w2_max
    return (lk, lk, 2.0 * p.k_fm_m * p.k_fw_n_s2 * p.w2_max)


def mix_group0(roll: float, pitch: float, yaw: float, thrust: float) -> Rotor4:
    """Group-0 controls -> rotor commands c_i of the "+" frame (unclipped)."""
    hr, hp, hy = 0.5 * roll, 0.5 * pitch, 0.5 * yaw
    return (thrust + hp + hy, thrust + hr - hy, thrust - hp + hy, thrust - hr - hy)


def unmix_group0(c: Rotor4) -> tuple[float, float, float, float]:
    """Rotor commands c_i -> group-0 (roll, pitch, yaw, thrust); in range whenever every c_i is in [0, 1]."""
    c1, c2, c3, c4 = c
    return (c2 - c4, c1 - c3, 0.5 * (c1 - c2 + c3 - c4), 0.25 * (c1 + c2 + c3 + c4))
