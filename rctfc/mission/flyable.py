"""Does a mission fit a scenario's flyable space? (`rctfc mission check --scenario`, `rctfc fly`.)

The reference must stay where the simulated vehicle can follow it:

- above the ground plane when the scenario has one (NED z <= ground.z_m);
- within the tilt the vehicle survives: the thrust axis the reference needs, atan(|a_h| / (g - a_d)),
  below the scenario's crash tilt;
- within the thrust the TRUE plant can give: the specific thrust the reference needs, |a - g e3| (NED),
  times the true mass, inside [4 k_fw w_min^2, 4 k_fw w_max^2] (eqs 4-5). No headroom is kept for the
  attitude loop or for disturbances, so a mission that passes can still saturate the rotors; one that fails
  cannot be followed by any controller.

Each segment is sampled only in its check windows (`Segment.check_windows`, plus the analytic
`cruise_bound` of long sines), so the cost does not grow with the mission's seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rctfc.mission.segments import Segment
from rctfc.mission.source import Problems

CHECK_DT_S = 0.01
GROUND_TOL_M = 1e-6


@dataclass(frozen=True)
class Envelope:
    """Extremes of one segment's reference, each with the segment time (s) where it occurs."""

    max_z_m: tuple[float, float]  # lowest point (NED z down)
    max_tilt_rad: tuple[float, float]
    max_thrust_m_s2: tuple[float, float]  # specific thrust |a - g e3|
    min_thrust_m_s2: tuple[float, float]


def envelope(seg: Segment, g_m_s2: float, dt_s: float = CHECK_DT_S) -> Envelope:
    zmax = tilt = fmax = (-math.inf, 0.0)
    fmin = (math.inf, 0.0)
    for t0, t1, n in seg.check_windows(dt_s):
        for k in range(n + 1):
            t = t0 + (t1 - t0) * k / n
            r = seg.sample(t)
            an, ae, ad = r.acc
            f = math.sqrt(an * an + ae * ae + (ad - g_m_s2) ** 2)
            tl = math.atan2(math.hypot(an, ae), g_m_s2 - ad)
            zmax = max(zmax, (r.pos[2], t), key=lambda p: p[0])
            tilt = max(tilt, (tl, t), key=lambda p: p[0])
            fmax = max(fmax, (f, t), key=lambda p: p[0])
            fmin = min(fmin, (f, t), key=lambda p: p[0])
    bound = getattr(seg, "cruise_bound", lambda: None)()
    if bound is not None:  # (speed, acc, horizontal acc, |down acc|, lowest z) over an unsampled cruise
        _, _, ah, ad, z = bound
        t = seg.ramp_in_s
        zmax = max(zmax, (z, t), key=lambda p: p[0])
        tilt = max(tilt, (math.atan2(ah, g_m_s2 - ad), t), key=lambda p: p[0])
        fmax = max(fmax, (math.hypot(ah, g_m_s2 + ad), t), key=lambda p: p[0])
        fmin = min(fmin, (max(0.0, g_m_s2 - ad), t), key=lambda p: p[0])
    return Envelope(zmax, tilt, fmax, fmin)


def check_flyable(mission, scenario) -> list[str]:  # noqa: ANN001 (Mission, sim.scenario.Scenario)
    """One-line problems (`file:line: segments[i] (kind): what at t=... s (allowed: ...)`), empty if the
    mission's reference stays inside the scenario's flyable space."""
    problems = Problems()
    p = scenario.true
    g = p.g_m_s2
    t_max_n = 4.0 * p.k_fw_n_s2 * p.w_max_rad_s ** 2
    t_min_n = 4.0 * p.k_fw_n_s2 * p.w_min_rad_s ** 2
    crash_tilt = math.radians(scenario.crash_tilt_deg)
    name = scenario.name
    for seg, t0 in zip(mission.segments, mission.trajectory.starts_s, strict=True):
        env = envelope(seg, g)
        where, lab = seg.where or str(mission.source), seg.label
        z, tz = env.max_z_m
        if scenario.ground.enabled and z > scenario.ground.z_m + GROUND_TOL_M:
            problems.add(where, lab, f"the reference goes {z - scenario.ground.z_m:.3g} m below the ground of "
                         f"scenario {name} (z = {z:.3g} m > ground z_m {scenario.ground.z_m:g}) at t={t0 + tz:.2f} s",
                         f"z <= {scenario.ground.z_m:g} m NED, or a scenario without ground such as paper")
        tl, tt = env.max_tilt_rad
        if tl >= crash_tilt:
            problems.add(where, lab, f"the reference needs a tilt of {math.degrees(tl):.3g} deg at t={t0 + tt:.2f} s, "
                         f"at or past scenario {name}'s crash tilt", f"< {scenario.crash_tilt_deg:g} deg")
        f, tf = env.max_thrust_m_s2
        if f * p.mass_kg > t_max_n * (1 + 1e-9):
            problems.add(where, lab, f"the reference needs {f * p.mass_kg:.3g} N of thrust at t={t0 + tf:.2f} s, "
                         f"more than scenario {name}'s true plant gives ({t_max_n:.3g} N at w_max "
                         f"{p.w_max_rad_s:g} rad/s, mass {p.mass_kg:.3g} kg)",
                         f"<= {t_max_n / p.mass_kg:.3g} m/s^2 of specific thrust: slow this segment down")
        f, tf = env.min_thrust_m_s2
        if f * p.mass_kg < t_min_n * (1 - 1e-9):
            problems.add(where, lab, f"the reference needs only {f * p.mass_kg:.3g} N of thrust at t={t0 + tf:.2f} s, "
                         f"less than scenario {name}'s rotors give at w_min ({t_min_n:.3g} N)",
                         f">= {t_min_n / p.mass_kg:.3g} m/s^2 of specific thrust: descend more gently")
    return problems.items
