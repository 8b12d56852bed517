"""Each personality's parameter set, as the parameter protocol serves it. No I/O.

Values come from the scenario and the plant's nominal vehicle, under the autopilots' own names:
- PX4: MPC_THR_HOVER (hover throttle), COM_OF_LOSS_T (offboard loss timeout, s), MPC_LAND_SPEED (m/s)
  and the inner-loop gains MC_{ROLL,PITCH,YAW}_P, MC_*RATE_P/I/D, MC_*RATE_MAX (deg/s), MC_YAW_WEIGHT.
- ArduPilot Copter: MOT_THST_HOVER (hover throttle), GUID_OPTIONS (bitmask; bit 3: SET_ATTITUDE_TARGET
  thrust is thrust, not a climb rate), GUID_TIMEOUT (s), LAND_SPEED and WPNAV_SPEED_UP / _DN (cm/s) and
  the inner-loop gains ATC_ANG_{RLL,PIT,YAW}_P, ATC_RAT_*_P/I/D.
The hover throttle is rctfc.actuation.hover_throttle(nominal) = m g / (4 k_fw w_max^2), the normalized
collective thrust of SET_ATTITUDE_TARGET (rctfc/actuation.py). It is read-only: it describes the
airframe. Timeouts, options and gains (which retune the running loops) are writable within the
documented ranges (PARAM_SET replies with the new value, or with the unchanged value and a STATUSTEXT
when refused, as the protocol asks). `rctfc sim --param-set NAME=VALUE` sets them at start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from rctfc.actuation import hover_throttle
from rctfc.vehicle import VehicleParams

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9
GUID_OPTION_THRUST_IS_THRUST = 1 << 3  # ArduPilot GUID_OPTIONS bit 3: SetAttitudeTarget interprets thrust as thrust


@dataclass
class Param:
    name: str
    value: float
    doc: str
    lo: float | None = None  # None: read-only
    hi: float | None = None
    is_int: bool = False
    on_set: Callable[[float], None] | None = None

    @property
    def writable(self) -> bool:
        return self.lo is not None

    @property
    def mav_type(self) -> int:
        return MAV_PARAM_TYPE_INT32 if self.is_int else MAV_PARAM_TYPE_REAL32


class ParamTable:
    """An ordered parameter set: index and name lookup, checked writes."""

    def __init__(self, params: list[Param]) -> None:
        self.params = params
        self._by_name = {p.name: i for i, p in enumerate(params)}

    def __len__(self) -> int:
        return len(self.params)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def index_of(self, name: str) -> int | None:
        return self._by_name.get(name)

    def __getitem__(self, name: str) -> float:
        return self.params[self._by_name[name]].value

    def set(self, name: str, value: float) -> str | None:
        """Write a value; None if done, else the reason it was refused (one line)."""
        i = self._by_name.get(name)
        if i is None:
            return f"{name}: no such parameter"
        p = self.params[i]
        if not p.writable:
            return f"{name} is read-only in the simulator"
        if not math.isfinite(value) or not p.lo <= value <= p.hi or (p.is_int and value != int(value)):
            kind = "an integer" if p.is_int else "a number"
            return f"{name}: {value:g} refused (allowed: {kind} in [{p.lo:g}, {p.hi:g}])"
        p.value = float(int(value)) if p.is_int else float(value)
        if p.on_set is not None:
            p.on_set(p.value)
        return None


def parse_param_overrides(pairs: list[str]) -> list[tuple[str, float]]:
    """`--param-set NAME=VALUE` pairs (checked against a personality's set later, by apply_overrides)."""
    from rctfc.errors import InputError

    out = []
    for pair in pairs:
        name, sep, value = pair.partition("=")
        try:
            out.append((name.strip().upper(), float(value)))
        except ValueError:
            sep = ""
        if not sep:
            raise InputError(f"--param-set {pair!r}: expected NAME=VALUE with a number, e.g. GUID_OPTIONS=8")
    return out


def apply_overrides(table: ParamTable, overrides: list[tuple[str, float]], personality: str) -> None:
    """Set start values; a name the personality does not have or a refused value is InputError (exit 2)."""
    from rctfc.errors import InputError

    for name, value in overrides:
        if name not in table:
            names = ", ".join(p.name for p in table.params if p.writable)
            raise InputError(f"--param-set {name}: not a parameter of the {personality} personality "
                             f"(allowed: {names})")
        refused = table.set(name, value)
        if refused is not None:
            raise InputError(f"--param-set {refused}")


def build_params(personality: str, nominal: VehicleParams, autopilot) -> ParamTable:
    """The parameter set of a personality, bound to the autopilot's failsafe and guided settings."""
    fs = autopilot.failsafe

    def set_loss_t(v: float) -> None:
        fs.failsafe_timeout_s = v

    hover = hover_throttle(nominal)
    if personality == "px4":
        params = [
            Param("MPC_THR_HOVER", hover, "hover thrust, normalized [0, 1] (m g / 4 k_fw w_max^2)"),
            Param("COM_OF_LOSS_T", fs.failsafe_timeout_s, "offboard loss timeout (s, sim time)", 0.0, 60.0,
                  on_set=set_loss_t),
            Param("MPC_LAND_SPEED", fs.descent_m_s, "AUTO.LAND descent speed (m/s)"),
        ]
    elif personality == "ardupilot":
        params = [
            Param("MOT_THST_HOVER", hover, "hover thrust, normalized [0, 1] (m g / 4 k_fw w_max^2)"),
            Param("GUID_OPTIONS", 0.0, "guided options bitmask (bit 3: SET_ATTITUDE_TARGET thrust is thrust)",
                  0.0, 255.0, is_int=True),
            Param("GUID_TIMEOUT", 3.0, "guided attitude-target timeout (s): then level, zero climb rate", 0.1, 5.0),
            Param("LAND_SPEED", float(round(fs.descent_m_s * 100.0)), "LAND descent speed (cm/s)"),
            Param("WPNAV_SPEED_UP", 250.0, "climb rate at SET_ATTITUDE_TARGET thrust 1 (cm/s)"),
            Param("WPNAV_SPEED_DN", 150.0, "descent rate at SET_ATTITUDE_TARGET thrust 0 (cm/s)"),
        ]
    else:
        raise KeyError(personality)
    return ParamTable(params + _gain_params(personality, autopilot.input))


# Inner-loop gains by parameter name: (InnerLoopGains field, axis 0-2 or None for a scalar, unit scale).
# The values are the simulator's (sim/inner_loop.py: the autopilot's defaults, rate gains scaled to the
# plant's control authority); writing one retunes the running loop.
_AXES = {"px4": ("ROLL", "PITCH", "YAW"), "ardupilot": ("RLL", "PIT", "YAW")}


def _gain_names(personality: str) -> dict[str, tuple[str, int | None, float]]:
    deg = math.pi / 180.0
    names: dict[str, tuple[str, int | None, float]] = {}
    for i, ax in enumerate(_AXES[personality]):
        if personality == "px4":
            names[f"MC_{ax}_P"] = ("att_p", i, 1.0)
            for k in ("P", "I", "D"):
                names[f"MC_{ax}RATE_{k}"] = ("rate_" + k.lower(), i, 1.0)
            names[f"MC_{ax}RATE_MAX"] = ("rate_max_rad_s", i, deg)  # deg/s
        else:
            names[f"ATC_ANG_{ax}_P"] = ("att_p", i, 1.0)
            for k in ("P", "I", "D"):
                names[f"ATC_RAT_{ax}_{k}"] = ("rate_" + k.lower(), i, 1.0)
    if personality == "px4":
        names["MC_YAW_WEIGHT"] = ("yaw_weight", None, 1.0)
    return names


def _gain_params(personality: str, stage) -> list[Param]:
    from dataclasses import replace

    out = []
    for name, (fld, axis, unit) in _gain_names(personality).items():
        current = getattr(stage.gains, fld)
        value = (current if axis is None else current[axis]) / unit

        def on_set(v: float, fld: str = fld, axis: int | None = axis, unit: float = unit) -> None:
            old = getattr(stage.gains, fld)
            new = v * unit if axis is None else tuple(v * unit if i == axis else x for i, x in enumerate(old))
            stage.set_gains(replace(stage.gains, **{fld: new}))

        hi = 1.0 if fld == "yaw_weight" else 1000.0
        out.append(Param(name, value, f"inner loop: {fld}" + (f"[{axis}]" if axis is not None else ""), 0.0, hi,
                         on_set=on_set))
    return out
