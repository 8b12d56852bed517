"""Sweep specification files (YAML, `version: 1`): what varies, how many runs, which metrics bound a failure.

Every key is checked; a problem is one line `file:line: key.path: what is wrong (allowed: ...)` and
`rctfc sweep` / `rctfc sweep check` exit 2 before anything runs. A varied quantity is written as

    1.4                  fixed
    [0.8, 1.0, 1.2]      grid: every value is a cell of the sweep (product over all grids)
    {uniform_pct: 40}    random per run: factor U(1 - 0.4, 1 + 0.4)
    {normal_pct: 10}     random per run: factor N(1, 0.1), drawn again below 0.05
    {uniform: [a, b]}    random per run: U(a, b) (absolute)

Keys (see sweeps/*.yaml for examples):
    version: 1, name, description
    scenario: name or path (sim/scenarios), the base of every run
    mission: path, or a list of paths (grid); relative paths are from the spec file, then the repo
    duration_s, metrics_from_s (default: the mission's metrics_from_s), n (runs per cell), seed
    chunk: runs per task (default 500), float32_state (default true: the state as MAVLink carries it)
    controllers: list of {label, controller: rct|pid|se3, options: {...}}; for rct, `g_tau: recommended` is
        the options' own g_tau with each axis the stability check flags at the cell's rate replaced by
        the g it recommends (the rate study's "recommended g_tau")
    control_rate_hz: a number or a grid
    vary.vehicle.<param>: factor on the nominal value (true/nominal), for mass_kg, jx_kg_m2, jy_kg_m2,
        jz_kg_m2, arm_length_m, k_fm_m, k_fw_n_s2; replaces the scenario's uncertainty for that parameter
    vary.motor.tau_s, vary.motor.slew_rad_s2: absolute values
    vary.disturbance.phase: fixed | random (U(0, 2 pi) added to every sine axis, independently)
    vary.disturbance.amplitude: factor on every axis's amplitude (sine amplitude and offset, constant
        value, gust mean and std), one draw per run
    vary.disturbance.onset: ramp | step, or a grid [ramp, step]; ramp_s: the ramp time (default 2 s)
    vary.sensors.noise_scale: factor on every standard deviation of the scenario's sensor model
    vary.transport.sensor_delay_s, actuator_delay_s: fixed or grid (whole physics steps)
    failure.max_rms_m (default 1.0: RMS position error norm), failure.max_error_m (default none)
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from rctfc.errors import InputError
from sim.scenario import UNCERTAIN_PARAMS, _Reader

ROOT = Path(__file__).resolve().parents[2]
TOP_KEYS = (
    "version", "name", "description", "scenario", "mission", "duration_s", "metrics_from_s", "n", "seed",
    "chunk", "float32_state", "controllers", "control_rate_hz", "vary", "failure",
)
VARY_KEYS = ("vehicle", "motor", "disturbance", "sensors", "transport")
CONTROLLER_KEYS = ("label", "controller", "options")
ONSETS = ("ramp", "step")
DIST_FORMS = "a number, a list (grid), {uniform_pct: x}, {normal_pct: x} or {uniform: [a, b]}"


@dataclass(frozen=True)
class Var:
    """One varied quantity: kind fixed | grid | uniform_pct | normal_pct | uniform, and its numbers."""

    path: str
    kind: str
    values: tuple[Any, ...] = ()

    @property
    def random(self) -> bool:
        return self.kind in ("uniform_pct", "normal_pct", "uniform")


@dataclass(frozen=True)
class ControllerEntry:
    label: str
    controller: str
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep. `vars` maps a path (e.g. 'vehicle.mass_kg', 'disturbance.onset') to its Var."""

    name: str
    source: str
    text_sha256: str
    scenario: str
    missions: tuple[str, ...]
    duration_s: float
    metrics_from_s: float | None
    n: int
    seed: int
    chunk: int
    float32_state: bool
    controllers: tuple[ControllerEntry, ...]
    rates_hz: tuple[int, ...]
    vars: dict[str, Var]
    max_rms_m: float
    max_error_m: float | None
    description: str = ""
    ramp_s: float = 2.0
    phase_random: bool = False
    base_dir: str = ""  # the folder relative paths of the spec are read from

    def with_overrides(self, n: int | None = None, duration_s: float | None = None, seed: int | None = None,
                       chunk: int | None = None) -> SweepSpec:
        from dataclasses import replace

        kw: dict[str, Any] = {}
        if n is not None:
            if n < 1:
                raise InputError(f"--n: {n} out of range (allowed: >= 1)")
            kw["n"] = n
        if duration_s is not None:
            if not (math.isfinite(duration_s) and duration_s > 0.0):
                raise InputError(f"--duration: {duration_s!r} out of range (allowed: > 0 s)")
            kw["duration_s"] = duration_s
        if seed is not None:
            if seed < 0:
                raise InputError(f"--seed: {seed} out of range (allowed: >= 0)")
            kw["seed"] = seed
        if chunk is not None:
            if chunk < 1:
                raise InputError(f"--chunk: {chunk} out of range (allowed: >= 1)")
            kw["chunk"] = chunk
        return replace(self, **kw)

    @property
    def grid_vars(self) -> list[Var]:
        return [v for v in self.vars.values() if v.kind == "grid"]

    @property
    def random_vars(self) -> list[Var]:
        return [v for v in self.vars.values() if v.random]


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    p = Path(path)
    src = os.path.relpath(p) if p.is_absolute() else str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{src}: cannot read sweep spec: {e}") from e
    return parse_spec(text, src, p.resolve().parent)


