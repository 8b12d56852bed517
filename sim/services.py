"""The small MAVLink microservices ground stations expect of an autopilot, besides streams. No I/O.

Real clients (MAVProxy, MAVSDK, QGC) fetch parameters and missions on connect and retry or complain
when nothing answers. The emulated autopilot therefore:
- parameter protocol: serves the personality's set (sim/params.py, `autopilot.params`); PARAM_SET is
  answered with the new value, or with the unchanged value (the protocol's way to refuse) plus a
  STATUSTEXT saying why; integer parameters travel as their value cast to float (ArduPilot's
  encoding; the PX4 set has only REAL32 parameters);
- mission protocol: holds no mission (MISSION_COUNT 0 for every mission type), refuses uploads
  (MISSION_ACK UNSUPPORTED) and acknowledges clearing;
- file transfer (MAVFTP): not implemented; every request gets a NAK "unknown command" at once, so that
  clients which try it first (MAVProxy fetches parameters by FTP) fall back without a timeout.
`answer()` turns one request into its replies; the caller sends them.
"""

from __future__ import annotations

import math

MAV_MISSION_ACCEPTED = 0
MAV_MISSION_UNSUPPORTED = 3
SEVERITY_WARNING = 4
FTP_OP_ACK, FTP_OP_NAK = 128, 129
FTP_ERR_UNKNOWN_COMMAND = 7
FTP_PAYLOAD_LEN = 251

HANDLED = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "MISSION_REQUEST_LIST",
                     "MISSION_COUNT", "MISSION_CLEAR_ALL", "FILE_TRANSFER_PROTOCOL"})

def command_params(m) -> tuple[float, float, float, float, float, float, float]:
    """The seven parameters of a COMMAND_LONG or COMMAND_INT (COMMAND_INT carries 5/6 as int32 x/y).

    May hold NaN: MAVSDK sends NaN for every parameter it does not use. Read integers with `as_int`.
    """
    if m.get_type() == "COMMAND_INT":
        return (m.param1, m.param2, m.param3, m.param4, float(m.x), float(m.y), m.z)
    return (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)


def as_int(v: float, lo: int, hi: int) -> int | None:
    """A command parameter as an integer in [lo, hi]; None if NaN, infinite or out of range."""
    return int(v) if math.isfinite(v) and lo <= v <= hi else None


def _param_value(mav, params, index: int):
    p = params.params[index]
    return mav.param_value_encode(p.name.encode(), p.value, p.mav_type, len(params), index)


def answer(m, mav, autopilot) -> list:
    """Replies to one parameter or mission request (already checked to be addressed to us)."""
    mtype = m.get_type()
    params = autopilot.params
    if mtype == "PARAM_REQUEST_LIST":
        return [_param_value(mav, params, i) for i in range(len(params))]
    if mtype == "PARAM_REQUEST_READ":
        i = m.param_index if 0 <= m.param_index < len(params) else params.index_of(m.param_id.rstrip("\x00"))
        return [] if i is None else [_param_value(mav, params, i)]  # unknown: no reply (the protocol's rule)
    if mtype == "PARAM_SET":
        name = m.param_id.rstrip("\x00")
        i = params.index_of(name)
        if i is None:
            return []
        refused = params.set(name, m.param_value)
        reply = [_param_value(mav, params, i)]
        return reply if refused is None else reply + [mav.statustext_encode(SEVERITY_WARNING, refused[:50].encode())]
    src_sys, src_comp = m.get_srcSystem(), m.get_srcComponent()
    if mtype == "FILE_TRANSFER_PROTOCOL":
        request = bytes(m.payload)
        if len(request) > 3 and request[3] >= FTP_OP_ACK:  # a reply, not a request: never answer it
            return []
        return [mav.file_transfer_protocol_encode(0, src_sys, src_comp, ftp_nak(request))]
    mission_type = getattr(m, "mission_type", 0)
    if mtype == "MISSION_REQUEST_LIST":
        return [mav.mission_count_encode(src_sys, src_comp, 0, mission_type)]
    if mtype == "MISSION_COUNT":
        result = MAV_MISSION_ACCEPTED if m.count == 0 else MAV_MISSION_UNSUPPORTED
        return [mav.mission_ack_encode(src_sys, src_comp, result, mission_type)]
    if mtype == "MISSION_CLEAR_ALL":
        return [mav.mission_ack_encode(src_sys, src_comp, MAV_MISSION_ACCEPTED, mission_type)]
    raise KeyError(mtype)


def ftp_nak(request: bytes) -> list[int]:
    """MAVFTP NAK payload for a request: header (seq+1, session, opcode NAK, size 1, req_opcode, offset)
    then the error code."""
    req = request.ljust(12, b"\x00")
    seq = (int.from_bytes(req[0:2], "little") + 1) & 0xFFFF
    header = seq.to_bytes(2, "little") + bytes((req[2], FTP_OP_NAK, 1, req[3], 0, 0)) + req[8:12]
    return list((header + bytes((FTP_ERR_UNKNOWN_COMMAND,))).ljust(FTP_PAYLOAD_LEN, b"\x00"))
