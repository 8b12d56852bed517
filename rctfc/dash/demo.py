"""A MAVLink telemetry sender for trying the dashboard without the simulator (and for its tests).

`DemoVehicle` builds real MAVLink 2 packets (pymavlink, common dialect) of a quadrotor following
p^r = (sin t, sin t, sin t) m NED with a small tracking error; the sequence number of every packet can be
set explicitly. `python -m rctfc.dash.demo HOST:PORT` streams them over UDP to a dashboard started with
`rctfc dash udpin:HOST:PORT`.
"""

from __future__ import annotations

import argparse
import math
import socket
import time
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from rctfc.quat import from_euler
from rctfc.vehicle import VehicleParams

PX4_OFFBOARD = 6
MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4 = 2, 12
MAV_MODE_FLAG_SAFETY_ARMED, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 128, 1
MAV_STATE_ACTIVE = 4
MAV_FRAME_LOCAL_NED = 1
TYPE_MASK_POS_VEL = 0b1001_1100_0000  # use x, y, z, vx, vy, vz and yaw; ignore acceleration, yaw rate


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    return (main_mode << 16) | (sub_mode << 24)


class DemoVehicle:
    """Packs telemetry messages for one sender (sysid, compid)."""

    def __init__(self, sysid: int = 1, compid: int = 1, params: VehicleParams | None = None) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        p = params or VehicleParams()
        self.hover_cmd = (p.hover_w_rad_s / p.w_max_rad_s) ** 2

    def pack(self, msg: Any, seq: int | None = None) -> bytes:
        """Pack with the next sequence number, or with `seq` (the counter then continues from it)."""
        if seq is not None:
            self.mav.seq = seq & 0xFF
        buf = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return buf

    @staticmethod
    def heartbeat(armed: bool = True, main_mode: int = PX4_OFFBOARD, sub_mode: int = 0,
                  status: int = MAV_STATE_ACTIVE) -> Any:
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        return mavlink.MAVLink_heartbeat_message(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base,
                                                 px4_custom_mode(main_mode, sub_mode), status, 3)

    @staticmethod
    def statustext(text: str, severity: int = 6) -> Any:
        return mavlink.MAVLink_statustext_message(severity, text.encode()[:50])

    @staticmethod
    def reference(t_s: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        s, c = math.sin(t_s), math.cos(t_s)
        return (s, s, s), (c, c, c)

    @staticmethod
    def error(t_s: float) -> tuple[float, float, float]:
        """The demo's tracking error pos - ref (m)."""
        return (0.02 * math.sin(3 * t_s), -0.01 * math.cos(2 * t_s), 0.005)

    def state(self, t_s: float, rotors: tuple[float, float, float, float] | None = None) -> list[Any]:
        """POSITION_TARGET_LOCAL_NED, LOCAL_POSITION_NED, ATTITUDE_QUATERNION, ACTUATOR_CONTROL_TARGET at t_s."""
        ms = int(round(t_s * 1000))
        rp, rv = self.reference(t_s)
        e = self.error(t_s)
        pos = tuple(rp[i] + e[i] for i in range(3))
        roll, pitch, yaw = 0.05 * math.sin(t_s), -0.04 * math.cos(t_s), 0.0
        q = from_euler(roll, pitch, yaw)
        h = self.hover_cmd
        c = rotors or (h + 0.02 * math.sin(t_s), h - 0.02 * math.sin(t_s), h, h + 0.01)
        return [
            mavlink.MAVLink_position_target_local_ned_message(ms, MAV_FRAME_LOCAL_NED, TYPE_MASK_POS_VEL,
                                                              *rp, *rv, 0.0, 0.0, 0.0, 0.0, 0.0),
            mavlink.MAVLink_local_position_ned_message(ms, *pos, *rv),
            mavlink.MAVLink_attitude_quaternion_message(ms, *q, 0.05 * math.cos(t_s), 0.04 * math.sin(t_s), 0.0),
            mavlink.MAVLink_actuator_control_target_message(ms * 1000, 0, [*c, 0.0, 0.0, 0.0, 0.0]),
        ]


def decode_packets(data: bytes) -> list[Any]:
    """Parse bytes back into pymavlink messages (robust: invalid bytes come out as BAD_DATA)."""
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    return parser.parse_buffer(data) or []


def stream(host: str, port: int, seconds: float, rate_hz: float) -> None:
    """Send the demo telemetry in real time: state at rate_hz, HEARTBEAT at 1 Hz."""
    v = DemoVehicle()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.monotonic()
    next_hb = 0.0
    k = 0
    while True:
        t = k / rate_hz
        if t > seconds:
            break
        delay = t0 + t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if t >= next_hb:
            sock.sendto(v.pack(v.heartbeat()), (host, port))
            next_hb += 1.0
        if k == 0:
            sock.sendto(v.pack(v.statustext("demo: armed, OFFBOARD, following sin t")), (host, port))
        sock.sendto(b"".join(v.pack(m) for m in v.state(t)), (host, port))
        k += 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rctfc.dash.demo", description=__doc__.splitlines()[0])
    ap.add_argument("address", help="HOST:PORT of a dashboard started with rctfc dash udpin:HOST:PORT")
    ap.add_argument("--rate", type=float, default=100.0, help="state messages per second (default 100)")
    ap.add_argument("--seconds", type=float, default=60.0)
    a = ap.parse_args(argv)
    host, _, port = a.address.rpartition(":")
    stream(host or "127.0.0.1", int(port), a.seconds, a.rate)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
