"""Control rate vs RCT gains on the paper scenario: does the paper's g_tau survive lower control rates?

For each control rate (physics stays at the scenario's 1 kHz, the command held over each control period)
the paper scenario is flown by the RCT as shipped ("defaults": RCTConfig defaults, g_tau = 50), and in two
configurations of the paper's preset,
  - "paper preset": section 4's gains with this project's robust realisation (preset=paper),
  - "eq 16": the paper as written (docs/DESIGN.md#d9-rate-and-delay): the error-form filter of eq 16
    (rct_form=error), w_b^r = 0, the x/y nominal model on q^r,
each with
  - "paper g_tau": section 4's gains, g_tau = (500, 500, 100), forced to fly (on_unstable=warn);
  - "recommended g_tau": every g_tau axis the controller's discrete stability check (stability.py)
    flags as unstable at that rate replaced by the g it recommends (the others kept);
and "RCT off" (the paper preset's PD loops without compensators) as the floor to compare with.
Each row records what the linear check predicted (the controller's stability issues) and what the full
nonlinear loop did (RMS / max error, crash or divergence): a row *fails* as in study/common.py.

    result = run_rate_study()              # rates 1000, 500, 250 Hz
    write_outputs(result, "docs/results")  # ratestudy.json, ratestudy.md, ratestudy.png
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

from rctfc.errors import InputError
from rctfc.study.common import METRICS_FROM_S, PAPER_MISSION, fly, fmt, load_trajectory, run_jobs, write_study_outputs
from rctfc.study.figures import rate_study_figure

RATES_HZ = (1000, 500, 250)
CHATTER_STEP = 0.01  # cmd step RMS (c_i units per control step) above which the rotors chatter
CHATTER_SAT = 0.1  # fraction of the flight with saturated rotors that marks a saturated limit cycle
EQ16 = {"preset": "paper", "rct_form": "error", "ref_rate": "zero", "xy_model": "reference"}
PAPER = {"preset": "paper"}
# (label, options, g_tau choice: "shipped" (the options' own) | "paper" | "recommended" | None = RCT off)
VARIANTS: tuple[tuple[str, dict[str, Any], str | None], ...] = (
    ("defaults", {}, "shipped"),
    ("paper preset, paper g_tau", PAPER, "paper"),
    ("paper preset, recommended g_tau", PAPER, "recommended"),
    ("eq 16, paper g_tau", EQ16, "paper"),
    ("eq 16, recommended g_tau", EQ16, "recommended"),
    ("RCT off", {"preset": "paper", "rct_enabled": False}, None),  # the paper's PD loops alone
)


def stability_issues(nominal: Any, rate_hz: int, **options: Any) -> list[Any]:
    """The controller's own verdict at this rate: its list of ChannelIssue (empty = predicted stable)."""
    from rctfc.control import make_controller

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = make_controller("rct", nominal, rate_hz, on_unstable="warn", **options)
    return list(getattr(ctrl, "stability_issues", []))


def recommended_g_tau(nominal: Any, rate_hz: int, g_tau: tuple[float, float, float],
                      **options: Any) -> tuple[float, ...]:
    """g_tau with each axis the check flags replaced by the controller's recommended g (rad/s)."""
    out = list(g_tau)
    for issue in stability_issues(nominal, rate_hz, g_tau=g_tau, **options):
        for i, a in enumerate("xyz"):
            if issue.channel == f"g_tau[{a}]":
                out[i] = float(issue.recommended_g)
    return tuple(out)


def plan(nominal: Any, rates: tuple[int, ...] = RATES_HZ) -> list[dict[str, Any]]:
    """The rows to fly: rate, variant, controller options, the predicted issues."""
    from rctfc.control.rct_config import PRESETS, RCTConfig

    paper = tuple(PRESETS["paper"]["g_tau"])
    shipped = tuple(RCTConfig().g_tau)
    rows = []
    for rate in rates:
        for label, base, gains in VARIANTS:
            opts = dict(base)
            if gains == "paper":
                opts.update(g_tau=paper, on_unstable="warn")
            elif gains == "recommended":
                opts.update(g_tau=recommended_g_tau(nominal, rate, paper, **base))
            else:
                opts.update(on_unstable="warn")  # shipped or RCT off: flown whatever the check says
            issues = stability_issues(nominal, rate, **{k: v for k, v in opts.items() if k != "on_unstable"})
            rows.append({
                "rate_hz": rate, "variant": label, "options": opts, "rct": gains is not None,
                "g_tau": list(opts.get("g_tau", shipped if gains == "shipped" else paper)),
                "predicted_stable": not issues,
                "predicted_issues": [i.describe() for i in issues],
            })
    return rows


def _job(args: tuple[int, dict[str, Any], str, str, float, bool]) -> tuple[int, dict[str, Any]]:
    index, row, scenario, mission, duration_s, float32_state = args
    from sim.scenario import load_scenario

    res = fly(load_scenario(scenario), "rct", row["options"], load_trajectory(mission), duration_s,
              rate_hz=row["rate_hz"], float32_state=float32_state)
    return index, res


