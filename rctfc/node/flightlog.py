"""Flight logs written by the controller process: a .tlog of both directions, a CSV on the control tick,
and run.json with the summary. Files are flushed on every exit path (see `FlightLog.close`).

The .tlog format is pymavlink's: for every packet an 8-byte big-endian microsecond Unix time stamp,
then the raw MAVLink packet (written by us: pymavlink's setup_logfile writes empty logs on UDP links).
The stamps follow the vehicle's clock from its first state on (`FlightLog.vehicle_time`), so that a
lockstep flight replays in MAVExplorer over its sim time.
"""

from __future__ import annotations

import csv
import json
import math
import struct
import time
from pathlib import Path

CSV_COLUMNS = (
    ("t_s", "s"),
    ("ref_x_m", "m"), ("ref_y_m", "m"), ("ref_z_m", "m"),
    ("ref_vx_m_s", "m/s"), ("ref_vy_m_s", "m/s"), ("ref_vz_m_s", "m/s"),
    ("x_m", "m"), ("y_m", "m"), ("z_m", "m"),
    ("vx_m_s", "m/s"), ("vy_m_s", "m/s"), ("vz_m_s", "m/s"),
    ("qw", "1"), ("qx", "1"), ("qy", "1"), ("qz", "1"),
    ("p_rad_s", "rad/s"), ("q_rad_s", "rad/s"), ("r_rad_s", "rad/s"),
    ("qr_w", "1"), ("qr_x", "1"), ("qr_y", "1"), ("qr_z", "1"),
    ("err_x_m", "m"), ("err_y_m", "m"), ("err_z_m", "m"),
    ("thrust_n", "N"),
    ("c1", "1"), ("c2", "1"), ("c3", "1"), ("c4", "1"),
    ("saturated", "bool"),
)
FLUSH_ROWS = 1000
ROW_FORMAT = ",".join(["%.9g"] * len(CSV_COLUMNS)) + "\n"  # 5 us a row, csv.writer takes 21 us


class TrackingStats:
    """Running RMS and max of the position error per axis (NED), from `t_from_s` on; with the rotor commands
    also the share of saturated cycles and the chatter (RMS change of c_i from one cycle to the next) there."""

    def __init__(self, t_from_s: float = 0.0) -> None:
        self.t_from_s = t_from_s
        self.n = 0
        self.sum_sq = [0.0, 0.0, 0.0]
        self.max_abs = [0.0, 0.0, 0.0]
        self.max_norm_sq = 0.0  # largest |e|^2 (m^2)
        self.ticks = 0
        self.saturated_ticks = 0
        self.dt_s = 0.0
        self._t_last: float | None = None
        self.window_saturated = 0
        self._cmd_prev: tuple[float, ...] | None = None
        self._step_sq = 0.0
        self._steps = 0

    def add(self, t_s: float, err: tuple[float, float, float], saturated: bool,
            cmd: tuple[float, ...] | None = None) -> None:
        self.ticks += 1
        if self._t_last is not None and self.dt_s == 0.0:
            self.dt_s = t_s - self._t_last
        self._t_last = t_s
        self.saturated_ticks += saturated
        if t_s < self.t_from_s:
            return
        self.n += 1
        self.window_saturated += saturated
        if cmd is not None:
            p = self._cmd_prev
            if p is not None and len(p) == len(cmd):
                self._step_sq += sum((a - b) * (a - b) for a, b in zip(cmd, p, strict=True))
                self._steps += len(cmd)
            self._cmd_prev = tuple(cmd)
        norm_sq = 0.0
        for i in range(3):
            e = err[i]
            self.sum_sq[i] += e * e
            norm_sq += e * e
            if abs(e) > self.max_abs[i]:
                self.max_abs[i] = abs(e)
        if norm_sq > self.max_norm_sq or math.isnan(norm_sq):  # a NaN error makes (and keeps) the peak NaN
            self.max_norm_sq = norm_sq

    def summary(self) -> dict:
        if self.n == 0:  # nothing in the metrics window (a flight shorter than metrics_from_s)
            return {"metrics_from_s": self.t_from_s, "samples": 0, "rms_m": None, "max_m": None,
                    "rms_norm_m": None, "max_norm_m": None, "saturation_s": self.saturated_ticks * self.dt_s,
                    "saturated_pct": None, "cmd_step_rms": None}
        rms = [math.sqrt(s / self.n) for s in self.sum_sq]
        return {
            "metrics_from_s": self.t_from_s,
            "samples": self.n,
            "rms_m": dict(zip("xyz", rms, strict=True)),
            "max_m": dict(zip("xyz", self.max_abs, strict=True)),
            "rms_norm_m": math.sqrt(sum(r * r for r in rms)),
            "max_norm_m": math.sqrt(self.max_norm_sq),
            "saturation_s": self.saturated_ticks * self.dt_s,
            "saturated_pct": 100.0 * self.window_saturated / self.n,  # of the cycles in the metrics window
            "cmd_step_rms": math.sqrt(self._step_sq / self._steps) if self._steps else None,  # chatter
        }


