"""Batched closed loop: N vehicles as numpy arrays (plant eqs 1-5, disturbances, controllers).

    plant = plant_from_scenarios(scenarios, seeds, duration_s)
    ctrl = make_batch_controller("rct", nominal, rate_hz, n, **options)
    result = run_batch(plant, ctrl, trajectory, duration_s, control_rate_hz=..., physics_rate_hz=...)

The scalar modules (sim.plant, rctfc.control) are the readable reference; every batched stage mirrors
one of them and tests/test_batch_equivalence.py pins each vehicle's trajectory to its scalar flight.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rctfc.batch.disturbance import BatchDisturbance
from rctfc.batch.loop import BatchResult, run_batch
from rctfc.batch.plant import CRASH_REASONS, BatchParams, BatchPlant
from rctfc.batch.rig import BatchRig

__all__ = [
    "CRASH_REASONS", "BatchParams", "BatchPlant", "BatchResult", "make_batch_controller", "plant_from_scenarios",
    "rig_from_scenarios", "run_batch",
]

BATCH_CONTROLLERS = ("rct", "pid", "se3")


def plant_from_scenarios(scenarios: list, seeds: list[int], duration_s: float) -> BatchPlant:
    """One batched plant from N scenarios (sim.scenario.Scenario) that share ground, crash tilt and the
    initial state; each vehicle's true parameters, motor lag and slew and disturbance (seeded) are its
    own. Free-air starts have the rotors at hover, as Scenario.make_plant."""
    first = scenarios[0]
    for sc in scenarios[1:]:
        for key in ("ground", "initial", "crash_tilt_deg"):
            if getattr(sc, key) != getattr(first, key):
                raise ValueError(f"batch: scenarios differ in {key}, which a batch shares")
    dist = None
    if not all(sc.disturbance.is_zero for sc in scenarios):
        dist = BatchDisturbance.from_configs([sc.disturbance for sc in scenarios], seeds, duration_s)
    return BatchPlant(
        BatchParams.from_vehicles([sc.true for sc in scenarios]),
        motor_tau_s=np.array([sc.motor_tau_s for sc in scenarios]),
        motor_slew_rad_s2=np.array([getattr(sc, "motor_slew_rad_s2", 0.0) for sc in scenarios]),
        disturbance=dist, ground=first.ground, initial=first.initial,
        crash_tilt_rad=math.radians(first.crash_tilt_deg), hover_start=True,
    )


def rig_from_scenarios(scenarios: list, seeds: list[int], duration_s: float, control_rate_hz: int) -> BatchRig:
    """plant_from_scenarios behind the scenarios' transport delays (shared by the batch) and sensor models
    (one scalar sim.sensors.SensorModel per vehicle, seeded as Scenario.make_sensors), as sim.rig.Rig."""
    from sim.rig import delay_steps

    plant = plant_from_scenarios(scenarios, seeds, duration_s)
    first = scenarios[0]
    phys = first.physics_rate_hz
    act = {delay_steps(sc.actuator_delay_s, phys) for sc in scenarios}
    sense = {delay_steps(sc.sensor_delay_s + sc.sensors.latency_s, phys) for sc in scenarios}
    if len(act) > 1 or len(sense) > 1:
        raise ValueError("batch: scenarios differ in transport delay, which a batch shares")
    sensors = None
    if not all(sc.sensors.is_zero for sc in scenarios):
        sensors = [sc.make_sensors(seed, control_rate_hz) for sc, seed in zip(scenarios, seeds, strict=True)]
    return BatchRig(plant, actuator_delay_steps=act.pop(), sensor_delay_steps=sense.pop(), sensors=sensors)


def make_batch_controller(name: str, nominal: Any, rate_hz: float, n: int, **options: Any) -> Any:
    """The batched twin of rctfc.control.make_controller(name, nominal, rate_hz, **options) for n vehicles."""
    from rctfc.control import make_controller
    from rctfc.errors import InputError

    scalar = make_controller(name, nominal, rate_hz, **options)
    if name == "rct" and scalar.gain_id.enabled:  # one LQG design per vehicle in flight
        from rctfc.batch.per_vehicle import PerVehicleRCT

        return PerVehicleRCT([scalar] + [make_controller(name, nominal, rate_hz, **options) for _ in range(n - 1)])
    if name == "rct":
        from rctfc.batch.rct import BatchRCT

        return BatchRCT(scalar, n)  # type: ignore[arg-type]
    if name == "pid":
        from rctfc.batch.baselines import BatchPID

        return BatchPID(scalar, n)
    if name == "se3":
        from rctfc.batch.baselines import BatchSE3

        return BatchSE3(scalar, n)
    raise InputError(f"controller {name!r} has no batched form (allowed: {', '.join(BATCH_CONTROLLERS)})")