def run_rate_study(
    rates: tuple[int, ...] = RATES_HZ, duration_s: float | None = None, processes: int | None = None,
    scenario: str = "paper", mission: str | Path = PAPER_MISSION, float32_state: bool = True,
) -> dict[str, Any]:
    """Fly every (rate, variant) row on the in-process closed loop, in a Pool (default: all cores).
    float32_state: the controller sees the state rounded as over MAVLink (default) or exact doubles."""
    from sim.scenario import load_scenario

    sc = load_scenario(scenario)
    for r in rates:
        if r <= 0 or sc.physics_rate_hz % r:
            raise InputError(f"rate study: {r} Hz does not divide the physics rate {sc.physics_rate_hz} Hz "
                             "(allowed: its divisors)")
    traj = load_trajectory(mission)
    dur = float(traj.duration_s if duration_s is None else duration_s)
    if dur <= METRICS_FROM_S:
        raise InputError(f"rate study: duration {dur:g} s (allowed: > {METRICS_FROM_S:g} s, the metrics start)")
    rows = plan(sc.nominal, tuple(rates))
    jobs = [(i, row, scenario, str(mission), dur, float32_state) for i, row in enumerate(rows)]
    procs = max(1, int(processes or os.cpu_count() or 1))
    done, wall = run_jobs(_job, jobs, procs)
    for i, res in done:
        rows[i].update(res)
    return {
        "config": {"scenario": scenario, "mission": os.path.relpath(mission), "duration_s": dur,
                   "metrics_from_s": METRICS_FROM_S, "rates_hz": list(rates),
                   "physics_rate_hz": sc.physics_rate_hz, "processes": procs, "float32_state": float32_state},
        "timing": {"wall_s": wall, "flights": len(rows)},
        "rows": rows,
    }


def flight_verdict(row: dict[str, Any]) -> str:
    """'ok', a failure status, or 'chatter' / 'chatter, saturated': it tracked, but the rotor commands
    jump by more than CHATTER_STEP per step (smooth flights here: < 0.001), and with the rotors at their
    limits over CHATTER_SAT of the flight: a compensator driven unstable, held by the rotor limits."""
    if row["failed"]:
        return row["status"]
    if not row["cmd_step_rms"] > CHATTER_STEP:
        return "ok"
    return "chatter, saturated" if row["saturation_s"] > CHATTER_SAT * row["flown_s"] else "chatter"


def markdown(result: dict[str, Any]) -> str:
    c = result["config"]
    lines = [
        "# RCT vs control rate",
        "",
        f"Scenario `{c['scenario']}` (true plant 1.4x, the paper's disturbances), mission `{c['mission']}`, "
        f"{c['duration_s']:g} s, physics {c['physics_rate_hz']} Hz, command held over each control period "
        f"(no extra delay), metrics over t >= {c['metrics_from_s']:g} s. 'defaults' = the RCT as shipped; "
        "'paper preset' = section 4's gains (preset=paper); 'eq 16' = the paper as written (error-form filter "
        "of eq 16, w_b^r = 0, x/y model on q^r). 'recommended' replaces "
        "each g_tau axis the controller's check flags by the g it recommends. 'predicted' is that discrete "
        "stability check (true/nominal input gain 0.5..2); 'flown' is the full nonlinear loop, the controller seeing "
        + ("the state rounded to float32 as over MAVLink" if c.get("float32_state", True) else
           "the exact state (doubles, unlike MAVLink's float32)")
        + ": 'chatter' = it tracked, but the rotor commands jump by "
        f"more than {CHATTER_STEP:g} per control step (cmd step RMS: the RMS change of c_i per step, over the "
        f"metrics window), 'saturated' = rotors at their limits over {CHATTER_SAT:.0%} of the flight.",
        "",
        "| rate [Hz] | variant | g_tau [rad/s] | predicted | flown | RMS x / y / z [m] | RMS norm [m] "
        "| max error [m] | attitude error RMS [deg] | peak rotor cmd | cmd step RMS | saturation [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        g = ", ".join(f"{x:.0f}" for x in r["g_tau"]) if r["rct"] else "(off)"
        pred = "stable" if r["predicted_stable"] else "unstable"
        flown = flight_verdict(r)
        if "rms_m" in r and not r["failed"]:
            cells = (" / ".join(fmt(x) for x in r["rms_m"]), fmt(r["rms_norm_m"]), fmt(r["max_norm_m"]),
                     fmt(r["att_err_rms_deg"], 3), fmt(r["peak_rotor_cmd"], 3), fmt(r["cmd_step_rms"], 4),
                     fmt(r["saturation_s"], 2))
        else:
            cells = ("fail", "fail", "fail", "fail", "-", "-", "-")
        lines.append(f"| {r['rate_hz']} | {r['variant']} | {g} | {pred} | {flown} | " + " | ".join(cells) + " |")
    notes = [r for r in result["rows"] if r["predicted_issues"] or flight_verdict(r) != "ok"]
    if notes:
        lines += ["", "Details:", ""]
        for r in notes:
            what = f"{r['status']}: {r['reason']}" if r["failed"] else (
                f"{flight_verdict(r)}: cmd step RMS {r['cmd_step_rms']:.3f}, rotors saturated "
                f"{r['saturation_s']:.1f} of {r['flown_s']:.0f} s" if flight_verdict(r) != "ok" else "flew")
            pred = "; ".join(r["predicted_issues"]) or "predicted stable"
            lines.append(f"- {r['rate_hz']} Hz, {r['variant']}: {what} (check: {pred})")
    t = result["timing"]
    lines += ["", f"Wall time {t['wall_s']:.1f} s for {t['flights']} flights on {c['processes']} processes.", ""]
    return "\n".join(lines)


def write_outputs(result: dict[str, Any], out_dir: str | Path, stem: str = "ratestudy") -> list[Path]:
    """JSON (everything), Markdown (the table) and, if matplotlib is installed, the figure PNG."""
    return write_study_outputs(result, out_dir, stem, markdown(result), rate_study_figure, f"{stem}.png")
