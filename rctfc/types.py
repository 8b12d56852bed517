"""Data passed between the link, the references and the control laws (plain floats, SI, NED/FRD)."""

from __future__ import annotations

from dataclasses import dataclass, field

from rctfc.quat import Quat, Vec3

ZERO3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(slots=True)
class VehicleState:
    """Estimated state as the controller sees it (from ATTITUDE_QUATERNION + LOCAL_POSITION_NED)."""

    t_s: float = 0.0  # telemetry time stamp, seconds since boot
    pos_ned_m: Vec3 = ZERO3
    vel_ned_m_s: Vec3 = ZERO3
    quat: Quat = (1.0, 0.0, 0.0, 0.0)  # [w, x, y, z], body FRD -> NED
    omega_frd_rad_s: Vec3 = ZERO3  # body rates


@dataclass(slots=True)
class RefSample:
    """Reference at one instant: position and derivatives in NED (m, m/s, m/s^2, ...), yaw in radians."""

    pos: Vec3 = ZERO3
    vel: Vec3 = ZERO3
    acc: Vec3 = ZERO3
    jerk: Vec3 = ZERO3
    snap: Vec3 = ZERO3
    yaw: float = 0.0
    yaw_rate: float = 0.0


@dataclass(slots=True)
class ControlOutput:
    """What a control law emits each cycle."""

    rotor_cmd: tuple[float, float, float, float]  # c_i in [0, 1], w_i^2 = c_i w_max^2
    saturated: bool = False  # any rotor clipped to its limits this cycle
    thrust_n: float = 0.0  # commanded collective thrust f_T
    quat_ref: Quat = (1.0, 0.0, 0.0, 0.0)  # desired attitude q^r
    extra: dict[str, float] = field(default_factory=dict)  # diagnostics for logs
