"""MAVLink telemetry messages built from the plant and autopilot state (encoding by pymavlink).

Geodetic messages (GLOBAL_POSITION_INT, GPS_RAW_INT, HOME_POSITION, VFR_HUD) place the local NED
origin at `Home` with a flat-earth approximation, for ground stations such as MAVProxy and QGC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rctfc.quat import to_euler
from rctfc.types import VehicleState

EARTH_RADIUS_M = 6_378_137.0
MAV_TYPE_QUADROTOR = 2
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL, MAV_STATE_EMERGENCY = 3, 4, 5, 6
MAV_LANDED_STATE_ON_GROUND, MAV_LANDED_STATE_IN_AIR = 1, 2
SENSORS = 0b111 | (1 << 5) | (1 << 15)  # gyro, accel, mag, GPS, motor outputs
PREARM_CHECK = 1 << 28  # MAV_SYS_STATUS_PREARM_CHECK: healthy = armable (MAVSDK's health.is_armable)
GEOFENCE = 1 << 20  # no geofence (not present), never breached: healthy (MAVProxy reads 0 as a breach)


@dataclass(frozen=True)
class Home:
    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0

    def geodetic(self, pos_ned_m) -> tuple[int, int, int]:
        """(lat 1e7 deg, lon 1e7 deg, alt mm AMSL) of a local NED position."""
        lat = self.lat_deg + math.degrees(pos_ned_m[0] / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(pos_ned_m[1] / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
        return round(lat * 1e7), round(lon * 1e7), round((self.alt_m - pos_ned_m[2]) * 1000)


def heartbeat(mav, autopilot):
    """HEARTBEAT in the autopilot's personality (autopilot type, base mode flags, custom mode)."""
    personality = autopilot.personality
    base = personality.base_mode(autopilot.mode) | (MAV_MODE_FLAG_SAFETY_ARMED if autopilot.armed else 0)
    if autopilot.crash_reason:
        status = MAV_STATE_EMERGENCY
    elif autopilot.failsafe_active:
        status = MAV_STATE_CRITICAL
    else:
        status = MAV_STATE_ACTIVE if autopilot.armed else MAV_STATE_STANDBY
    return mav.heartbeat_encode(MAV_TYPE_QUADROTOR, personality.mav_autopilot, base, autopilot.custom_mode, status)


def state_pair(mav, s: VehicleState, t_ms: int):
    """The control stream: ATTITUDE_QUATERNION (with body rates) + LOCAL_POSITION_NED."""
    q, w, p, v = s.quat, s.omega_frd_rad_s, s.pos_ned_m, s.vel_ned_m_s
    return (
        mav.attitude_quaternion_encode(t_ms, q[0], q[1], q[2], q[3], w[0], w[1], w[2]),
        mav.local_position_ned_encode(t_ms, p[0], p[1], p[2], v[0], v[1], v[2]),
    )


def build(name: str, mav, s: VehicleState, t_ms: int, t_us: int, autopilot, plant, home: Home,
          applied: tuple[float, float, float, float], counters: dict[str, int]):
    """One streamed message by name."""
    p, v = s.pos_ned_m, s.vel_ned_m_s
    if name == "HEARTBEAT":
        return heartbeat(mav, autopilot)
    if name == "ATTITUDE_QUATERNION":
        return state_pair(mav, s, t_ms)[0]
    if name == "LOCAL_POSITION_NED":
        return state_pair(mav, s, t_ms)[1]
    if name == "ATTITUDE":
        r, pi, y = to_euler(s.quat)
        w = s.omega_frd_rad_s
        return mav.attitude_encode(t_ms, r, pi, y, w[0], w[1], w[2])
    if name == "ACTUATOR_CONTROL_TARGET":
        return mav.actuator_control_target_encode(t_us, 0, list(applied) + [0.0] * 4)
    if name == "SYS_STATUS":
        rejected = sum(v for k, v in counters.items() if k.startswith("rejected"))
        armable = autopilot.armed or autopilot.crash_reason is None
        health = SENSORS | GEOFENCE | (PREARM_CHECK if armable else 0)
        present = SENSORS | PREARM_CHECK
        return mav.sys_status_encode(present, present, health, 0, 16000, -1, -1, 0, min(rejected, 0xFFFF), 0, 0, 0, 0)
    if name == "EXTENDED_SYS_STATE":
        landed = MAV_LANDED_STATE_ON_GROUND if plant.on_ground else MAV_LANDED_STATE_IN_AIR
        return mav.extended_sys_state_encode(0, landed)
    lat, lon, alt = home.geodetic(p)
    hdg_deg = math.degrees(to_euler(s.quat)[2]) % 360.0
    if name == "GLOBAL_POSITION_INT":
        return mav.global_position_int_encode(t_ms, lat, lon, alt, round(-p[2] * 1000), round(v[0] * 100),
                                              round(v[1] * 100), round(v[2] * 100), round(hdg_deg * 100))
    if name == "GPS_RAW_INT":
        vel = round(math.hypot(v[0], v[1]) * 100)
        return mav.gps_raw_int_encode(t_us, 3, lat, lon, alt, 80, 120, vel, 0, 12)
    if name == "VFR_HUD":
        thr = round(100 * sum(applied) / 4)
        return mav.vfr_hud_encode(0.0, math.hypot(v[0], v[1]), round(hdg_deg), thr, home.alt_m - p[2], -v[2])
    if name == "HOME_POSITION":
        hlat, hlon, halt = home.geodetic((0.0, 0.0, 0.0))
        return mav.home_position_encode(hlat, hlon, halt, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, t_us)
    raise KeyError(name)


def autopilot_version(mav, personality):
    """AUTOPILOT_VERSION: the personality's capabilities and flight software version."""
    return mav.autopilot_version_encode(personality.capabilities, personality.flight_sw_version, 0, 0, 0,
                                        [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5243544643)