def _resolve(base: Path, value: str) -> str:
    """A spec-relative path, else repo-relative; scenario names (no separator) pass through."""
    for cand in (base / value, ROOT / value):
        if cand.is_file():
            return str(cand)
    return value


def parse_spec(text: str, src: str = "<sweep>", base: Path | None = None) -> SweepSpec:
    base = base or Path.cwd()
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else 1
        raise InputError(f"{src}:{line}: YAML syntax error: {e.problem}") from e
    if root is None:
        raise InputError(f"{src}:1: empty sweep spec (expected a mapping of: {', '.join(TOP_KEYS)})")
    r = _Reader(src)
    top = r.mapping(root, "", TOP_KEYS)
    for key in ("version", "scenario", "mission", "controllers"):
        if key not in top:
            r.fail(root, key, "missing (required keys: version, scenario, mission, controllers)")
    if r.integer(top["version"][1], "version") != 1:
        r.fail(top["version"][1], "version", "unsupported (allowed: 1)")
    name = r.text(top["name"][1], "name") if "name" in top else Path(src).stem
    description = r.text(top["description"][1], "description") if "description" in top else ""
    scenario = _resolve(base, r.text(top["scenario"][1], "scenario"))
    try:
        from sim.scenario import load_scenario

        sc = load_scenario(scenario)
    except InputError as e:
        r.fail(top["scenario"][1], "scenario", str(e))
    missions = _missions(r, top["mission"][1], base)
    duration = r.number(top["duration_s"][1], "duration_s", gt=0.0, le=3600.0) if "duration_s" in top else 30.0
    t_from = r.number(top["metrics_from_s"][1], "metrics_from_s", ge=0.0) if "metrics_from_s" in top else None
    n = r.integer(top["n"][1], "n", ge=1, le=10_000_000) if "n" in top else 100
    seed = r.integer(top["seed"][1], "seed", ge=0) if "seed" in top else 0
    chunk = r.integer(top["chunk"][1], "chunk", ge=1, le=1_000_000) if "chunk" in top else 500
    f32 = r.boolean(top["float32_state"][1], "float32_state") if "float32_state" in top else True
    controllers = _controllers(r, top["controllers"][1], sc)
    rates: tuple[int, ...] = (sc.control_rate_hz,)
    if "control_rate_hz" in top:
        rates = _rates(r, top["control_rate_hz"][1], sc.physics_rate_hz)
    vars_, ramp_s, phase_random = _vary(r, top.get("vary"), sc)
    max_rms, max_err = 1.0, None
    if "failure" in top:
        f = r.mapping(top["failure"][1], "failure", ("max_rms_m", "max_error_m"))
        if "max_rms_m" in f:
            max_rms = r.number(f["max_rms_m"][1], "failure.max_rms_m", gt=0.0)
        if "max_error_m" in f:
            max_err = r.number(f["max_error_m"][1], "failure.max_error_m", gt=0.0)
    return SweepSpec(
        name=name, source=src, text_sha256=hashlib.sha256(text.encode()).hexdigest(), scenario=scenario,
        missions=missions, duration_s=duration, metrics_from_s=t_from, n=n, seed=seed, chunk=chunk,
        float32_state=f32, controllers=controllers, rates_hz=rates, vars=vars_, max_rms_m=max_rms,
        max_error_m=max_err, description=description, ramp_s=ramp_s, phase_random=phase_random,
        base_dir=str(base),
    )


