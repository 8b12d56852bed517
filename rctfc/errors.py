"""Errors that end a command with a one-line message and a documented exit code."""

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_NO_LINK = 3
EXIT_FAILSAFE = 4
EXIT_MODE_LEFT = 5  # the vehicle left OFFBOARD (ground station, pilot, autopilot) before the mission's end
EXIT_INTERNAL = 70  # an unexpected exception (a bug): sysexits' EX_SOFTWARE
EXIT_INTERRUPTED = 130  # SIGINT; SIGTERM and SIGHUP give 128 + the signal number (143, 129)


class RctfcError(Exception):
    """Base: str(e) is the one-line message shown to the user."""

    exit_code = EXIT_ERROR


class InputError(RctfcError):
    """Bad input: say which file, which field, what is wrong, what is allowed."""

    exit_code = EXIT_BAD_INPUT


class LinkError(RctfcError):
    """No MAVLink peer, or the link was lost."""

    exit_code = EXIT_NO_LINK


class FlightError(RctfcError):
    """Failsafe or crash during a flight."""

    exit_code = EXIT_FAILSAFE


class ModeLeftError(RctfcError):
    """The vehicle left OFFBOARD (or was disarmed) before the mission's end, not by our command."""

    exit_code = EXIT_MODE_LEFT
