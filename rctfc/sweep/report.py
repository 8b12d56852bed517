"""Sweep outputs: the per-run table (runs.csv), summary.json (per cell: failures with a Wilson interval,
and for each metric over the flown runs the median with a distribution-free 95 % interval, percentiles,
mean and max) and, with matplotlib (the [plot] extra), a histogram and CDF of the RMS error norm."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from rctfc.sweep.runs import METRICS

Z95 = 1.959963984540054


def format_value(x: Any) -> str:
    """CSV cell: repr of floats (round-trips exactly), '' for NaN, true/false for booleans."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return "" if math.isnan(x) else repr(x)
    return str(x)


def rows_to_csv(rows: list[dict[str, Any]], cols: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([format_value(r.get(c, "")) for c in cols])
    return buf.getvalue()


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1.0 + Z95 * Z95 / n
    c = (p + Z95 * Z95 / (2 * n)) / d
    h = Z95 * math.sqrt(p * (1 - p) / n + Z95 * Z95 / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def median_ci(sorted_x: np.ndarray) -> tuple[float, float]:
    """Distribution-free 95 % interval of the median: order statistics at n/2 -+ 1.96 sqrt(n)/2."""
    n = len(sorted_x)
    if n < 6:
        return (math.nan, math.nan)
    h = Z95 * math.sqrt(n) / 2.0
    lo, hi = int(math.floor(n / 2.0 - h)), int(math.ceil(n / 2.0 + h))
    return (float(sorted_x[max(lo, 0)]), float(sorted_x[min(hi, n - 1)]))


def _stats(x: np.ndarray) -> dict[str, Any]:
    x = np.sort(x[np.isfinite(x)])
    if not len(x):
        return {"n": 0}
    p = np.percentile(x, [5, 25, 50, 75, 95])
    lo, hi = median_ci(x)
    return {"n": int(len(x)), "median": float(p[2]), "median_ci95": [lo, hi], "p05": float(p[0]),
            "p25": float(p[1]), "p75": float(p[3]), "p95": float(p[4]), "mean": float(np.mean(x)),
            "max": float(x[-1]), "min": float(x[0])}


def summarize(rows: list[dict[str, Any]], cell_list: list[dict[str, Any]], meta: dict[str, Any]) -> dict[str, Any]:
    out_cells = []
    for c, cell in enumerate(cell_list):
        rs = [r for r in rows if int(r["cell"]) == c]
        failed = [r for r in rs if _bool(r["failed"])]
        by_status: dict[str, int] = {}
        for r in failed:
            by_status[r["status"]] = by_status.get(r["status"], 0) + 1
        flown = [r for r in rs if not _bool(r["failed"])]
        entry: dict[str, Any] = {
            "cell": c, **{k: (Path(v).stem if k == "mission" else v) for k, v in cell.items()},
            "runs": len(rs), "failures": len(failed), "failures_by_status": by_status,
            "failure_rate": len(failed) / len(rs) if rs else math.nan,
            "failure_rate_ci95": list(wilson(len(failed), len(rs))),
            "metrics_over_flown_runs": {m: _stats(np.array([_num(r[m]) for r in flown])) for m in METRICS},
        }
        # the montecarlo convention: a failed run counts as +inf, so the median covers every run
        allv = np.sort(np.array([math.inf if _bool(r["failed"]) else _num(r["rms_norm_m"]) for r in rs]))
        entry["rms_norm_m_median_all_runs"] = float(np.median(allv)) if len(allv) else math.nan
        out_cells.append(entry)
    return {**meta, "cells": out_cells}


def _bool(x: Any) -> bool:
    return x is True or x == "true"


def _num(x: Any) -> float:
    if isinstance(x, float | int):
        return float(x)
    return float(x) if x not in ("", None) else math.nan


def jsonable(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    return obj


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    path.write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False) + "\n")


def summary_markdown(summary: dict[str, Any]) -> str:
    """A table per cell: failures, median [95 % CI], p95 and worst flown RMS norm, saturation, chatter."""
    lines = [
        "| cell | failures | RMS norm median [95 % CI] (m) | p95 | worst flown | max error p95 (m) | "
        "saturation median (s) | cmd step RMS median |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in summary["cells"]:
        m = c["metrics_over_flown_runs"]
        rn, mx, sat, ch = m["rms_norm_m"], m["max_norm_m"], m["saturation_s"], m["cmd_step_rms"]
        label = ", ".join(f"{k} {v}" for k, v in c.items() if k in ("controller", "rate_hz")
                          or ("." in k and k not in ("failure_rate_ci95",)))
        fails = f"{c['failures']} / {c['runs']}"
        if c["failures_by_status"]:
            fails += " (" + ", ".join(f"{k} {v}" for k, v in sorted(c["failures_by_status"].items())) + ")"

        def f(d: dict, key: str, digits: int = 4) -> str:
            v = d.get(key)
            return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}f}"

        ci = rn.get("median_ci95") or [None, None]
        ci_s = f" [{ci[0]:.4f}, {ci[1]:.4f}]" if ci[0] is not None and math.isfinite(ci[0]) else ""
        lines.append(f"| {label} | {fails} | {f(rn, 'median')}{ci_s} | {f(rn, 'p95')} | {f(rn, 'max')} | "
                     f"{f(mx, 'p95')} | {f(sat, 'median', 3)} | {f(ch, 'median', 5)} |")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict[str, Any]], cell_list: list[dict[str, Any]], path: Path) -> Path | None:
    """Histogram and CDF of the RMS error norm per cell (flown runs); None without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    per_cell = []
    for c in range(len(cell_list)):
        x = np.sort(np.array([_num(r["rms_norm_m"]) for r in rows
                              if int(r["cell"]) == c and not _bool(r["failed"])]))
        per_cell.append(x[np.isfinite(x) & (x > 0)])
    flown = [x for x in per_cell if len(x)]
    lo = min((x[0] for x in flown), default=1e-3)
    hi = max((x[-1] for x in flown), default=1.0)
    bins = np.logspace(np.log10(lo), np.log10(hi) + 1e-9, 50)  # the same bins for every cell
    for c, cell in enumerate(cell_list):
        x = per_cell[c]
        n_all = sum(1 for r in rows if int(r["cell"]) == c)
        if not len(x):
            continue
        label = " ".join(str(v) if k != "mission" else Path(v).stem for k, v in cell.items()
                         if k != "mission" or len({ce["mission"] for ce in cell_list}) > 1)
        ax1.hist(x, bins=bins, histtype="step", label=label)
        ax2.step(x, np.arange(1, len(x) + 1) / n_all, where="post", label=label)
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_xlabel("RMS position error norm (m), flown runs")
        ax.grid(True, alpha=0.3)
    ax1.set_ylabel("runs")
    ax2.set_ylabel("fraction of all runs (failures never reach 1)")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
