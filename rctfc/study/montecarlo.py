"""The scalar Monte Carlo draws (the reference the batched sweep's tests fly): one random plant per run.

The study itself is the sweep `sweeps/paper_mc.yaml` (`rctfc sweep`, rctfc/sweep); this module keeps
the scalar draw and scenario transform that tests use as independent reference plants.


Run i draws each of m, Jx, Jy, Jz, l_rc, k_fm, k_fw (sim.scenario.UNCERTAIN_PARAMS) as nominal times
U(FACTOR_LO, FACTOR_HI) and a phase U(0, 2 pi) for each of the six sinusoidal disturbance axes (eq 1's
d_f, d_tau, amplitudes as in the paper), ramped in over RAMP_S so that no disturbance starts as a step
(docs/DESIGN.md#the-paper-scenario; onset="ramp", the default), or switched on at t = 0 as steps (onset="step":
a random-phase sine then starts at its full value). The draw depends only on (seed, i), so results repeat, and every
controller flies the same plant in run i (a paired comparison).
"""

from __future__ import annotations

import math
import random
from dataclasses import replace
from typing import Any

FACTOR_LO, FACTOR_HI = 0.6, 1.4
RAMP_S = 2.0  # disturbance ramp-in (s), septic C3 blend (sim/disturbance.py)
ONSETS = ("ramp", "step")  # disturbance onset: ramped in over RAMP_S, or a step at t = 0
DEFAULT_CONTROLLERS = ("rct", "rct_off", "pid", "se3")


def draw(run: int, seed: int) -> dict[str, Any]:
    """The random plant of run `run`: factors per UNCERTAIN_PARAMS, disturbance phases (rad), a plant seed."""
    from sim.scenario import UNCERTAIN_PARAMS

    rng = random.Random(f"rctfc-montecarlo:{seed}:{run}")
    factors = {p: rng.uniform(FACTOR_LO, FACTOR_HI) for p in UNCERTAIN_PARAMS}
    phases = {f"{kind}_{a}": rng.uniform(0.0, 2.0 * math.pi) for kind in ("force", "torque") for a in "xyz"}
    return {"run": run, "factors": factors, "phases_rad": phases, "plant_seed": rng.randrange(2**31)}


def perturbed_scenario(base: Any, d: dict[str, Any], onset: str = "ramp") -> Any:
    """base with the true plant scaled by d's factors and its sine disturbances phase-shifted, ramped in
    (onset "ramp": over at least RAMP_S) or as the base scenario has them ("step": the base's ramp_s, 0 for
    the paper scenario, so a phase-shifted sine starts as a step)."""
    dist = base.disturbance

    def shift(kind: str, axes: tuple) -> tuple:
        return tuple(
            replace(s, phase_rad=s.phase_rad + d["phases_rad"][f"{kind}_{a}"]) if s.type == "sine" else s
            for s, a in zip(axes, "xyz", strict=True)
        )

    new_dist = replace(dist, force=shift("force", dist.force), torque=shift("torque", dist.torque),
                       ramp_s=max(dist.ramp_s, RAMP_S) if onset == "ramp" else dist.ramp_s)
    return replace(base.with_uncertainty(**d["factors"]), disturbance=new_dist)
