"""One flag vocabulary across subcommands (README "Command-line conventions"): the mission is positional,
--log-dir is the parent folder, --control-rate / --stream-rate / --refresh / --out, deprecated aliases
warn once, and every --help shows defaults and an example."""

from __future__ import annotations

import argparse
import contextlib
import io

import pytest

from rctfc.cli import SUBCOMMANDS, build_parser, main


def parse(*argv: str) -> tuple[argparse.Namespace, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        parser, _, _ = build_parser(list(argv))
        args = parser.parse_args(list(argv))
    return args, err.getvalue()


def help_text(*argv: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        main([*argv, "--help"])
    return out.getvalue()


def all_parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    found = []
    for name in SUBCOMMANDS:
        _, p, _ = build_parser([name])
        found.append((name, p))
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                found += [(f"{name} {k}", sp) for k, sp in action.choices.items()]
    return found


@pytest.mark.parametrize("command", ["fly", "control", "compare"])
def test_the_mission_is_positional_everywhere(command):
    args, err = parse(command, "mission/hover.yaml")
    assert args.mission == "mission/hover.yaml" and err == ""


@pytest.mark.parametrize("command", ["fly", "control"])
def test_log_dir_is_the_parent_folder_for_fly_and_control(command):
    args, err = parse(command, "mission/hover.yaml", "--log-dir", "somewhere")
    assert args.log_dir == "somewhere" and err == ""
    p = next(p for n, p in all_parsers() if n == command)
    assert "parent folder" in next(a.help for a in p._actions if "--log-dir" in a.option_strings)


def test_control_rate_stream_rate_refresh_and_out():
    assert parse("fly", "m.yaml", "--control-rate", "500")[0].control_rate == 500
    assert parse("control", "m.yaml", "--control-rate", "250")[0].control_rate == 250
    assert parse("sim", "--control-rate", "500")[0].control_rate == 500
    assert parse("sim", "--stream-rate", "ATTITUDE=50", "--stream-rate", "HEARTBEAT=2")[0].stream_rate == [
        "ATTITUDE=50", "HEARTBEAT=2"]
    assert parse("dash", "udpin:127.0.0.1:0", "--refresh", "10")[0].refresh == 10
    assert parse("compare", "--out", "x")[0].out == "x"
    assert parse("plot", "log", "--out", "x")[0].out == "x"
    assert parse("mission", "import", "a.plan", "--out", "x.yaml")[0].out == "x.yaml"


@pytest.mark.parametrize("old, new", [
    (("fly", "m.yaml", "--log", "d"), ("log_dir", "d")),
    (("fly", "m.yaml", "--rate", "500"), ("control_rate", 500.0)),
    (("control", "--mission", "m.yaml"), ("mission_flag", "m.yaml")),
    (("control", "m.yaml", "--link", "udpout:127.0.0.1:1"), ("connect", "udpout:127.0.0.1:1")),
    (("control", "m.yaml", "--log", "d"), ("log_folder", "d")),  # the old meaning: the folder itself
    (("compare", "--mission", "m.yaml"), ("mission_flag", "m.yaml")),
    (("sim", "--rate", "ATTITUDE=5"), ("stream_rate", ["ATTITUDE=5"])),
    (("dash", "u", "--rate", "2"), ("refresh", 2.0)),
    (("dash", "u", "--sysid", "3"), ("system_id", 3)),
    (("mission", "import", "a.plan", "--output", "o.yaml"), ("out", "o.yaml")),
])
def test_old_spellings_still_work_with_one_warning_line(old, new):
    args, err = parse(*old)
    dest, value = new
    assert getattr(args, dest) == value
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "deprecated" in lines[0] and old[-2] in lines[0], err


def test_deprecated_mission_flag_resolves_and_refuses_two_missions():
    from rctfc.cliargs import resolve_mission
    from rctfc.errors import InputError

    args, _ = parse("control", "--mission", "m.yaml")
    assert resolve_mission(args) == "m.yaml"
    args, _ = parse("control", "a.yaml", "--mission", "b.yaml")
    with pytest.raises(InputError, match="given twice"):
        resolve_mission(args)
    args, _ = parse("compare")
    assert resolve_mission(args, "mission/paper_sine.yaml") == "mission/paper_sine.yaml"


def test_every_help_has_an_example_and_a_description():
    for name, p in all_parsers():
        assert p.epilog and "example:" in p.epilog and "rctfc" in p.epilog, name
        assert p.description, name


def test_every_help_shows_the_defaults():
    for name, p in all_parsers():
        for a in p._actions:
            if a.help == argparse.SUPPRESS or not a.option_strings or a.nargs == 0 or a.default is None \
                    or a.default == [] or a.default is argparse.SUPPRESS:
                continue
            if isinstance(a, argparse._HelpAction | argparse._VersionAction):
                continue
            assert "default" in p._get_formatter()._format_action(a), (name, a.option_strings)


def test_help_of_fly_names_the_flags_of_the_convention():
    text = help_text("fly")
    for flag in ("MISSION", "--log-dir", "--control-rate", "example:", "(default: runs)"):
        assert flag in text, flag
    assert "--rate " not in text and "--log " not in text  # aliases are not advertised
