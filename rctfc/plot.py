"""`rctfc plot LOGDIR [LOGDIR ...] [-o OUTDIR]`: flight-log figures in the spirit of the paper's Figs 3-8.

One log gives its own figures; several are overlaid (e.g. RCT on vs off, Fig 7). Written as PNG:

    positions.png       x, y, z vs reference (m, NED)                      Fig 3 / 5
    quaternions.png     q0..q3 vs desired q^r                              Fig 4 / 6
    errors.png          position error per axis (m)                        Fig 7
    attitude_error.png  angle between q and q^r (deg)                      Fig 8 (text: "attitude errors")
    controls.png        rotor commands c1..c4 (w_i^2 / w_max^2) with the rotor limits, thrust f_T (N)  Fig 8
    track.png           top view: north vs east, flown and reference (m, NED)

`plot_logs(log_dirs, out_dir) -> list[Path]` is the API (`rctfc compare` calls it); `load_log` reads a
flight folder (flight.csv + optional run.json) into numpy columns. matplotlib is an optional extra
(`pip install -e '.[plot]'` in the rctfc folder); it is imported only when plotting, with the Agg backend.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from rctfc.errors import InputError
from rctfc.node.flightlog import CSV_COLUMNS

DPI = 90
COLUMN_NAMES = tuple(name for name, _ in CSV_COLUMNS)
REQUIRED = (
    "t_s", "ref_x_m", "ref_y_m", "ref_z_m", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz",
    "qr_w", "qr_x", "qr_y", "qr_z", "err_x_m", "err_y_m", "err_z_m", "thrust_n", "c1", "c2", "c3", "c4",
)
PLOT_HINT = "pip install -e '.[plot]'"  # README's Quick start says the same (tested)
MPL_MISSING = f"matplotlib is not installed (plots are an optional extra: in the rctfc folder, {PLOT_HINT})"
AXES = ("x (north)", "y (east)", "z (down)")


class PlotUnavailable(InputError, ImportError):
    """matplotlib is missing: a bad-input error for the CLI (exit 2) that callers may also catch as ImportError."""


@dataclass
class FlightData:
    """One flight: columns by CSV name (SI units as in the header), run.json contents, a legend label."""

    folder: Path
    cols: dict[str, np.ndarray]
    run: dict[str, Any] = field(default_factory=dict)
    label: str = ""

    @property
    def t(self) -> np.ndarray:
        return self.cols["t_s"]

    @property
    def metrics_from_s(self) -> float:
        tracking = (self.run.get("summary") or {}).get("tracking") or {}
        v = tracking.get("metrics_from_s", 0.0)
        return float(v) if isinstance(v, int | float) else 0.0


def _is_false(v: Any) -> bool:
    return v is False or (isinstance(v, str) and v.strip().lower() in ("false", "0", "no", "off"))


def run_label(run: dict[str, Any], folder: Path) -> str:
    """Legend name: the controller from run.json (+ ' RCT off' when rct_enabled is false), else the folder."""
    ctrl = run.get("controller")
    if not isinstance(ctrl, str) or not ctrl:
        return folder.name
    name = {"rct": "RCT", "pid": "PID", "se3": "SE(3)"}.get(ctrl, ctrl)
    opts = run.get("controller_options") or {}
    if isinstance(opts, dict) and _is_false(opts.get("rct_enabled", True)):
        name = "RCT off" if ctrl == "rct" else f"{name} RCT off"
    return name


def load_log(folder: str | Path) -> FlightData:
    """Read FOLDER/flight.csv (and run.json if present). Bad input raises InputError naming the path."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such log folder (expected a folder with flight.csv, from rctfc fly --log)")
    path = folder / "flight.csv"
    if not path.is_file():
        raise InputError(f"{path}: missing (a flight log folder holds flight.csv and run.json)")
    cols = _read_csv(path)
    run: dict[str, Any] = {}
    rpath = folder / "run.json"
    if rpath.is_file():
        try:
            loaded = json.loads(rpath.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise InputError(f"{rpath}: not valid JSON: {e}") from e
        if not isinstance(loaded, dict):
            raise InputError(f"{rpath}: expected a JSON object, got {type(loaded).__name__}")
        run = loaded
    return FlightData(folder, cols, run, run_label(run, folder))


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise InputError(f"{path}: empty file (expected a header row 'name [unit]', then data rows)")
            names = [h.split(" [", 1)[0].strip() for h in header]
            missing = [n for n in REQUIRED if n not in names]
            if missing:
                raise InputError(f"{path}:1: header lacks column {missing[0]!r} (expected: {', '.join(COLUMN_NAMES)})")
            rows: list[list[float]] = []
            for line_no, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(names):
                    raise InputError(f"{path}:{line_no}: {len(row)} fields, header has {len(names)}")
                try:
                    rows.append([float(v) for v in row])
                except ValueError:
                    bad = next(i for i, v in enumerate(row) if not _is_float(v))
                    raise InputError(
                        f"{path}:{line_no}: column {names[bad]}: {row[bad]!r} is not a number"
                    ) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read: {e}") from e
    if not rows:
        raise InputError(f"{path}: no data rows after the header")
    data = np.asarray(rows, dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


def attitude_error_deg(d: FlightData) -> np.ndarray:
    """Rotation angle of q_e = (q^r)^-1 (x) q (deg): 2 acos(|q^r . q|), both [w, x, y, z]."""
    c = d.cols
    dot = c["qw"] * c["qr_w"] + c["qx"] * c["qr_x"] + c["qy"] * c["qr_y"] + c["qz"] * c["qr_z"]
    return np.degrees(2.0 * np.arccos(np.clip(np.abs(dot), 0.0, 1.0)))


# ------------------------------------------------------------------------------------------ figures
MAX_POINTS = 3000  # per curve: far more than the pixels across a figure


def thin(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Fewer points for drawing, keeping the envelope: per bucket the min and the max, in time order
    (so chattering rotor commands still show their full band instead of aliasing)."""
    n = len(y)
    buckets = max_points // 2
    if n <= max_points:
        return t, y
    size = n // buckets
    m = buckets * size
    yb = y[:m].reshape(buckets, size)
    tb = t[:m].reshape(buckets, size)
    i_min, i_max = np.argmin(yb, axis=1), np.argmax(yb, axis=1)
    first = np.minimum(i_min, i_max)
    second = np.maximum(i_min, i_max)
    rows = np.arange(buckets)
    idx = np.stack([first, second], axis=1)
    ts = tb[rows[:, None], idx].ravel()
    ys = yb[rows[:, None], idx].ravel()
    return np.concatenate([ts, t[m:]]), np.concatenate([ys, y[m:]])


def _line(ax, t: np.ndarray, y: np.ndarray, *args: Any, **kw: Any) -> None:  # noqa: ANN001
    ax.plot(*thin(t, y), *args, **kw)


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise PlotUnavailable(MPL_MISSING) from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _unique_labels(logs: list[FlightData]) -> list[FlightData]:
    """Copies whose labels differ: repeated labels get the folder name, then a number if still equal."""
    labels = [d.label for d in logs]
    labels = [f"{lab} ({d.folder.name})" if labels.count(lab) > 1 else lab
              for lab, d in zip(labels, logs, strict=True)]
    labels = [f"{lab} #{i + 1}" if labels.count(lab) > 1 else lab for i, lab in enumerate(labels)]
    return [replace(d, label=lab) for d, lab in zip(logs, labels, strict=True)]


def _shade(ax, logs: list[FlightData], legend: bool = False) -> None:  # noqa: ANN001
    """Grey before the metrics window (t < metrics_from_s): named in the legend of the first axes."""
    t0 = max(d.metrics_from_s for d in logs)
    if t0 > 0.0:
        ax.axvspan(min(float(d.t[0]) for d in logs), t0, color="0.92", zorder=0, lw=0,
                   label=f"t < {t0:g} s: ramp-in, not in the metrics" if legend else None)


def flights_caption(logs: list[FlightData]) -> str:
    """'mission M, scenario S' of the flights (each value once when they agree)."""
    def values(key: str, *alts: str) -> str:
        seen: list[str] = []
        for d in logs:
            v = next((d.run[k] for k in (key, *alts) if isinstance(d.run.get(k), str)), None) or "?"
            if v not in seen:
                seen.append(v)
        return " / ".join(seen)

    return f"mission {values('mission_name')}, scenario {values('scenario', 'scenario_nominal')}"


def _legend(ax, n: int, loc: str = "upper right") -> None:  # noqa: ANN001
    """A legend inside the axes (at most 3 columns, so that it never runs off the figure)."""
    ax.legend(loc=loc, fontsize=7, ncol=max(1, min(3, n)), framealpha=0.85)


def _finish(fig, axes, name: str, title: str, logs: list[FlightData]):  # noqa: ANN001, ANN202
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(f"{title}\n{flights_caption(logs)}", fontsize=10)
    fig.align_ylabels(axes)
    fig.tight_layout()
    fig.rctfc_name = name  # the PNG's file name
    return fig


def _positions(plt, logs: list[FlightData], title: str):  # noqa: ANN001, ANN202
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6.8))
    for i, (ax, a) in enumerate(zip(axes, "xyz", strict=True)):
        _shade(ax, logs, legend=i == 0)
        ref = logs[0]
        _line(ax, ref.t, ref.cols[f"ref_{a}_m"], "k--", lw=1.2, label="reference")
        for d in logs:
            _line(ax, d.t, d.cols[f"{a}_m"], lw=1.0, label=d.label)
        ax.set_ylabel(f"{AXES[i]} [m]")
        ax.grid(alpha=0.3)
    _legend(axes[0], len(logs) + 2)
    return _finish(fig, axes, "positions.png", f"{title}positions vs reference (NED)", logs)


def _quaternions(plt, logs: list[FlightData], title: str):  # noqa: ANN001, ANN202
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 7.8))
    for k, (ax, c) in enumerate(zip(axes, "wxyz", strict=True)):
        _shade(ax, logs, legend=k == 0)
        for j, d in enumerate(logs):
            color = f"C{j}"
            _line(ax, d.t, d.cols[f"q{c}"], color=color, lw=1.0, label=f"{d.label} q")
            _line(ax, d.t, d.cols[f"qr_{c}"], color=color, ls="--", lw=0.9, alpha=0.8, label=f"{d.label} q^r")
        ax.set_ylabel(f"q{k} [1]")
        ax.grid(alpha=0.3)
    _legend(axes[0], 2 * len(logs) + 1, loc="lower right")
    return _finish(fig, axes, "quaternions.png", f"{title}attitude quaternion vs desired q^r", logs)


def _errors(plt, logs: list[FlightData], title: str):  # noqa: ANN001, ANN202
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6.8))
    for i, (ax, a) in enumerate(zip(axes, "xyz", strict=True)):
        _shade(ax, logs, legend=i == 0)
        ax.axhline(0.0, color="0.55", lw=0.6, ls=":", zorder=1)  # behind the traces: a near-zero trace stays visible
        for d in logs:
            _line(ax, d.t, d.cols[f"err_{a}_m"], lw=1.0, label=d.label, zorder=3)
        ax.set_ylabel(f"error {a} [m]")
        ax.grid(alpha=0.3)
    _legend(axes[0], len(logs) + 1)
    return _finish(fig, axes, "errors.png", f"{title}position tracking error p - p^r", logs)


def _attitude_error(plt, logs: list[FlightData], title: str):  # noqa: ANN001, ANN202
    fig, ax = plt.subplots(1, 1, figsize=(8, 3.6))
    _shade(ax, logs, legend=True)
    for d in logs:
        _line(ax, d.t, attitude_error_deg(d), lw=1.0, label=d.label)
    ax.set_ylabel("angle(q, q^r) [deg]")
    ax.set_yscale("symlog", linthresh=0.1)
    ax.grid(alpha=0.3)
    _legend(ax, len(logs) + 1)
    return _finish(fig, [ax], "attitude_error.png", f"{title}attitude error", logs)


def rotor_floor(logs: list[FlightData]) -> tuple[float, str]:
    """The command at the rotors' w_min floor, (w_min/w_max)^2, of the flights' nominal vehicle (run.json
    scenario), and where it came from."""
    from rctfc.errors import RctfcError
    from rctfc.vehicle import VehicleParams

    for d in logs:
        name = d.run.get("scenario_nominal") or d.run.get("scenario")
        if isinstance(name, str):
            try:
                from sim.scenario import load_scenario

                p = load_scenario(name).nominal
                return (p.w_min_rad_s / p.w_max_rad_s) ** 2, f"scenario {name}"
            except (RctfcError, OSError):
                continue
    p = VehicleParams()
    return (p.w_min_rad_s / p.w_max_rad_s) ** 2, "default vehicle"


def _controls(plt, logs: list[FlightData], title: str):  # noqa: ANN001, ANN202
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 8.8))
    floor, source = rotor_floor(logs)
    for k, ax in enumerate(axes[:4]):
        _shade(ax, logs, legend=k == 0)
        ax.axhline(1.0, color="r", lw=0.7, ls="--", zorder=1,
                   label=f"rotor limits c = 1 (w_max), c = {floor:.4f} (w_min; {source})" if k == 0 else None)
        ax.axhline(floor, color="r", lw=0.7, ls="--", zorder=1)
        for d in logs:
            _line(ax, d.t, d.cols[f"c{k + 1}"], lw=0.8, label=d.label)
        ax.set_ylabel(f"c{k + 1} [1]")
        ax.set_ylim(-0.05, 1.08)
        ax.grid(alpha=0.3)
    _shade(axes[4], logs)
    for d in logs:
        _line(axes[4], d.t, d.cols["thrust_n"], lw=0.8, label=d.label)
    axes[4].set_ylabel("thrust f_T [N]")
    axes[4].grid(alpha=0.3)
    _legend(axes[0], len(logs) + 3, loc="lower right")
    name = f"{title}control inputs: rotor commands c_i = w_i^2/w_max^2, thrust f_T"
    return _finish(fig, axes, "controls.png", name, logs)


def _track(plt, logs: list[FlightData], title: str):  # noqa: ANN001, ANN202
    """Top view: north up, east right, equal scales."""
    fig, ax = plt.subplots(1, 1, figsize=(6.5, 6.5))
    ref = logs[0]
    step = max(1, len(ref.t) // MAX_POINTS)  # a path, not a time series: every step-th point
    ax.plot(ref.cols["ref_y_m"][::step], ref.cols["ref_x_m"][::step], "k--", lw=1.2, label="reference")
    for d in logs:
        k = max(1, len(d.t) // MAX_POINTS)
        ax.plot(d.cols["y_m"][::k], d.cols["x_m"][::k], lw=1.0, label=d.label)
        ax.plot(d.cols["y_m"][:1], d.cols["x_m"][:1], "o", ms=4, color="0.3")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    _legend(ax, len(logs) + 1)
    fig.suptitle(f"{title}top view (north-east; o = start)\n{flights_caption(logs)}", fontsize=10)
    fig.tight_layout()
    fig.rctfc_name = "track.png"
    return fig


FIGURES = (_positions, _quaternions, _errors, _attitude_error, _controls, _track)


def build_figures(logs: Sequence[FlightData], title: str = "") -> list:
    """The matplotlib figures (not saved) for loaded flights; each has .rctfc_name, its PNG name."""
    if not logs:
        raise InputError("plot: no flight logs given")
    plt = _pyplot()
    logs = _unique_labels(list(logs))
    prefix = f"{title}: " if title else ""
    return [fig_fn(plt, logs, prefix) for fig_fn in FIGURES]


def plot_flights(logs: Sequence[FlightData], out_dir: str | Path, title: str = "") -> list[Path]:
    """Write every figure for already loaded flights into out_dir; returns the PNG paths."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fig in build_figures(logs, title):
        path = out / fig.rctfc_name
        fig.savefig(path, dpi=DPI)
        paths.append(path)
        plt.close(fig)
    return paths


def plot_logs(log_dirs: Sequence[str | Path], out_dir: str | Path, title: str = "") -> list[Path]:
    """Load each flight folder and write the figures (overlaid when several) into out_dir."""
    logs = [load_log(p) for p in log_dirs]
    return plot_flights(logs, out_dir, title)


# ---------------------------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("logs", nargs="+", metavar="LOGDIR", help="flight log folder(s) (flight.csv, run.json)")
    p.add_argument("-o", "--out", metavar="OUTDIR",
                   help="where to write the PNGs (default: the log folder for one log, else ./plots)")
    p.add_argument("--title", default="", help="prefix of every figure title")


def run(args: argparse.Namespace) -> int:
    logs = [load_log(p) for p in args.logs]
    out = Path(args.out) if args.out else (logs[0].folder if len(logs) == 1 else Path("plots"))
    paths = plot_flights(logs, out, args.title)
    for d in logs:
        rms = ((d.run.get("summary") or {}).get("tracking") or {}).get("rms_m")
        if isinstance(rms, dict) and all(isinstance(rms.get(a), int | float) for a in "xyz"):
            vals = ", ".join(f"{a} {rms[a]:.4f}" for a in "xyz")
            norm = math.sqrt(sum(rms[a] ** 2 for a in "xyz"))
            print(f"{d.label}: RMS error after {d.metrics_from_s:g} s [m]: {vals} (norm {norm:.4f})")
    for p in paths:
        print(p)
    return 0
