"""Control laws: the paper's RCT controller and the PID / SE(3) baselines, behind one registry.

    make_controller(name, nominal, rate_hz, **options) -> Controller     name in CONTROLLER_NAMES

Every controller only knows the nominal VehicleParams and runs one update() per control period.
Options of "rct" are the fields of RCTConfig (CONTROLLER_OPTIONS["rct"] describes them for a CLI);
the baselines take their own keyword options (see rctfc/control/pid.py, se3.py). Modules are imported
only when their controller is asked for.
"""

from __future__ import annotations

import importlib
from typing import Any, Protocol

from rctfc.control.rct_config import OptionSpec, RCTConfig, option_specs
from rctfc.errors import InputError
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams

__all__ = [
    "CONTROLLERS", "CONTROLLER_NAMES", "CONTROLLER_OPTIONS", "Controller", "OptionSpec", "RCTConfig",
    "make_controller",
]


class Controller(Protocol):
    """What every control law offers the loop (in-process, lockstep node or real time)."""

    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput: ...

    def reset(self) -> None: ...


# name -> (module, class); each class takes (nominal: VehicleParams, rate_hz: float, **options)
CONTROLLERS: dict[str, tuple[str, str]] = {
    "rct": ("rctfc.control.rct", "RCTController"),
    "pid": ("rctfc.control.pid", "PIDController"),
    "se3": ("rctfc.control.se3", "SE3Controller"),
}
CONTROLLER_NAMES = tuple(CONTROLLERS)
CONTROLLER_OPTIONS: dict[str, list[OptionSpec]] = {"rct": option_specs()}


def make_controller(name: str, nominal: VehicleParams, rate_hz: float, **options: Any) -> Controller:
    """A fresh controller by name; bad names or options raise InputError (one line)."""
    if name not in CONTROLLERS:
        raise InputError(f"controller {name!r} unknown (allowed: {', '.join(CONTROLLER_NAMES)})")
    module_name, class_name = CONTROLLERS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        if e.name != module_name:
            raise
        raise InputError(f"controller {name!r} is not available in this build ({module_name} missing)") from e
    cls = getattr(module, class_name)
    return cls(nominal, rate_hz, **options)