def _missions(r: _Reader, node: Node, base: Path) -> tuple[str, ...]:
    from rctfc.mission import load_mission

    items = node.value if isinstance(node, SequenceNode) else [node]
    out = []
    for i, item in enumerate(items):
        path = "mission" if not isinstance(node, SequenceNode) else f"mission[{i}]"
        m = _resolve(base, r.text(item, path))
        try:
            load_mission(m)
        except InputError as e:
            r.fail(item, path, f"not a flyable mission: {e}")
        out.append(m)
    if not out:
        r.fail(node, "mission", "empty list (allowed: a mission path or a list of them)")
    return tuple(out)


def _controllers(r: _Reader, node: Node, sc: Any) -> tuple[ControllerEntry, ...]:
    from rctfc.batch import BATCH_CONTROLLERS, make_batch_controller

    if not isinstance(node, SequenceNode) or not node.value:
        r.fail(node, "controllers", "expected a list of {label, controller, options}")
    out: list[ControllerEntry] = []
    for i, item in enumerate(node.value):
        path = f"controllers[{i}]"
        m = r.mapping(item, path, CONTROLLER_KEYS)
        if "controller" not in m:
            r.fail(item, path, f"missing key 'controller' (allowed: {', '.join(BATCH_CONTROLLERS)})")
        name = r.choice(m["controller"][1], f"{path}.controller", BATCH_CONTROLLERS)
        label = r.text(m["label"][1], f"{path}.label") if "label" in m else name
        if any(e.label == label for e in out):
            r.fail(m.get("label", m["controller"])[1], f"{path}.label", f"duplicate label {label!r}")
        options: dict[str, Any] = {}
        if "options" in m:
            onode = m["options"][1]
            if not isinstance(onode, MappingNode):
                r.fail(onode, f"{path}.options", "expected a mapping of controller options")
            options = yaml.safe_load(yaml.serialize(onode)) or {}
        check = dict(options)
        if name == "rct":  # as the runs build it: told the base scenario's data sheets (runs.run_chunk)
            from rctfc.control.tuning import stated_options

            check = {**stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s), **check}
        if name == "rct" and check.get("g_tau") == "recommended":  # resolved per rate (runs.controller_options)
            del check["g_tau"]
            check["on_unstable"] = "warn"
        try:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                make_batch_controller(name, sc.nominal, sc.control_rate_hz, 1, **check)
        except InputError as e:
            r.fail(m.get("options", m["controller"])[1], f"{path}.options", str(e))
        out.append(ControllerEntry(label, name, options))
    return tuple(out)


def _rates(r: _Reader, node: Node, physics_hz: int) -> tuple[int, ...]:
    items = node.value if isinstance(node, SequenceNode) else [node]
    out = []
    for i, item in enumerate(items):
        path = "control_rate_hz" if not isinstance(node, SequenceNode) else f"control_rate_hz[{i}]"
        v = r.integer(item, path, ge=1, le=physics_hz)
        if physics_hz % v:
            r.fail(item, path, f"{v} Hz does not divide the scenario's physics_rate_hz = {physics_hz} "
                   "(allowed: a divisor of it)")
        out.append(v)
    return tuple(out)


