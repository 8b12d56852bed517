"""Bad input (issue 14, item 3): one line naming the flag or file, exit 2, before anything is created or
started; broken pipes end quietly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from rctfc.cli import main

HOVER = str(ROOT / "mission" / "hover.yaml")
PAPER = str(ROOT / "mission" / "paper_sine.yaml")


def refused(capsys, *argv: str) -> str:
    """Run `rctfc ARGV` in-process: exit 2 and exactly one error line (deprecation warnings aside)."""
    code = main(list(argv))
    err = [line for line in capsys.readouterr().err.splitlines() if "deprecated" not in line]
    assert code == 2, (argv, err)
    assert len(err) == 1 and "error:" in err[0], err
    return err[0]


@pytest.fixture
def cwd(tmp_path, monkeypatch) -> Path:
    """An empty working folder: whatever a refused command creates shows up here."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("args, says", [
    (["--control-rate", "0"], "--control-rate"),
    (["--control-rate", "333"], "divides the scenario's physics_rate_hz"),
    (["--signing-key", ""], "--signing-key: empty"),
    (["--duration", "-5"], "--duration"),
    (["--set", "bogus=1"], "unknown option 'bogus'"),
    (["--no-rct", "--controller", "se3"], "--no-rct"),
    (["--max-rms", "-1"], "--max-rms -1"),
    (["--seed", "-3"], "--seed: -3"),
    (["--speed", "2"], "only with --realtime"),
    (["--realtime", "--speed", "0"], "--speed 0"),
    (["--connect", "bogus"], "--connect 'bogus'"),
    (["--autopilot", "ardupilot"], "--output rotors: ArduPilot does not accept it"),
    (["--autopilot", "ardupilot", "--output", "px4-actuators"], "--output px4-actuators: ArduPilot"),
])
def test_fly_refuses_bad_options_before_creating_the_log_folder(capsys, cwd, args, says):
    line = refused(capsys, "fly", HOVER, *args)
    assert says in line
    assert list(cwd.iterdir()) == []  # no runs/ folder


@pytest.mark.parametrize("command", ["fly", "control"])
@pytest.mark.parametrize("log_dir", ["/proc/rctfc-no/such", "/dev/null"])
def test_an_invalid_log_dir_is_bad_input_not_a_traceback(capsys, cwd, command, log_dir):
    line = refused(capsys, command, HOVER, "--log-dir", log_dir, "--connect", "udpout:127.0.0.1:9")
    assert f"--log-dir {log_dir}" in line and "writable" in line


def test_control_refuses_an_unwritable_old_style_log_folder(capsys, cwd):
    line = refused(capsys, "control", HOVER, "--log", "/dev/null/flight")
    assert "--log /dev/null/flight" in line


def test_control_refuses_a_zero_control_rate_and_a_bogus_link(capsys, cwd):
    assert "--control-rate: must be > 0" in refused(capsys, "control", HOVER, "--control-rate", "0")
    assert "--connect 'bogus'" in refused(capsys, "control", HOVER, "--connect", "bogus")


@pytest.mark.parametrize("args, says", [
    (["--duration", "-1"], "--duration -1"),
    (["--seed", "-3"], "--seed: -3"),
    (["--speed", "2"], "only with --realtime"),
    (["--link", "bogus"], "--link 'bogus': not a MAVLink connection string"),
    (["--gcs", "udpout:127.0.0.1:0"], "--gcs"),
    (["--control-rate", "333"], "--control-rate 333"),
])
def test_sim_refuses_bad_options(capsys, cwd, args, says):
    assert says in refused(capsys, "sim", *args)


def test_a_serial_link_without_pyserial_says_so(capsys, cwd):
    import importlib.util

    if importlib.util.find_spec("serial") is not None:  # then the device form is accepted: check the form only
        from rctfc.cliargs import parse_url

        assert parse_url("/dev/ttyUSB0,57600", "--link") == ("/dev/ttyUSB0", 57600)
        return
    assert "needs pyserial" in refused(capsys, "sim", "--link", "/dev/ttyUSB0,57600")


def test_mission_import_of_a_binary_file(capsys, cwd):
    (cwd / "junk.plan").write_bytes(bytes(range(256)) * 8)
    assert "not UTF-8 text" in refused(capsys, "mission", "import", "junk.plan")


@pytest.mark.parametrize("out", ["/proc/x.yaml", "/dev/null/x.yaml", "no/such/folder/x.yaml", "."])
def test_mission_import_to_an_unwritable_path(capsys, cwd, out):
    line = refused(capsys, "mission", "import", str(ROOT / "mission" / "qgc_survey.plan"), "-o", out)
    assert f"-o {out}" in line
    assert sorted(p.name for p in cwd.iterdir()) == []


@pytest.mark.parametrize("argv", [["mission", "sample", PAPER, "--dt", "0.001"], ["mission", "check", PAPER, HOVER]])
def test_a_closed_pipe_ends_quietly(argv):
    """`rctfc mission sample F | head -2`: no BrokenPipeError traceback, exit 0."""
    proc = subprocess.Popen([sys.executable, "-m", "rctfc", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()  # the reader goes away, as head does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err and err == ""


def test_bad_input_in_a_real_process_is_one_line_and_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", HOVER, "--control-rate", "333"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--control-rate 333" in r.stderr
    assert list(tmp_path.iterdir()) == []
    r = subprocess.run([sys.executable, "-m", "sim", "--link", "bogus"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "No module named" not in r.stderr
