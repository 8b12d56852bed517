"""`rctfc compare`: the paper's comparison flown through the real simulator and controller processes.

Flies the paper scenario (mission/paper_sine.yaml, scenario `paper`, lockstep) with RCT on, RCT off,
the cascaded PID and the SE(3) baseline, and writes a results folder: results.json, results.md (RMS
and max position error per axis for t >= 5 s, attitude error, peak rotor command, saturation time),
the flight logs under runs/, and the figures of `rctfc plot` overlaying the flights. Rows: the default RCT
on/off, the paper preset (section 4's gains, the reproduction) on/off, PID, SE(3); saturation and chatter
beside every RMS.
"""

from __future__ import annotations

import argparse
import json
import math
from datetime import datetime
from pathlib import Path

import numpy as np

from rctfc.cliargs import add_mission_argument, resolve_mission
from rctfc.errors import InputError
from rctfc.verdict import STUDY_MAX_ERROR_M, STUDY_MAX_RMS_M, run_failed

DEFAULT_MISSION = "mission/paper_sine.yaml"

# (label, controller, RCT off, --set options): the default RCT, the paper reproduction (preset=paper, the
# README's "RCT on" row before issue 12) and the baselines
RUNS: tuple[tuple[str, str, bool, tuple[str, ...]], ...] = (
    ("RCT on", "rct", False, ()),
    ("RCT off", "rct", True, ()),
    ("RCT on, paper preset", "rct", False, ("preset=paper",)),
    ("RCT off, paper preset", "rct", True, ("preset=paper",)),
    ("PID", "pid", False, ()),
    ("SE(3)", "se3", False, ()),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_mission_argument(p, f"mission file (default: {DEFAULT_MISSION})")
    p.add_argument("--scenario", default="paper", help="scenario")
    p.add_argument("-o", "--out", default=None, metavar="DIR", help="results folder (default: results/compare-STAMP)")
    p.add_argument("--metrics-from", type=float, default=5.0, metavar="S", help="metrics window start, s")
    p.add_argument("--duration", type=float, default=None, help="fly only the first S seconds")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")


def flight_metrics(folder: Path, t_from_s: float) -> dict:
    """Metrics of one flight from its flight.csv (t >= t_from_s)."""
    path = folder / "flight.csv"
    with open(path) as f:
        header = [h.split(" [")[0] for h in f.readline().strip().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    col = {name: data[:, i] for i, name in enumerate(header)}
    t = col["t_s"]
    w = t >= t_from_s
    if not w.any():
        raise InputError(f"{path}: no samples at t >= {t_from_s:g} s (flight too short)")
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out: dict = {"samples": int(w.sum())}
    for axis in "xyz":
        e = col[f"err_{axis}_m"][w]
        out[f"rms_{axis}_m"] = float(np.sqrt(np.mean(e * e)))
        out[f"max_{axis}_m"] = float(np.max(np.abs(e)))
    out["rms_norm_m"] = math.sqrt(sum(out[f"rms_{a}_m"] ** 2 for a in "xyz"))
    out["max_norm_m"] = float(np.max(np.sqrt(sum(col[f"err_{a}_m"][w] ** 2 for a in "xyz"))))
    q = np.stack([col[k][w] for k in ("qw", "qx", "qy", "qz")], axis=1)
    qr = np.stack([col[k][w] for k in ("qr_w", "qr_x", "qr_y", "qr_z")], axis=1)
    ang = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(q * qr, axis=1)), 0.0, 1.0)))
    out["att_err_rms_deg"] = float(np.sqrt(np.mean(ang * ang)))
    out["att_err_max_deg"] = float(np.max(ang))
    c = np.stack([col[f"c{i}"] for i in range(1, 5)], axis=1)
    out["peak_rotor_cmd"] = float(np.max(c))
    out["saturation_s"] = float(np.sum(col["saturated"] > 0.5) * dt)
    out["saturated_pct"] = float(100.0 * np.mean(col["saturated"][w] > 0.5))  # cycles, t >= t_from_s
    cw = c[w]  # chatter: RMS sample-to-sample change of the rotor commands (c units), t >= t_from_s
    out["cmd_step_rms"] = float(np.sqrt(np.mean(np.diff(cw, axis=0) ** 2))) if len(cw) > 1 else math.nan
    return out