def _var(r: _Reader, node: Node, path: str, *, factor: bool, grid_ok: bool = True, random_ok: bool = True,
         ge: float | None = 0.0) -> Var:
    if isinstance(node, ScalarNode):
        return Var(path, "fixed", (r.number(node, path, ge=ge),))
    if isinstance(node, SequenceNode):
        if not grid_ok:
            r.fail(node, path, "a grid is not allowed here (allowed: a number)")
        if not node.value:
            r.fail(node, path, "empty grid (allowed: a list of numbers)")
        return Var(path, "grid", tuple(r.number(x, f"{path}[{i}]", ge=ge) for i, x in enumerate(node.value)))
    keys = ("uniform_pct", "normal_pct", "uniform") if factor else ("uniform",)
    m = r.mapping(node, path, keys)
    if len(m) != 1:
        r.fail(node, path, f"expected exactly one of {', '.join(keys)} (allowed: {DIST_FORMS})")
    if not random_ok:
        r.fail(node, path, "cannot be random: a batch shares it (allowed: a number or a grid)")
    (kind, (_, vnode)), = m.items()
    if kind == "uniform_pct":
        return Var(path, kind, (r.number(vnode, f"{path}.{kind}", ge=0.0, lt=100.0),))
    if kind == "normal_pct":
        return Var(path, kind, (r.number(vnode, f"{path}.{kind}", ge=0.0, le=100.0),))
    lo, hi = r.vector(vnode, f"{path}.uniform", 2)
    if not (ge is None or lo >= ge) or not lo <= hi:
        r.fail(vnode, f"{path}.uniform", f"[{lo:g}, {hi:g}] invalid (allowed: {ge:g} <= a <= b)")
    return Var(path, kind, (lo, hi))


def _vary(r: _Reader, item: tuple[Node, Node] | None, sc: Any) -> tuple[dict[str, Var], float, bool]:
    out: dict[str, Var] = {}
    ramp_s, phase_random = 2.0, False
    if item is None:
        return out, ramp_s, phase_random
    m = r.mapping(item[1], "vary", VARY_KEYS)
    if "vehicle" in m:
        for k, (_, v) in r.mapping(m["vehicle"][1], "vary.vehicle", UNCERTAIN_PARAMS).items():
            var = _var(r, v, f"vehicle.{k}", factor=True, ge=0.0)
            if var.kind in ("fixed", "grid") and not all(x > 0.0 for x in var.values):
                r.fail(v, f"vary.vehicle.{k}", "factors must be > 0")
            out[var.path] = var
    if "motor" in m:
        for k, (_, v) in r.mapping(m["motor"][1], "vary.motor", ("tau_s", "slew_rad_s2")).items():
            out[f"motor.{k}"] = _var(r, v, f"motor.{k}", factor=False, ge=0.0)
    if "disturbance" in m:
        d = r.mapping(m["disturbance"][1], "vary.disturbance", ("phase", "amplitude", "onset", "ramp_s"))
        if "phase" in d:
            phase_random = r.choice(d["phase"][1], "vary.disturbance.phase", ("fixed", "random")) == "random"
        if "amplitude" in d:
            out["disturbance.amplitude"] = _var(r, d["amplitude"][1], "disturbance.amplitude", factor=True)
        if "onset" in d:
            onode = d["onset"][1]
            items = onode.value if isinstance(onode, SequenceNode) else [onode]
            vals = tuple(r.choice(x, "vary.disturbance.onset", ONSETS) for x in items)
            out["disturbance.onset"] = Var("disturbance.onset", "grid" if len(vals) > 1 else "fixed", vals)
        if "ramp_s" in d:
            ramp_s = r.number(d["ramp_s"][1], "vary.disturbance.ramp_s", ge=0.0)
    if "sensors" in m:
        s = r.mapping(m["sensors"][1], "vary.sensors", ("noise_scale",))
        if "noise_scale" in s:
            out["sensors.noise_scale"] = _var(r, s["noise_scale"][1], "sensors.noise_scale", factor=True)
    if "transport" in m:
        t = r.mapping(m["transport"][1], "vary.transport", ("sensor_delay_s", "actuator_delay_s"))
        for k, (_, v) in t.items():
            var = _var(r, v, f"transport.{k}", factor=False, random_ok=False)
            for x in var.values:
                steps = x * sc.physics_rate_hz
                if abs(steps - round(steps)) > 1e-6:
                    r.fail(v, f"vary.transport.{k}", f"{x:g} s is not a whole number of physics steps "
                           f"(allowed: multiples of 1/{sc.physics_rate_hz} s)")
            out[var.path] = var
    return out, ramp_s, phase_random
