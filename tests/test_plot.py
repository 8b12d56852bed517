"""`rctfc plot`: PNGs from a real flight log (rctfc fly), overlays, and one-line errors on bad input."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rctfc.cli import main
from rctfc.plot import PLOT_HINT, build_figures, load_log, plot_logs, run_label, thin

ROOT = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = ("positions.png", "quaternions.png", "errors.png", "attitude_error.png", "controls.png", "track.png")


@pytest.fixture(scope="module")
def flight_log(tmp_path_factory) -> Path:
    """One real flight: simulator and controller processes in lockstep (hover mission, ~7 s wall)."""
    parent = tmp_path_factory.mktemp("flights")
    proc = subprocess.run(
        [sys.executable, "-m", "rctfc", "fly", "mission/hover.yaml", "--log-dir", str(parent), "--no-color"],
        cwd=ROOT, capture_output=True, text=True, timeout=180,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (folder,) = [p for p in parent.iterdir() if p.is_dir()]
    return folder


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _read_png(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    assert path.read_bytes()[:8] == PNG_SIGNATURE, path
    return mpimg.imread(path)


@pytest.fixture(scope="module")
def figures(flight_log: Path, tmp_path_factory) -> tuple[Path, str]:
    """`rctfc plot LOGDIR` without -o on a copy of the log: the figures land in the log folder."""
    copy = tmp_path_factory.mktemp("single") / flight_log.name
    shutil.copytree(flight_log, copy)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["plot", str(copy)]) == 0
    return copy, buf.getvalue()


def test_plot_writes_valid_pngs(figures: tuple[Path, str]) -> None:
    out, printed = figures
    assert "RCT: RMS error" in printed
    for name in FIGURES:
        img = _read_png(out / name)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 500
        assert float(img[..., :3].std()) > 0.01  # not a blank canvas
        assert str(out / name) in printed


def test_log_is_read_with_units_stripped(flight_log: Path) -> None:
    d = load_log(flight_log)
    assert d.label == "RCT"
    n = len(d.t)
    assert n > 1000 and all(len(v) == n for v in d.cols.values())
    assert np.all(np.diff(d.t) > 0.0)
    # the hover mission climbs to 1 m: z (NED, down) reaches about -1
    assert d.cols["z_m"].min() == pytest.approx(-1.0, abs=0.05)
    # every CSV value is printed with 9 significant digits: each carries a relative rounding error <= 5e-9
    z, ref, err = d.cols["z_m"], d.cols["ref_z_m"], d.cols["err_z_m"]
    assert np.all(np.abs(err - (z - ref)) <= 5e-9 * (np.abs(z) + np.abs(ref) + np.abs(err)) + 1e-15)


def test_overlay_of_two_logs(flight_log: Path, figures: tuple[Path, str], tmp_path: Path) -> None:
    off = tmp_path / "off"
    shutil.copytree(flight_log, off)
    run = json.loads((off / "run.json").read_text())
    run["controller_options"] = {"rct_enabled": "False"}
    (off / "run.json").write_text(json.dumps(run))
    both = plot_logs([flight_log, off], tmp_path / "both")
    assert [p.name for p in both] == list(FIGURES)
    assert [load_log(p).label for p in (flight_log, off)] == ["RCT", "RCT off"]
    for b in both:
        ia, ib = _read_png(figures[0] / b.name), _read_png(b)
        assert ia.shape == ib.shape and not np.array_equal(ia, ib)  # a second curve and legend entry


def test_labels() -> None:
    f = Path("some/run-7")
    assert run_label({}, f) == "run-7"
    assert run_label({"controller": "pid"}, f) == "PID"
    assert run_label({"controller": "se3"}, f) == "SE(3)"
    assert run_label({"controller": "rct", "controller_options": {"rct_enabled": False}}, f) == "RCT off"
    assert run_label({"controller": "rct", "controller_options": {"rct_enabled": "True"}}, f) == "RCT"


def _write_csv(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "flight.csv").write_text(text)
    return folder


def _error_line(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("rctfc plot: error: ")
    return err


def test_bad_inputs_give_one_line_errors(flight_log: Path, tmp_path: Path, capsys) -> None:
    missing = tmp_path / "nope"
    assert str(missing) in _error_line(capsys, ["plot", str(missing)])

    empty = tmp_path / "empty"
    empty.mkdir()
    err = _error_line(capsys, ["plot", str(empty)])
    assert str(empty / "flight.csv") in err and "missing" in err

    header = (flight_log / "flight.csv").read_text().splitlines()[0]
    row = (flight_log / "flight.csv").read_text().splitlines()[1].split(",")
    bad_value = _write_csv(tmp_path / "badval", header + "\n" + ",".join(row) + "\n"
                           + ",".join(["0.001", "abc", *row[2:]]) + "\n")
    err = _error_line(capsys, ["plot", str(bad_value)])
    assert f"{bad_value / 'flight.csv'}:3: column ref_x_m: 'abc' is not a number" in err

    short_row = _write_csv(tmp_path / "short", header + "\n" + ",".join(row[:5]) + "\n")
    assert ":2: 5 fields" in _error_line(capsys, ["plot", str(short_row)])

    no_col = _write_csv(tmp_path / "nocol", header.replace("qr_w [1]", "qq [1]") + "\n" + ",".join(row) + "\n")
    assert "header lacks column 'qr_w'" in _error_line(capsys, ["plot", str(no_col)])

    no_rows = _write_csv(tmp_path / "norows", header + "\n")
    assert "no data rows" in _error_line(capsys, ["plot", str(no_rows)])

    bad_json = tmp_path / "badjson"
    shutil.copytree(flight_log, bad_json)
    (bad_json / "run.json").write_text("{not json")
    assert str(bad_json / "run.json") in _error_line(capsys, ["plot", str(bad_json)])

    # one bad folder among good ones still fails, naming the bad one
    assert str(missing) in _error_line(capsys, ["plot", str(flight_log), str(missing), "-o", str(tmp_path / "x")])


def test_thin_keeps_the_envelope() -> None:
    t = np.arange(20_000) * 1e-3
    y = np.where(np.arange(20_000) % 2 == 0, 1.0, 0.0) * np.sin(t)  # chattering between 0 and sin t
    tt, yy = thin(t, y, 1000)
    assert len(tt) <= 1000 + 40 and np.all(np.diff(tt) > 0.0)
    assert yy.max() == pytest.approx(y.max(), abs=1e-3) and yy.min() == pytest.approx(y.min(), abs=1e-3)
    assert len(thin(t[:500], y[:500], 1000)[1]) == 500  # short curves are drawn as they are


def test_without_matplotlib_says_how_to_install(flight_log: Path, tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from rctfc.cli import main\n"
        f"sys.exit(main(['plot', {str(flight_log)!r}, '-o', {str(tmp_path)!r}]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and PLOT_HINT in lines[0]
    assert PLOT_HINT in (ROOT / "README.md").read_text()  # the README's hint is the CLI's
    assert not list(tmp_path.glob("*.png"))


# ---- issue 14.8: what the figures say ------------------------------------------------------------------
def _overlay(flight_log: Path, metrics_from_s: float = 5.0) -> list:
    """Four flights' worth of labels (the compare overlay) from one log, with a metrics window."""
    logs = []
    for ctrl in ("rct", "pid", "se3", "rct"):
        d = load_log(flight_log)
        d.run = {**d.run, "controller": ctrl, "summary": {"tracking": {"metrics_from_s": metrics_from_s}}}
        if len(logs) == 3:
            d.run["controller_options"] = {"rct_enabled": False}
        d.label = run_label(d.run, d.folder)
        logs.append(d)
    return logs


