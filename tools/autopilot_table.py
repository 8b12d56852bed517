"""Tracking per output profile and control/telemetry rate on the paper scenario, as against a real autopilot.

    python tools/autopilot_table.py [--duration 30] [--out docs/results/autopilot] [--only ROW ...] [--keep DIR]

Each row is one real-time flight of mission/paper_sine.yaml (paper scenario: 40 % heavier plant,
sinusoidal disturbances) through `rctfc/loopback.py`: `rctfc control --clock fixed` against
`rctfc sim --realtime --telemetry realistic` with the row's personality, the controller asking for
ATTITUDE_QUATERNION at its control rate and LOCAL_POSITION_NED at min(rate, 50 Hz). Errors over
t >= 5 s, measured state and the simulator's true state, with saturation time and command chatter
(RMS change of the commanded collective thrust per control step, in units of the nominal weight m g).
Writes OUT.md and OUT.json; prints the table. Real time: on a shared machine the load (printed) matters.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rctfc.loopback import fly_loopback  # noqa: E402

# name -> (autopilot, output, control rate Hz or None for the profile default, extra controller options)
ROWS: dict[str, tuple[str, str, float | None, tuple[str, ...]]] = {
    "px4-rotors-250": ("px4", "rotors", None, ()),
    "px4-rotors-100": ("px4", "rotors", 100.0, ("--set", "g_tau=20,20,20", "--set", "g_p=35,35,35")),
    "px4-actuators-250": ("px4", "px4-actuators", None, ()),
    "px4-attitude-50": ("px4", "attitude", 50.0, ("--set", "g_p=15,15,15")),
    "px4-attitude-100": ("px4", "attitude", None, ()),
    "px4-attitude-250": ("px4", "attitude", 250.0, ()),
    "px4-rates-100": ("px4", "rates", None, ()),
    "px4-rates-250": ("px4", "rates", 250.0, ()),
    "ardupilot-attitude-100": ("ardupilot", "attitude", None, ()),
    "ardupilot-rates-100": ("ardupilot", "rates", None, ()),
}


def thrust_chatter(csv_path: Path, t_from_s: float, weight_n: float) -> float | None:
    """RMS of the step-to-step change of the commanded thrust f_T over t >= t_from_s, in units of m g."""
    if not csv_path.exists():
        return None
    with open(csv_path) as f:
        names = [h.split(" ")[0] for h in f.readline().strip().split(",")]
        it, ix = names.index("t_s"), names.index("thrust_n")
        prev, acc, n = None, 0.0, 0
        for line in f:
            v = line.split(",")
            t, thrust = float(v[it]), float(v[ix])
            if t >= t_from_s and prev is not None:
                acc += (thrust - prev) ** 2
                n += 1
            prev = thrust
    return math.sqrt(acc / n) / weight_n if n else None


def fly_row(name: str, duration_s: float, work: Path) -> dict:
    from sim.scenario import load_scenario

    autopilot, output, rate, extra = ROWS[name]
    args = ("--metrics-from", "5", *extra) + (("--control-rate", str(rate)) if rate else ())
    r = fly_loopback(str(ROOT / "mission/paper_sine.yaml"), work / name, output=output, autopilot=autopilot,
                     duration_s=duration_s, control_args=args, timeout_s=duration_s + 90)
    s = r.run.get("summary", {})
    clock = s.get("clock", {})
    nominal = load_scenario("paper").nominal
    row = {"row": name, "autopilot": autopilot, "output": output, "exit_code": r.exit_code,
           "outcome": s.get("outcome", r.control_output.strip().splitlines()[-1:]),
           "rate_hz": clock.get("rate_hz"), "stream_rates_hz": clock.get("mission_stream_rates_hz"),
           "tracking": s.get("tracking"), "tracking_true": r.true_tracking,
           "chatter_thrust_mg": thrust_chatter(work / name / "log" / "flight.csv", 5.0,
                                               nominal.mass_kg * nominal.g_m_s2),
           "late_ticks": clock.get("late_ticks"), "cycles": s.get("control_cycles"), "options": list(extra)}
    return row


def markdown(rows: list[dict], load: str, duration_s: float) -> str:
    out = [f"Paper scenario, mission/paper_sine.yaml, {duration_s:g} s, errors over t >= 5 s; real time, "
           f"`--telemetry realistic`; machine load before/after: {load} (2 cores, shared).", "",
           "| autopilot | output | control Hz | streams att/pos Hz | RMS x / y / z [m] (measured) | RMS norm true [m] "
           "| saturation [s] | thrust chatter [m g per step] | options |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tr, tt = r["tracking"] or {}, r["tracking_true"] or {}
        if r["exit_code"] != 0 or not tr.get("rms_m"):
            rate = f"{r['rate_hz']:g}" if r["rate_hz"] else "-"
            out.append(f"| {r['autopilot']} | {r['output']} | {rate} | - | failed: {r['outcome']} "
                       f"| - | - | - | {' '.join(r['options'])} |")
            continue
        rms = tr["rms_m"]
        sr = r["stream_rates_hz"] or {}
        streams = f"{sr.get('ATTITUDE_QUATERNION', 0):.0f} / {sr.get('LOCAL_POSITION_NED', 0):.0f}"
        chatter = r["chatter_thrust_mg"]
        out.append(f"| {r['autopilot']} | {r['output']} | {r['rate_hz']:g} | {streams} | {rms['x']:.3f} / "
                   f"{rms['y']:.3f} / {rms['z']:.3f} | {tt.get('rms_norm_m', float('nan')):.3f} | "
                   f"{tr['saturation_s']:.2f} | {chatter:.4f} | {' '.join(r['options'])} |")
    return "\n".join(out) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=30.0, help="mission seconds flown per row (default 30)")
    p.add_argument("--out", default=None, help="write OUT.md and OUT.json (e.g. docs/results/autopilot)")
    p.add_argument("--only", nargs="*", default=None, choices=list(ROWS), help="fly only these rows")
    p.add_argument("--keep", default=None, metavar="DIR", help="keep each row's logs under DIR (default: discarded)")
    args = p.parse_args()
    load0 = " ".join(f"{x:.1f}" for x in os.getloadavg())
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only or ROWS:
            rows.append(fly_row(name, args.duration, Path(args.keep or tmp)))
            print(f"{name}: exit {rows[-1]['exit_code']}", file=sys.stderr, flush=True)
    load = f"{load0} / " + " ".join(f"{x:.1f}" for x in os.getloadavg())
    text = markdown(rows, load, args.duration)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out + ".md").write_text(text)
        Path(args.out + ".json").write_text(json.dumps({"load": load, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