def true_tracking(truth_csv: Path, trajectory, start_vehicle_s: float, t_from_s: float,  # noqa: ANN001
                  t_end_s: float) -> dict:
    """Tracking errors against the simulator's TRUE state (sim/truth.py) instead of the measured one: the
    same statistics as the flight summary (TrackingStats), over mission time t_from_s .. t_end_s, with the
    reference sampled at mission time t = t_sim - start_vehicle_s."""
    stats = TrackingStats(t_from_s)
    with open(truth_csv) as f:
        f.readline()
        for line in f:
            t_sim, x, y, z = (float(v) for v in line.split(",", 4)[:4])
            t = t_sim - start_vehicle_s
            if t < -1e-9 or t > t_end_s + 1e-9:
                continue
            rp = trajectory.sample(max(0.0, t)).pos
            stats.add(t, (x - rp[0], y - rp[1], z - rp[2]), False)
    out = stats.summary()
    for key in ("saturation_s", "saturated_pct", "cmd_step_rms"):
        out.pop(key, None)  # properties of the commands, reported with the measured statistics
    return out


def format_tracking(tr: dict) -> tuple[str, str]:
    """Two summary lines ("RMS ...", "max ...") of a TrackingStats.summary()."""
    if not tr["samples"]:
        note = f"no samples at t >= {tr['metrics_from_s']:g} s"
        return note, note
    rms, mx = tr["rms_m"], tr["max_m"]
    return (f"x {rms['x']:.4f}  y {rms['y']:.4f}  z {rms['z']:.4f} m  (norm {tr['rms_norm_m']:.4f} m, "
            f"t >= {tr['metrics_from_s']:g} s)",
            f"x {mx['x']:.4f}  y {mx['y']:.4f}  z {mx['z']:.4f} m")


class FlightLog:
    """One flight's folder: flight.tlog, flight.csv, run.json."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._tlog = open(self.folder / "flight.tlog", "wb")
        self._csv_file = open(self.folder / "flight.csv", "w", newline="")
        csv.writer(self._csv_file).writerow([f"{name} [{unit}]" for name, unit in CSV_COLUMNS])
        self._lines: list[str] = []
        self._pack = struct.Struct(">Q").pack
        self.closed = False
        self._clock_offset_us: int | None = None  # Unix us minus vehicle us, fixed at the first state
        self._vehicle_us = 0

    def vehicle_time(self, time_boot_ms: int) -> None:
        """The vehicle's clock (the time stamp of its newest state). From the first state on, .tlog stamps
        follow it, anchored at that moment's wall clock: a lockstep flight's log spans its sim time, a
        real-time flight's the wall clock."""
        self._vehicle_us = time_boot_ms * 1000
        if self._clock_offset_us is None:
            self._clock_offset_us = int(time.time() * 1e6) - self._vehicle_us

    def tap(self, outgoing: bool, packet: bytes) -> None:
        """Link tap: every MAVLink packet of both directions into the .tlog."""
        off = self._clock_offset_us
        stamp = int(time.time() * 1e6) if off is None else off + self._vehicle_us
        self._tlog.write(self._pack(stamp) + packet)

    def row(self, values: tuple) -> None:
        """One control tick, values in CSV_COLUMNS order."""
        self._lines.append(ROW_FORMAT % values)
        if len(self._lines) >= FLUSH_ROWS:
            self.flush()

    def flush(self) -> None:
        if self._lines:
            self._csv_file.write("".join(self._lines))
            self._lines.clear()
        self._csv_file.flush()
        self._tlog.flush()

    def close(self, run_info: dict) -> None:
        if self.closed:
            return
        self.flush()
        self._csv_file.close()
        self._tlog.close()
        (self.folder / "run.json").write_text(json.dumps(run_info, indent=2, default=str) + "\n")
        self.closed = True
