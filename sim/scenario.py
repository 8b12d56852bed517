"""Simulation scenarios from YAML: nominal and true vehicle, disturbances, noise, ground, initial state.

`load_scenario("paper")` reads sim/scenarios/paper.yaml; any other argument containing a path separator
or ending in .yaml/.yml is read as a file. Every key is checked: unknown keys, wrong types and values out
of range raise rctfc.errors.InputError with a one-line `file:line: key.path: problem (allowed: ...)`.
The shipped files document every key in comments. The controller must only read `Scenario.nominal`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import NoReturn

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from rctfc import inputfile
from rctfc.errors import InputError
from rctfc.quat import Quat, Vec3, from_euler
from rctfc.vehicle import VehicleParams
from sim.disturbance import SIGNAL_TYPES, DisturbanceConfig, SignalConfig
from sim.plant import GroundConfig, InitialState, Plant
from sim.sensors import VEL_SOURCES, SensorModel, SensorNoiseConfig

MAX_SEED = 2**32 - 1  # seeds are 0 .. 2^32 - 1 (documented; like numpy's)
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
UNCERTAIN_PARAMS = ("mass_kg", "jx_kg_m2", "jy_kg_m2", "jz_kg_m2", "arm_length_m", "k_fm_m", "k_fw_n_s2")
VEHICLE_KEYS = tuple(f.name for f in fields(VehicleParams))
SIGNAL_KEYS: dict[str, tuple[str, ...]] = {
    "none": (),
    "constant": ("value",),
    "sine": ("amplitude", "freq_rad_s", "phase_rad", "offset"),
    "gust": ("mean", "std", "corr_time_s", "grid_s"),
}
SIGNAL_REQUIRED: dict[str, tuple[str, ...]] = {
    "none": (), "constant": ("value",), "sine": ("amplitude",), "gust": ("std", "corr_time_s"),
}
TOP_KEYS = (
    "name", "description", "seed", "vehicle", "uncertainty", "motor", "disturbance", "sensors", "ground",
    "crash", "initial", "physics_rate_hz", "control_rate_hz", "failsafe_timeout_s", "transport",
)
TRANSPORT_KEYS = ("sensor_delay_s", "actuator_delay_s", "sensor_jitter_s")


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario. `true` = `nominal` scaled by `uncertainty` (the plant's real parameters)."""

    name: str
    nominal: VehicleParams
    true: VehicleParams
    description: str = ""
    uncertainty: dict[str, float] = field(default_factory=dict)  # per-parameter factor true/nominal
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    motor_tau_s: float = 0.0
    motor_slew_rad_s2: float = 0.0  # rotor slew limit |w'| (rad/s^2), 0 = none
    sensor_delay_s: float = 0.0  # transport delay sensors -> controller (sim.rig.Rig)
    actuator_delay_s: float = 0.0  # transport delay controller -> rotors
    sensor_jitter_s: float = 0.0  # `rctfc sim --telemetry realistic`: extra delay per datagram, uniform in [0, this]
    sensors: SensorNoiseConfig = field(default_factory=SensorNoiseConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    initial: InitialState = field(default_factory=InitialState)
    physics_rate_hz: int = 1000
    control_rate_hz: int = 1000
    failsafe_timeout_s: float = 0.5
    crash_tilt_deg: float = 90.0
    seed: int = 0
    source: Path | None = None

    @property
    def crash_speed_m_s(self) -> float:
        return self.ground.crash_speed_m_s

    @property
    def physics_dt_s(self) -> float:
        return 1.0 / self.physics_rate_hz

    @property
    def control_dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def physics_steps_per_control(self) -> int:
        return self.physics_rate_hz // self.control_rate_hz

    def with_uncertainty(self, **factors: float) -> Scenario:
        """Copy whose true plant is nominal scaled by these factors (e.g. for Monte Carlo draws)."""
        bad = [k for k in factors if k not in UNCERTAIN_PARAMS]
        if bad:
            allowed = ", ".join(UNCERTAIN_PARAMS)
            raise InputError(f"uncertainty: unknown parameter {bad[0]!r} (allowed: {allowed})")
        return replace(self, uncertainty=dict(factors), true=self.nominal.scaled(**factors))

    def make_plant(self, seed: int | None = None) -> Plant:
        """The true plant with this scenario's disturbances (seeded: seed, else the scenario's seed)."""
        s = self.seed if seed is None else seed
        return Plant(
            self.true,
            motor_tau_s=self.motor_tau_s,
            motor_slew_rad_s2=self.motor_slew_rad_s2,
            disturbance=self.disturbance.build(s),
            ground=self.ground,
            initial=self.initial,
            crash_tilt_rad=math.radians(self.crash_tilt_deg),
            air_start_hover=True,
        )

    def make_sensors(self, seed: int | None = None, rate_hz: float | None = None) -> SensorModel:
        """The sensor model sampled at rate_hz (default: the control rate)."""
        return SensorModel(self.sensors, self.seed if seed is None else seed, rate_hz or self.control_rate_hz)

    def make_rig(self, seed: int | None = None, control_rate_hz: int | None = None):  # noqa: ANN201
        """Plant + transport delays + sensors (sim.rig.Rig), as both loops fly it."""
        from sim.rig import Rig

        return Rig(self, seed, control_rate_hz)


# ------------------------------------------------------------------------------------------ files
def list_scenarios() -> list[str]:
    """Names of the bundled scenarios (sim/scenarios/*.yaml)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def resolve_scenario_path(name_or_path: str | os.PathLike[str]) -> Path:
    s = os.fspath(name_or_path)
    if Path(s).is_dir():
        raise InputError(f"{s}: is a directory, not a scenario file (allowed: a scenario .yaml file or one of: "
                         f"{', '.join(list_scenarios())})")
    if os.sep in s or "/" in s or s.endswith((".yaml", ".yml")):
        p = Path(s)
        if not p.is_file():
            raise InputError(f"{s}: no such scenario file")
        return p
    p = SCENARIO_DIR / f"{s}.yaml"
    if not p.is_file():
        names = ", ".join(list_scenarios())
        raise InputError(f"unknown scenario {s!r} (available: {names}, or a path to a .yaml file)")
    return p


def _display(p: Path) -> str:
    try:
        return os.path.relpath(p)
    except ValueError:
        return str(p)


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    path = resolve_scenario_path(name_or_path)
    src = _display(path)
    text = inputfile.read_text(path, src, "a scenario .yaml file")
    return parse_scenario(text, src, path)


def parse_scenario(text: str, src: str = "<scenario>", path: Path | None = None) -> Scenario:
    """Parse scenario YAML text; src names the file in error messages."""
    try:
        root = inputfile.compose(text, src)
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else 1
        raise InputError(f"{src}:{line}: YAML syntax error: {e.problem}") from e
    except yaml.YAMLError as e:
        raise InputError(f"{src}: YAML error: {e}") from e
    if root is None:
        raise InputError(f"{src}:1: empty scenario file (expected a mapping of: {', '.join(TOP_KEYS)})")
    r = _Reader(src)
    top = r.mapping(root, "", TOP_KEYS)
    default_name = path.stem if path is not None else "scenario"
    name = r.text(top["name"][1], "name") if "name" in top else default_name
    description = r.text(top["description"][1], "description") if "description" in top else ""
    seed = r.integer(top["seed"][1], "seed", ge=0, le=MAX_SEED) if "seed" in top else 0

    nominal, vehicle_node = _vehicle(r, top.get("vehicle"))
    factors = _uncertainty(r, top.get("uncertainty"))
    true = nominal.scaled(**factors)

    motor_tau_s = motor_slew = 0.0
    if "motor" in top:
        m = r.mapping(top["motor"][1], "motor", ("tau_s", "slew_rad_s2"))
        if "tau_s" in m:
            motor_tau_s = r.number(m["tau_s"][1], "motor.tau_s", ge=0.0, le=10.0)
        if "slew_rad_s2" in m:
            motor_slew = r.number(m["slew_rad_s2"][1], "motor.slew_rad_s2", ge=0.0)

    disturbance = _disturbance(r, top.get("disturbance"))
    sensors = _sensors(r, top.get("sensors"))

    crash_speed, crash_tilt = 2.0, 90.0
    if "crash" in top:
        c = r.mapping(top["crash"][1], "crash", ("speed_m_s", "tilt_deg"))
        if "speed_m_s" in c:
            crash_speed = r.number(c["speed_m_s"][1], "crash.speed_m_s", gt=0.0)
        if "tilt_deg" in c:
            crash_tilt = r.number(c["tilt_deg"][1], "crash.tilt_deg", gt=0.0, le=180.0)
    ground = GroundConfig(crash_speed_m_s=crash_speed)
    if "ground" in top:
        gm = r.mapping(top["ground"][1], "ground", ("enabled", "z_m"))
        enabled = r.boolean(gm["enabled"][1], "ground.enabled") if "enabled" in gm else True
        z_m = r.number(gm["z_m"][1], "ground.z_m") if "z_m" in gm else 0.0
        ground = GroundConfig(enabled=enabled, z_m=z_m, crash_speed_m_s=crash_speed)

    initial = _initial(r, top.get("initial"), ground)

    physics_hz = 1000
    if "physics_rate_hz" in top:
        physics_hz = r.integer(top["physics_rate_hz"][1], "physics_rate_hz", ge=1, le=100_000)
    control_hz = 1000
    if "control_rate_hz" in top:
        node = top["control_rate_hz"][1]
        control_hz = r.integer(node, "control_rate_hz", ge=1, le=100_000)
        if physics_hz % control_hz:
            r.fail(node, "control_rate_hz", f"{control_hz} does not divide physics_rate_hz = {physics_hz} "
                   "(allowed: a divisor of physics_rate_hz)")
    elif physics_hz % control_hz:
        r.fail(top["physics_rate_hz"][1], "physics_rate_hz",
               f"{physics_hz} is not a multiple of the default control_rate_hz = {control_hz}")
    failsafe = 0.5
    if "failsafe_timeout_s" in top:
        failsafe = r.number(top["failsafe_timeout_s"][1], "failsafe_timeout_s", gt=0.0, le=3600.0)
    delays = {k: 0.0 for k in TRANSPORT_KEYS}
    if "transport" in top:
        tm = r.mapping(top["transport"][1], "transport", TRANSPORT_KEYS)
        for k, (_, v) in tm.items():
            delays[k] = r.number(v, f"transport.{k}", ge=0.0, le=1.0) if k == "sensor_jitter_s" else \
                _whole_steps(r, v, f"transport.{k}", physics_hz)
    if "sensors" in top:
        sm = r.mapping(top["sensors"][1], "sensors", SENSOR_KEYS)
        if "latency_s" in sm:
            _whole_steps(r, sm["latency_s"][1], "sensors.latency_s", physics_hz)
        if "estimator_bandwidth_rad_s" in sm and not sensors.estimator_bandwidth_rad_s < 0.5 * control_hz:
            r.fail(sm["estimator_bandwidth_rad_s"][1], "sensors.estimator_bandwidth_rad_s",
                   f"{sensors.estimator_bandwidth_rad_s:g} too fast for control_rate_hz = {control_hz} "
                   f"(allowed: > 0 and < {0.5 * control_hz:g})")

    return Scenario(
        name=name, description=description, nominal=nominal, true=true, uncertainty=factors,
        disturbance=disturbance, motor_tau_s=motor_tau_s, motor_slew_rad_s2=motor_slew,
        sensor_delay_s=delays["sensor_delay_s"], actuator_delay_s=delays["actuator_delay_s"],
        sensor_jitter_s=delays["sensor_jitter_s"], sensors=sensors,
        ground=ground, initial=initial,
        physics_rate_hz=physics_hz, control_rate_hz=control_hz, failsafe_timeout_s=failsafe,
        crash_tilt_deg=crash_tilt, seed=seed, source=path,
    )


# -------------------------------------------------------------------------------------- sections
def _vehicle(r: _Reader, item: tuple[Node, Node] | None) -> tuple[VehicleParams, Node | None]:
    if item is None:
        return VehicleParams(), None
    node = item[1]
    m = r.mapping(node, "vehicle", VEHICLE_KEYS)
    values: dict[str, float] = {}
    for key, (_, v) in m.items():
        p = f"vehicle.{key}"
        values[key] = r.number(v, p, ge=0.0) if key == "w_min_rad_s" else r.number(v, p, gt=0.0)
    params = VehicleParams(**values)
    if params.w_max_rad_s <= params.w_min_rad_s:
        bad = m.get("w_max_rad_s", m.get("w_min_rad_s", (node, node)))[1]
        r.fail(bad, "vehicle.w_max_rad_s", f"{params.w_max_rad_s:g} must exceed w_min_rad_s = "
               f"{params.w_min_rad_s:g}")
    max_thrust = 4.0 * params.k_fw_n_s2 * params.w2_max
    weight = params.mass_kg * params.g_m_s2
    if max_thrust <= weight:
        r.fail(item[0], "vehicle", f"cannot hover: full thrust 4 k_fw w_max^2 = {max_thrust:.3g} N "
               f"<= weight m g = {weight:.3g} N (allowed: full thrust above the weight)")
    return params, node


def _uncertainty(r: _Reader, item: tuple[Node, Node] | None) -> dict[str, float]:
    if item is None:
        return {}
    m = r.mapping(item[1], "uncertainty", UNCERTAIN_PARAMS)
    return {k: r.number(v, f"uncertainty.{k}", gt=0.0, le=10.0) for k, (_, v) in m.items()}


def _signal(r: _Reader, node: Node, path: str) -> SignalConfig:
    if isinstance(node, ScalarNode) and node.tag.endswith(":str") and node.value == "none":
        return SignalConfig()
    m = r.mapping(node, path, ("type", *sorted({k for ks in SIGNAL_KEYS.values() for k in ks})))
    if "type" not in m:
        r.fail(node, path, f"missing key 'type' (allowed: {', '.join(SIGNAL_TYPES)})")
    kind = r.choice(m["type"][1], f"{path}.type", SIGNAL_TYPES)
    allowed = SIGNAL_KEYS[kind]
    for key, (knode, _) in m.items():
        if key != "type" and key not in allowed:
            names = ", ".join(allowed) or "-"
            r.fail(knode, f"{path}.{key}", f"not a parameter of type {kind} (allowed: {names})")
    for key in SIGNAL_REQUIRED[kind]:
        if key not in m:
            r.fail(node, path, f"type {kind} needs key {key!r} (allowed: {', '.join(allowed)})")
    limits: dict[str, dict[str, float]] = {
        "freq_rad_s": {"ge": 0.0}, "std": {"ge": 0.0}, "corr_time_s": {"gt": 0.0}, "grid_s": {"gt": 0.0},
    }
    vals = {k: r.number(v, f"{path}.{k}", **limits.get(k, {})) for k, (_, v) in m.items() if k != "type"}
    return SignalConfig(type=kind, **vals)


def _disturbance(r: _Reader, item: tuple[Node, Node] | None) -> DisturbanceConfig:
    if item is None:
        return DisturbanceConfig()
    m = r.mapping(item[1], "disturbance", ("ramp_s", "force", "torque"))
    ramp_s = r.number(m["ramp_s"][1], "disturbance.ramp_s", ge=0.0) if "ramp_s" in m else 0.0
    chans = {}
    for chan in ("force", "torque"):
        axes = r.mapping(m[chan][1], f"disturbance.{chan}", ("x", "y", "z")) if chan in m else {}
        chans[chan] = tuple(
            _signal(r, axes[a][1], f"disturbance.{chan}.{a}") if a in axes else SignalConfig() for a in "xyz"
        )
    return DisturbanceConfig(force=chans["force"], torque=chans["torque"], ramp_s=ramp_s)  # type: ignore[arg-type]


SENSOR_KEYS = tuple(f.name for f in fields(SensorNoiseConfig))


def _sensors(r: _Reader, item: tuple[Node, Node] | None) -> SensorNoiseConfig:
    if item is None:
        return SensorNoiseConfig()
    m = r.mapping(item[1], "sensors", SENSOR_KEYS)
    vals: dict[str, object] = {}
    for k, (_, v) in m.items():
        if k == "vel_source":
            vals[k] = r.choice(v, "sensors.vel_source", VEL_SOURCES)
        elif k == "estimator_bandwidth_rad_s":
            vals[k] = r.number(v, f"sensors.{k}", gt=0.0)
        else:
            vals[k] = r.number(v, f"sensors.{k}", ge=0.0)
    return SensorNoiseConfig(**vals)  # type: ignore[arg-type]


def _whole_steps(r: _Reader, node: Node, path: str, physics_hz: int) -> float:
    """A delay in seconds, >= 0, <= 1 s, and a whole number of physics steps (exact in lockstep)."""
    x = r.number(node, path, ge=0.0, le=1.0)
    n = x * physics_hz
    if abs(n - round(n)) > 1e-6:
        r.fail(node, path, f"{x:g} s is not a whole number of physics steps (allowed: a multiple of "
               f"1/physics_rate_hz = {1.0 / physics_hz:g} s)")
    return x


def _initial(r: _Reader, item: tuple[Node, Node] | None, ground: GroundConfig) -> InitialState:
    keys = ("pos_m", "vel_m_s", "quat", "roll_deg", "pitch_deg", "yaw_deg", "omega_rad_s")
    m = r.mapping(item[1], "initial", keys) if item is not None else {}
    pos: Vec3 = r.vector(m["pos_m"][1], "initial.pos_m", 3) if "pos_m" in m else (0.0, 0.0, 0.0)  # type: ignore[assignment]
    vel: Vec3 = r.vector(m["vel_m_s"][1], "initial.vel_m_s", 3) if "vel_m_s" in m else (0.0, 0.0, 0.0)  # type: ignore[assignment]
    omega: Vec3 = (  # type: ignore[assignment]
        r.vector(m["omega_rad_s"][1], "initial.omega_rad_s", 3) if "omega_rad_s" in m else (0.0, 0.0, 0.0)
    )
    euler_keys = [k for k in ("roll_deg", "pitch_deg", "yaw_deg") if k in m]
    quat: Quat = (1.0, 0.0, 0.0, 0.0)
    if "quat" in m:
        qnode = m["quat"][1]
        if euler_keys:
            k = euler_keys[0]
            r.fail(m[k][0], f"initial.{k}", "give either quat or roll/pitch/yaw, not both")
        q = r.vector(qnode, "initial.quat", 4)
        n = math.sqrt(sum(a * a for a in q))
        if abs(n - 1.0) > 1e-3:
            msg = f"not a unit quaternion (norm {n:.4g}; allowed: norm 1, order [w, x, y, z])"
            r.fail(qnode, "initial.quat", msg)
        quat = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    elif euler_keys:
        ang = {k: r.number(m[k][1], f"initial.{k}", ge=-180.0, le=180.0) if k in m else 0.0
               for k in ("roll_deg", "pitch_deg", "yaw_deg")}
        if abs(ang["pitch_deg"]) > 90.0:
            msg = f"{ang['pitch_deg']:g} out of range (allowed: >= -90 and <= 90)"
            r.fail(m["pitch_deg"][1], "initial.pitch_deg", msg)
        roll, pitch, yaw = (math.radians(ang[k]) for k in ("roll_deg", "pitch_deg", "yaw_deg"))
        quat = from_euler(roll, pitch, yaw)
    if ground.enabled and pos[2] > ground.z_m:
        r.fail(m["pos_m"][1], "initial.pos_m", f"z = {pos[2]:g} m is below the ground at ground.z_m = "
               f"{ground.z_m:g} (NED: z is down; allowed: z <= ground.z_m, or ground.enabled: false)")
    return InitialState(pos_m=pos, vel_m_s=vel, quat=quat, omega_rad_s=omega)


# ---------------------------------------------------------------------------------- node reading
def _got(node: Node) -> str:
    if isinstance(node, ScalarNode):
        text = repr(node.value)
        return text if len(text) <= 60 else text[:57] + "...'"
    return "a list" if isinstance(node, SequenceNode) else "a mapping"


class _Reader:
    """Typed access to composed YAML nodes; every failure names file, line and key path."""

    def __init__(self, src: str) -> None:
        self.src = src
        self._ctor = yaml.constructor.SafeConstructor()

    def fail(self, node: Node, path: str, msg: str) -> NoReturn:
        where = f"{path}: " if path else ""
        raise InputError(f"{self.src}:{node.start_mark.line + 1}: {where}{msg}")

    def mapping(self, node: Node, path: str, allowed: Iterable[str]) -> dict[str, tuple[Node, Node]]:
        allowed = tuple(allowed)
        if isinstance(node, ScalarNode) and node.tag.endswith(":null"):
            return {}  # "ground:" with nothing under it: all defaults
        if not isinstance(node, MappingNode):
            self.fail(node, path, f"expected a mapping (keys: {', '.join(allowed)}), got {_got(node)}")
        out: dict[str, tuple[Node, Node]] = {}
        for knode, vnode in node.value:
            key = knode.value if isinstance(knode, ScalarNode) else None
            kp = f"{path}.{key}" if path else str(key)
            if key not in allowed:
                self.fail(knode, kp, f"unknown key (allowed: {', '.join(allowed)})")
            if key in out:
                self.fail(knode, kp, "duplicate key")
            out[key] = (knode, vnode)  # type: ignore[index]
        return out

    def _scalar(self, node: Node, path: str, what: str) -> object:
        if not isinstance(node, ScalarNode):
            self.fail(node, path, f"expected {what}, got {_got(node)}")
        return self._ctor.construct_object(node)

    def number(self, node: Node, path: str, *, gt: float | None = None, ge: float | None = None,
               lt: float | None = None, le: float | None = None) -> float:
        v = self._scalar(node, path, "a number")
        if isinstance(v, str) and node.style is None:  # YAML 1.1 reads 1e-5 (no dot) as a string
            try:
                v = float(v)
            except ValueError:
                pass
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(node, path, f"expected a number, got {_got(node)}")
        x = float(v)
        if not math.isfinite(x):
            self.fail(node, path, f"expected a finite number, got {_got(node)}")
        bounds = []
        ok = True
        for op, b, test in (
            (">", gt, lambda: x > gt), (">=", ge, lambda: x >= ge), ("<", lt, lambda: x < lt),
            ("<=", le, lambda: x <= le),
        ):
            if b is not None:
                bounds.append(f"{op} {b:g}")
                ok = ok and test()
        if not ok:
            self.fail(node, path, f"{x:g} out of range (allowed: {' and '.join(bounds)})")
        return x

    def integer(self, node: Node, path: str, *, ge: int | None = None, le: int | None = None) -> int:
        v = self._scalar(node, path, "an integer")
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(node, path, f"expected an integer, got {_got(node)}")
        if (ge is not None and v < ge) or (le is not None and v > le):
            parts = (f">= {ge}" if ge is not None else "", f"<= {le}" if le is not None else "")
            rng = " and ".join(s for s in parts if s)
            self.fail(node, path, f"{v} out of range (allowed: {rng})")
        return v

    def boolean(self, node: Node, path: str) -> bool:
        v = self._scalar(node, path, "true or false")
        if not isinstance(v, bool):
            self.fail(node, path, f"expected true or false, got {_got(node)}")
        return v

    def text(self, node: Node, path: str) -> str:
        v = self._scalar(node, path, "a string")
        if not isinstance(v, str):
            self.fail(node, path, f"expected a string, got {_got(node)}")
        return v

    def choice(self, node: Node, path: str, allowed: Iterable[str]) -> str:
        allowed = tuple(allowed)
        v = self._scalar(node, path, f"one of {', '.join(allowed)}")
        if v not in allowed:
            self.fail(node, path, f"unknown value {node.value!r} (allowed: {', '.join(allowed)})")
        return str(v)

    def vector(self, node: Node, path: str, n: int) -> tuple[float, ...]:
        if not isinstance(node, SequenceNode) or len(node.value) != n:
            got = f"a list of {len(node.value)}" if isinstance(node, SequenceNode) else _got(node)
            self.fail(node, path, f"expected a list of {n} numbers, got {got}")
        return tuple(self.number(item, f"{path}[{i}]") for i, item in enumerate(node.value))
