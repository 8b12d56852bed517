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

The study is the sweep `sweeps/ratestudy.yaml` (`rctfc sweep`); this module keeps the pieces it and
the tests use: the controller's stability verdict per rate, the recommended g_tau, the rows' plan and the
chatter verdict.
"""

from __future__ import annotations

import warnings
from typing import Any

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


def flight_verdict(row: dict[str, Any]) -> str:
    """'ok', a failure status, or 'chatter' / 'chatter, saturated': it tracked, but the rotor commands
    jump by more than CHATTER_STEP per step (smooth flights here: < 0.001), and with the rotors at their
    limits over CHATTER_SAT of the flight: a compensator driven unstable, held by the rotor limits."""
    if row["failed"]:
        return row["status"]
    if not row["cmd_step_rms"] > CHATTER_STEP:
        return "ok"
    return "chatter, saturated" if row["saturation_s"] > CHATTER_SAT * row["flown_s"] else "chatter"
