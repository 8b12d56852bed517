"""Internal model of a sine at a stated frequency on the x/y position error (RCTConfig.xy_internal_model_rad_s).

Why: on a plant with little roll/pitch room and noisy sensors, the saturation backoff lowers the attitude and x/y
bandwidths, and the x/y RCT then rejects a 1 rad/s disturbance only through a slow attitude loop: it leaves
(1 - T_att Phi) Delta (docs/rct_controller.md, rounds 12 and 13). A resonator at the disturbance's frequency has
infinite loop gain there and almost none elsewhere, so it removes that residual without passing sensor noise.

Per axis i (x, y), with e_i the position error (m), w the frequency (rad/s), K the gain (1/s^3: x1 is in m s) and
phi the phase:
    x1' = w x2 + e,   x2' = -w x1,   r = K (cos(phi) x1 - sin(phi) x2)                                   (M1)
so that R(s) = r / e = K (s cos(phi) + w sin(phi)) / (s^2 + w^2). Discretised per period T as
    x <- Rot(w T) x + T (e, 0)   (the free oscillation exact, the input added once per period)             (M2)
and subtracted from the desired error acceleration: w_des,i -= r_i (PositionControl, eq 26's w_des)       (M3)
r is read before the update with this cycle's e (strictly proper). phi sets where the closed-loop resonant
poles go: for a small K they move by -K e^(-j phi) G / 2 with G the loop's error response at w, so phi should
be near arg G (about -135 deg for the cascade at the backoff's gains, measured). At DC R adds K sin(phi) / w to
the x/y k_p (negative for phi in (-180, 0) deg): the stiffness k_p + K sin(phi) / w must stay positive, and
fits() asks for half of k_p at the gains the start flies (tuning R9, RCTController's check). Held on the ground
(RCTController's hold) r = 0 and nothing is integrated; the release starts it from zero.
"""

from __future__ import annotations

import math

MAX_W_T = 0.05  # w T at most: w well inside the control rate's band (at 1 kHz, 50 rad/s)


def fits(w_rad_s: float, gain: float, phase_rad: float, k_p: float, rate_hz: float) -> str | None:
    """None if a model at w keeps the x/y DC stiffness k_p + K sin(phi) / w at least k_p / 2 (k_p: the
    position-error gain at the least scale checked) and w T <= MAX_W_T; else what is wrong, in words."""
    if w_rad_s / rate_hz > MAX_W_T:
        return f"{w_rad_s:g} rad/s is too fast for {rate_hz:g} Hz (at most {MAX_W_T * rate_hz:g} rad/s)"
    dc = gain * math.sin(phase_rad) / w_rad_s
    if k_p + dc < 0.5 * k_p:
        return (f"at {w_rad_s:g} rad/s its DC gain {dc:.3g} 1/s^2 takes more than half of the x/y position gain "
                f"{k_p:.3g} 1/s^2 (allowed: K |sin phi| / w <= k_p / 2; a lower gain or a higher frequency)")
    return None


class SineInternalModel:
    """update(e_x, e_y) -> (r_x, r_y) (m/s^2, M1-M2) once per control period; w_rad_s = 0 is off (r = 0)."""

    def __init__(self, rate_hz: float) -> None:
        self._dt = 1.0 / float(rate_hz)
        self.set_model(0.0, 0.0, 0.0)
        self.held = False  # on the ground (set_held): r = 0 and nothing integrated
        self.reset()

    def set_held(self, held: bool) -> None:
        """RCTController's ground hold: held, r = 0 and nothing integrated; the release starts from zero."""
        if self.held and not held:
            self.reset()
        self.held = held

    def set_model(self, w_rad_s: float, gain: float, phase_rad: float) -> None:
        """Frequency w (rad/s, 0 = off), gain K (1/s^3) and phase phi (rad) of (M1)."""
        self.w_rad_s = float(w_rad_s)
        self.enabled = self.w_rad_s > 0.0 and gain > 0.0
        wt = self.w_rad_s * self._dt
        self._c, self._s = math.cos(wt), math.sin(wt)
        self._k_cos, self._k_sin = gain * math.cos(phase_rad), gain * math.sin(phase_rad)

    def reset(self) -> None:
        self._x = (0.0, 0.0, 0.0, 0.0)  # x1, x2 of the x axis, then of the y axis
        self.r = (0.0, 0.0)

    def update(self, e_x: float, e_y: float) -> tuple[float, float]:
        if self.held:
            self.r = (0.0, 0.0)
            return self.r
        x1, x2, y1, y2 = self._x
        kc, ks, c, s, dt = self._k_cos, self._k_sin, self._c, self._s, self._dt
        self.r = (kc * x1 - ks * x2, kc * y1 - ks * y2)  # (M1)
        self._x = (c * x1 + s * x2 + dt * e_x, c * x2 - s * x1,  # (M2)
                   c * y1 + s * y2 + dt * e_y, c * y2 - s * y1)
        return self.r