def test_titles_name_mission_and_scenario(flight_log: Path) -> None:
    for fig in build_figures([load_log(flight_log)]):
        text = fig._suptitle.get_text()
        assert "mission hover" in text and "scenario nominal" in text, (fig.rctfc_name, text)


def test_grey_band_is_explained_and_legends_stay_inside(flight_log: Path) -> None:
    figs = build_figures(_overlay(flight_log))
    assert [f.rctfc_name for f in figs] == list(FIGURES)
    for fig in figs:
        fig.canvas.draw()
        box = fig.bbox
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        assert legends, fig.rctfc_name
        for leg in legends:
            e = leg.get_window_extent()
            assert e.x0 >= box.x0 - 1 and e.x1 <= box.x1 + 1 and e.y0 >= box.y0 - 1 and e.y1 <= box.y1 + 1, \
                (fig.rctfc_name, e, box)
        if fig.rctfc_name != "track.png":
            texts = [t.get_text() for t in legends[0].get_texts()]
            assert any("t < 5 s" in t and "not in the metrics" in t for t in texts), (fig.rctfc_name, texts)


def test_the_zero_line_is_behind_the_error_traces(flight_log: Path) -> None:
    (errors,) = [f for f in build_figures(_overlay(flight_log)) if f.rctfc_name == "errors.png"]
    for ax in errors.axes:
        zero = [ln for ln in ax.lines if list(ln.get_ydata()) == [0, 0]]
        traces = [ln for ln in ax.lines if ln not in zero]
        assert len(zero) == 1 and len(traces) == 4
        assert all(zero[0].get_zorder() < t.get_zorder() for t in traces)


def test_top_view_and_rotor_limits(flight_log: Path) -> None:
    figs = {f.rctfc_name: f for f in build_figures([load_log(flight_log)])}
    ax = figs["track.png"].axes[0]
    assert "east" in ax.get_xlabel() and "north" in ax.get_ylabel() and ax.get_aspect() == 1.0
    levels = sorted({round(float(ln.get_ydata()[0]), 6) for ln in figs["controls.png"].axes[0].lines
                     if len(set(ln.get_ydata())) == 1})
    assert levels == [round((100.0 / 1100.0) ** 2, 6), 1.0]  # nominal w_min 100, w_max 1100 rad/s


def test_readme_dashboard_snapshot_matches_the_command_above_it() -> None:
    import re

    readme = (ROOT / "README.md").read_text()
    section = readme.split("## The dashboard", 1)[1].split("\n## ", 1)[0]
    command_port = re.search(r"rctfc dash udpin:127\.0\.0\.1:(\d+)'", section).group(1)
    snapshot_port = re.search(r"```text\nrctfc dash udpin:127\.0\.0\.1:(\d+)", section).group(1)
    assert command_port == snapshot_port


def test_the_gallery_shows_every_figure_and_names_its_command() -> None:
    import re

    readme = (ROOT / "docs" / "gallery" / "README.md").read_text()
    assert "python tools/gallery.py" in readme
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", readme)
    for folder in ("paper", "figure8"):
        assert sorted(Path(i).name for i in images if i.startswith(folder + "/")) == sorted(FIGURES)
    for img in images:
        assert _read_png(ROOT / "docs" / "gallery" / img).shape[0] > 200, img
