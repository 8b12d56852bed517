"""Issue 12's target table, in-process: every shipped stress scenario, the fast missions and the lower
control rates, flown by the default RCT, the default with the RCT off and the paper preset.

    python tools/targets_table.py --out docs/results/targets [--jobs 2] [--processes]

Each flight is `rctfc.study.common.fly` (float32 state as over MAVLink, the controller told the scenario's
stated sensor specs, 30 s or the mission's length, metrics over t >= 5 s against the true position).
Writes OUT/targets.json and OUT/targets.md; prints the markdown table. Chatter / RCT off divides by the
RCT-off chatter of the same row. --processes also flies the 1 kHz rows through the real simulator and
controller processes (`rctfc fly MISSION --scenario NAME [--no-rct]`, lockstep) and writes
OUT/processes.json and OUT/processes.md from each flight's run.json (true and measured RMS).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ROWS: list[tuple[str, str, int]] = [  # scenario, mission, control rate (Hz)
    ("paper", "paper_sine", 1000),
    ("paper_mocap", "paper_sine", 1000),
    ("paper_noisy", "paper_sine", 1000),
    ("paper_delay", "paper_sine", 1000),
    ("paper_lag", "paper_sine", 1000),
    ("gusty", "gusty_sine", 1000),
    ("paper", "circle_fast", 1000),
    ("paper", "figure8_fast", 1000),
    ("paper", "paper_sine", 500),
    ("paper", "paper_sine", 250),
    ("paper", "paper_sine", 100),
]
CONTROLLERS: list[tuple[str, dict[str, Any]]] = [
    ("default", {}),
    ("default, RCT off", {"rct_enabled": False}),
    ("paper preset", {"preset": "paper"}),
]


def fly_one(job: tuple[str, str, int, str, dict[str, Any]]) -> dict[str, Any]:
    from rctfc.study.common import fly, load_trajectory
    from sim.scenario import load_scenario

    scenario, mission, rate, label, options = job
    sc = load_scenario(scenario)
    r = fly(sc, "rct", options, load_trajectory(ROOT / "mission" / f"{mission}.yaml"), 30.0, rate_hz=rate)
    return {"scenario": scenario, "mission": mission, "rate_hz": rate, "controller": label, **{
        k: r.get(k) for k in ("status", "reason", "rms_norm_m", "rms_m", "saturated_pct", "cmd_step_rms",
                              "crashed")}}


def fly_processes(job: tuple[str, str, bool]) -> dict[str, Any]:
    """One `rctfc fly` through the real processes; the metrics of its run.json."""
    scenario, mission, rct = job
    rctfc = Path(sys.executable).with_name("rctfc")
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(rctfc), "fly", str(ROOT / "mission" / f"{mission}.yaml"), "--scenario", scenario,
               "--log-dir", tmp, *([] if rct else ["--no-rct"])]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        runs = sorted(Path(tmp).glob("*/run.json"))
        summary = json.loads(runs[-1].read_text())["summary"] if runs else {}
    tr, true = summary.get("tracking") or {}, summary.get("tracking_true") or {}
    return {"scenario": scenario, "mission": mission, "controller": "RCT on" if rct else "RCT off",
            "exit_code": proc.returncode, "outcome": summary.get("outcome"),
            "rms_norm_true_m": true.get("rms_norm_m"), "rms_norm_measured_m": tr.get("rms_norm_m"),
            "saturated_pct": tr.get("saturated_pct"), "cmd_step_rms": tr.get("cmd_step_rms")}


def _fmt(x: Any, fmt: str) -> str:
    """A number of a run.json summary, or "-" where the flight left none."""
    return format(x, fmt) if isinstance(x, float) else "-"


def processes_markdown(rows: list[dict[str, Any]]) -> str:
    off = {(r["scenario"], r["mission"]): r["cmd_step_rms"] for r in rows if r["controller"] == "RCT off"}
    out = ["| scenario | mission | controller | 3D RMS true [m] | 3D RMS measured [m] | saturated [% cycles] | chatter "
           "| chatter / RCT off | outcome |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        base = off.get((r["scenario"], r["mission"]))
        ratio = f"{r['cmd_step_rms'] / base:.2f}" if base and r["cmd_step_rms"] is not None else ""
        out.append(f"| {r['scenario']} | {r['mission']}.yaml | {r['controller']} | "
                   f"{_fmt(r['rms_norm_true_m'], '.4f')} | {_fmt(r['rms_norm_measured_m'], '.4f')} | "
                   f"{_fmt(r['saturated_pct'], '.2f')} | {_fmt(r['cmd_step_rms'], '.5f')} | {ratio} | {r['outcome']} |")
    return "\n".join(out) + "\n"


def markdown(rows: list[dict[str, Any]]) -> str:
    off = {(r["scenario"], r["mission"], r["rate_hz"]): r["cmd_step_rms"] for r in rows
           if r["controller"] == "default, RCT off"}
    out = ["| scenario | mission | rate [Hz] | controller | 3D RMS [m] | RMS x / y / z [m] | saturated [% cycles] "
           "| chatter | chatter / RCT off | status |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        base = off.get((r["scenario"], r["mission"], r["rate_hz"]))
        ratio = f"{r['cmd_step_rms'] / base:.2f}" if base else ""
        xyz = " / ".join(f"{x:.4f}" for x in r["rms_m"])
        out.append(f"| {r['scenario']} | {r['mission']}.yaml | {r['rate_hz']} | {r['controller']} | "
                   f"{r['rms_norm_m']:.4f} | {xyz} | {r['saturated_pct']:.2f} | {r['cmd_step_rms']:.5f} | {ratio} | "
                   f"{r['status']} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--out", default="results/targets", help="output folder (default: %(default)s)")
    ap.add_argument("--jobs", type=int, default=2, help="flights in parallel (default: %(default)s)")
    ap.add_argument("--processes", action="store_true", help="also fly the 1 kHz rows through the real processes")
    args = ap.parse_args(argv)
    jobs = [(s, m, rate, label, opts) for s, m, rate in ROWS for label, opts in CONTROLLERS
            if rate == 1000 or label == "default"]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(fly_one, jobs))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "targets.json").write_text(json.dumps(rows, indent=1) + "\n")
    text = markdown(rows)
    (out / "targets.md").write_text(text)
    print(text, end="")
    if args.processes:
        pjobs = [(s, m, rct) for s, m, rate in ROWS if rate == 1000 for rct in (True, False)]
        with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            prows = list(pool.map(fly_processes, pjobs))
        (out / "processes.json").write_text(json.dumps(prows, indent=1) + "\n")
        ptext = processes_markdown(prows)
        (out / "processes.md").write_text(ptext)
        print(ptext, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