def markdown_table(results: list[dict], t_from_s: float) -> str:
    lines = [
        "| controller | RMS x / y / z [m] | RMS 3D [m] | max x / y / z [m] | saturated [% cycles] | chatter "
        "| att. err RMS [deg] | peak rotor cmd |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        m = r["metrics"]
        if m is None:
            lines.append(f"| {r['label']} | failed: {r['outcome']} |" + " |" * 6)
            continue
        label = r["label"] + (f" (failed: {r['failed']})" if r.get("failed") else "")
        lines.append(
            f"| {label} | {m['rms_x_m']:.4f} / {m['rms_y_m']:.4f} / {m['rms_z_m']:.4f} | {m['rms_norm_m']:.4f} "
            f"| {m['max_x_m']:.4f} / {m['max_y_m']:.4f} / {m['max_z_m']:.4f} | {m['saturated_pct']:.1f} "
            f"| {m['cmd_step_rms']:.5f} | {m['att_err_rms_deg']:.3f} | {m['peak_rotor_cmd']:.3f} |")
    lines.append("")
    lines.append(f"Errors, saturated cycles (a rotor at a limit or an input reduced to fit) and chatter (RMS change "
                 f"of the rotor commands c_i from one control cycle to the next) over t >= {t_from_s:g} s, "
                 "from the flight logs (the errors are the controller's, against the reported state). A flight fails "
                 f"(rctfc.verdict.run_failed) if it crashed, went non-finite, its RMS error norm exceeds "
                 f"{STUDY_MAX_RMS_M:g} m or its max error norm {STUDY_MAX_ERROR_M:g} m.")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from rctfc.fly import flight_args, fly_flight

    resolve_mission(args, DEFAULT_MISSION)
    out = Path(args.out or f"results/compare-{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    out.mkdir(parents=True, exist_ok=True)
    results = []
    worst = 0
    for label, controller, no_rct, sets in RUNS:
        print(f"rctfc compare: flying {label} ...", flush=True)
        fargs = flight_args(args.mission, scenario=args.scenario, controller=controller, no_rct=no_rct,
                            log_dir=str(out / "runs"), no_color=True, metrics_from=args.metrics_from,
                            duration=args.duration, set=list(sets))
        code, folder = fly_flight(fargs, show_summary=False)
        info = json.loads((folder / "run.json").read_text()) if (folder / "run.json").exists() else {}
        outcome = (info.get("summary") or {}).get("outcome", f"exit {code}")
        metrics = flight_metrics(folder, args.metrics_from) if code in (0, 1, 4) and \
            (folder / "flight.csv").exists() else None
        crashed = bool((info.get("simulator") or {}).get("crash"))
        failed = (run_failed(crashed, metrics["rms_norm_m"], metrics["max_norm_m"])
                  or ("failsafe" if code == 4 else None)) if metrics else outcome
        results.append({"label": label, "controller": controller, "rct": not no_rct, "options": list(sets),
                        "exit_code": code, "outcome": outcome, "failed": failed, "log": str(folder),
                        "metrics": metrics})
        worst = max(worst, code)
        if metrics:
            print(f"  {label:8s} RMS x/y/z {metrics['rms_x_m']:.4f}/{metrics['rms_y_m']:.4f}/"
                  f"{metrics['rms_z_m']:.4f} m, saturated {metrics['saturated_pct']:.1f} %, chatter "
                  f"{metrics['cmd_step_rms']:.5f}, attitude {metrics['att_err_rms_deg']:.3f} deg ({outcome})")
        else:
            print(f"  {label:8s} {outcome}")
    table = markdown_table(results, args.metrics_from)
    (out / "results.md").write_text(f"# Paper comparison: {args.mission}, scenario {args.scenario}\n\n" + table)
    (out / "results.json").write_text(json.dumps({"mission": args.mission, "scenario": args.scenario,
                                                  "metrics_from_s": args.metrics_from, "runs": results},
                                                 indent=2) + "\n")
    if not args.no_plots:
        try:
            from rctfc.plot import plot_logs

            figs = plot_logs([Path(r["log"]) for r in results if r["metrics"]], out)
            print(f"rctfc compare: {len(figs)} figures")
        except ImportError as e:
            print(f"rctfc compare: no figures: {e}")  # PlotUnavailable says how to install the extra
    print(table)
    print(f"rctfc compare: results in {out}")
    return 0 if worst in (0, 4) else worst
