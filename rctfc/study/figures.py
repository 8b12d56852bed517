"""Figures of the studies (PNG, Agg). matplotlib is imported on call; missing -> InputError (rctfc.plot)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rctfc.plot import DPI, _pyplot


def montecarlo_histogram(result: dict[str, Any], path: str | Path) -> Path:
    """Histogram of the RMS position error norm per controller (log bins); failures noted in the legend."""
    from rctfc.study.common import controller_spec

    plt = _pyplot()
    runs = result["runs"]
    flown = {k: np.array([r["rms_norm_m"] for r in rs if not r["failed"]]) for k, rs in runs.items()}
    values = np.concatenate([v for v in flown.values() if len(v)]) if any(len(v) for v in flown.values()) else None
    fig, ax = plt.subplots(figsize=(8, 4))
    if values is not None and len(values):
        lo, hi = float(values.min()), float(values.max())
        lo, hi = (lo / 1.2, hi * 1.2) if hi > lo else (lo / 2.0, lo * 2.0 + 1e-12)
        bins = np.geomspace(max(lo, 1e-6), max(hi, 2e-6), 40)
        for j, (key, v) in enumerate(flown.items()):
            failed = len(runs[key]) - len(v)
            label = controller_spec(key).label + (f" ({failed} failed)" if failed else "")
            med = float(np.median(v)) if len(v) else math.nan
            ax.hist(v, bins=bins, histtype="stepfilled", alpha=0.35, color=f"C{j}", edgecolor=f"C{j}", label=label)
            if math.isfinite(med):
                ax.axvline(med, color=f"C{j}", ls="--", lw=1.0)
        ax.set_xscale("log")
    c = result["config"]
    ax.set_xlabel(f"RMS position error norm over t >= {c['metrics_from_s']:g} s [m] (dashed: median)")
    ax.set_ylabel("runs")
    ax.yaxis.get_major_locator().set_params(integer=True)
    ax.set_title(f"Monte Carlo: {c['n']} plants, each parameter x U({c['factor_range'][0]:g}, "
                 f"{c['factor_range'][1]:g}), random disturbance phases (seed {c['seed']})", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def _bars(ax, rows: list[dict[str, Any]], key: str, rates: list[int], variants: list[str]) -> None:  # noqa: ANN001
    """Grouped bars of rows[key] per rate (groups) and variant (colours), log scale; failed rows as 'x'."""
    width = 0.8 / max(1, len(variants))
    finite = [r[key] for r in rows if not r["failed"] and r.get(key) is not None and r[key] > 0.0]
    floor = min(finite) / 3.0 if finite else 1e-6
    for j, v in enumerate(variants):
        for i, rate in enumerate(rates):
            row = next((r for r in rows if r["rate_hz"] == rate and r["variant"] == v), None)
            if row is None:
                continue
            x = i + (j - (len(variants) - 1) / 2) * width
            if row["failed"]:
                ax.plot([x], [floor * 1.5], "x", color=f"C{j}", ms=10, mew=2)
                ax.annotate(row["status"], (x, floor * 1.5), textcoords="offset points", xytext=(0, 8),
                            ha="center", fontsize=7, color=f"C{j}")
            else:
                ax.bar(x, max(row[key], floor), width, color=f"C{j}", label=v if i == 0 else None)
        if all(r["failed"] for r in rows if r["variant"] == v):
            ax.plot([], [], "s", color=f"C{j}", label=v)  # legend entry for a variant with no bar
    ax.set_xticks(range(len(rates)), [f"{r} Hz" for r in rates])
    ax.set_yscale("log")
    ax.set_ylim(floor, max(finite) * 2.0 if finite else 1.0)
    ax.grid(alpha=0.3, axis="y", which="both")


def rate_study_figure(result: dict[str, Any], path: str | Path) -> Path:
    """Two panels per control rate and variant: RMS position error norm, and rotor-command chatter
    (RMS change of c_i per control step) with the chatter threshold; failed flights marked 'x'."""
    from rctfc.study.ratestudy import CHATTER_STEP

    plt = _pyplot()
    rows = result["rows"]
    rates = sorted({r["rate_hz"] for r in rows}, reverse=True)
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.4))
    _bars(ax1, rows, "rms_norm_m", rates, variants)
    ax1.set_ylabel("RMS error norm [m]")
    _bars(ax2, rows, "cmd_step_rms", rates, variants)
    ax2.axhline(CHATTER_STEP, color="k", ls="--", lw=0.9)
    ax2.set_ylabel("rotor cmd step RMS [1]")
    ax2.annotate("chatter threshold", (0.99, CHATTER_STEP), xycoords=("axes fraction", "data"), ha="right",
                 va="bottom", fontsize=7)
    state = "float32 state as over MAVLink" if result["config"].get("float32_state", True) else "exact state"
    ax1.set_title(f"RCT vs control rate (paper scenario, {state}; x = failed)", fontsize=10)
    ax2.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out
