"""Verdicts on a flight, and the one failure rule of the studies (issue 10.4, 10.6). Pure functions.

`rctfc fly` fails a flight (exit 1) when any verdict fails:
- divergence: the largest position error norm over the metrics window above `max_error_m` (default
  DEFAULT_MAX_ERROR_M; the mission's `max_error_m`, or `--max-error`);
- `--max-rms M`: the RMS error norm above M;
- `--max-late F` (real time): more than the fraction F of the steps flown in OFFBOARD had no command
  for their own state (the simulator's `late` count).

A study run (Monte Carlo, compare) failed when run_failed() says so: it crashed, went non-finite, or
its RMS or max error norm is above the bound stated with the results (default 1 m RMS).
"""

from __future__ import annotations

import math

DEFAULT_MAX_ERROR_M = 2.0  # divergence: no shipped mission comes near it; a lost vehicle passes it fast
STUDY_MAX_RMS_M = 1.0  # a study run above this RMS error norm counts as failed
STUDY_MAX_ERROR_M = 5.0  # and above this max error norm (the studies' former divergence bound)


def flight_verdicts(tracking: dict, *, max_error_m: float, max_rms_m: float | None = None,
                    late_fraction: float | None = None, max_late: float | None = None) -> list[dict]:
    """Each verdict as {name, value, limit, passed}; tracking is the flight summary's "tracking"."""
    out = []
    peak = tracking.get("max_norm_m")
    out.append(_verdict("max_error_m", peak, max_error_m))
    if max_rms_m is not None:
        out.append(_verdict("rms_m", tracking.get("rms_norm_m"), max_rms_m))
    if max_late is not None:
        out.append(_verdict("late_fraction", late_fraction, max_late))
    return out


def _verdict(name: str, value: float | None, limit: float) -> dict:
    """A missing or non-finite value fails: a flight with no statistics has not shown it is within the limit."""
    ok = value is not None and math.isfinite(value) and value <= limit
    return {"name": name, "value": value, "limit": limit, "passed": ok}


def run_failed(crashed: bool, rms_norm_m: float, max_norm_m: float, *, max_rms_m: float = STUDY_MAX_RMS_M,
               max_error_m: float = STUDY_MAX_ERROR_M) -> str | None:
    """Why a study run failed ("crash", "non-finite", "rms", "max error"), or None if it did not."""
    if crashed:
        return "crash"
    if not (math.isfinite(rms_norm_m) and math.isfinite(max_norm_m)):
        return "non-finite"
    if rms_norm_m > max_rms_m:
        return "rms"
    if max_norm_m > max_error_m:
        return "max error"
    return None
