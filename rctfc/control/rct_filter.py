"""Robust compensator (RCT) of one channel: v = -Phi(p) Delta, Phi(p) = g^2 / (p + g)^2 (eqs 15, 27, 31).

Every channel of the paper has the form  e'' = w + Delta  (eqs 12, 25, 28), where w is the acceleration
the nominal model predicts for the input actually applied (e.g. -a_f3^N (1-2q1^2-2q2^2) u1 + g in the
vertical channel) and Delta lumps everything else. Delta is not measured, but it is what remains of the
measured error acceleration: Delta = e'' - w. Hence

    v = -Phi (e'' - w) = Phi w - p Phi e'          (form "rate": from the measured error rate e')
    v = -Phi (e'' - w) = Phi w - p^2 Phi e         (form "error": from the error e alone)

Both are proper, need no differentiation, and reduce to eq (16) when the applied input is the one the
law (13) requested: then w = -k_d e' - k_p e + v and v = -g^2 (p^2 + k_d p + k_p) / (p^2 + 2 g p) e.
Feeding the applied (clipped) input instead of the requested one keeps the filter's integrator from
winding up in saturation: a clipped input is seen as what it is, not as a disturbance.

Realisation: two copies of the chain g/(p+g) -> g/(p+g), one driven by w and one by e' (or e):
    Phi w = W2,   p Phi e' = g (R1 - R2),   p^2 Phi e = g^2 (e - 2 R1 + R2).
Discretised exactly under a zero-order hold at the control period T (a = exp(-g T)):
    X1+ = a X1 + (1 - a) x,   X2+ = g T a X1 + a X2 + (1 - a - g T a) x.
Form "rate" has no direct feedthrough (v_k depends on inputs up to k-1); form "error" feeds e_k through
with gain -g^2 (like eq 16, whose high-frequency gain is g^2). Form "rate" is the default: it amplifies
sensor noise g times less, and in the full loop form "error" (which also absorbs the motion of q^r)
falls into a limit cycle after small perturbations (a 10 cm step, a 1 deg initial tilt). Optional
first-order hold on the measurement chain (hold="foh"): the measurement is interpolated linearly between
samples, which is exact for e' of a double integrator under ZOH. Discrete-time limits: stability.py.

Option phi="type2" (issue 12, round 11; RCTConfig.xy_phi): Phi = (3 g^2 p + g^3) / (p + g)^3 = 3 L^2 - 2 L^3,
L = g / (p + g), relative degree 2 as the paper's. Its DC gain is 1 and 1 - Phi = p^2 (p + 3 g) / (p + g)^3, a
double zero at 0: a disturbance at w leaves about 3 (w / g)^2 of itself where the paper's Phi leaves about
2 w / g (at g = 5.4 rad/s and w = 1 rad/s: 9.7 % against 36 %), and a ramp is rejected. The price is noise:
|Phi| peaks at 1.30 (at 0.58 g), and white e' noise reaches v with 7.0x the variance of the paper's Phi at
the same g (p Phi's high-frequency gain 3 g^2 / w against g^2 / w). With a third stage on each chain (X3 =
L X2) and pL = g (1 - L):
    Phi w = 3 W2 - 2 W3,   p Phi e' = g (3 R1 - 5 R2 + 2 R3),   p^2 Phi e = g^2 (3 e - 8 R1 + 7 R2 - 2 R3),
    X3+ = (g T)^2 / 2 a X1 + g T a X2 + a X3 + (1 - a (1 + g T + (g T)^2 / 2)) x     (ZOH; no FOH form).
"""

from __future__ import annotations

import math
from collections import deque

FORMS = ("rate", "error")
HOLDS = ("zoh", "foh")
PHIS = ("paper", "type2")


class RCTFilter:
    """One channel's compensator. Per cycle: v = update(e, e_rate), then set_applied(w) once the
    applied input is known. Units: e in the channel's unit (m or rad), e_rate per second, w per s^2."""

    def __init__(
        self, g_rad_s: float, rate_hz: float, form: str = "rate", enabled: bool = True, hold: str = "zoh",
        phi: str = "paper",
    ) -> None:
        if form not in FORMS:
            raise ValueError(f"RCT filter form {form!r} unknown (allowed: {', '.join(FORMS)})")
        if hold not in HOLDS:
            raise ValueError(f"RCT filter hold {hold!r} unknown (allowed: {', '.join(HOLDS)})")
        if phi not in PHIS:
            raise ValueError(f"RCT filter phi {phi!r} unknown (allowed: {', '.join(PHIS)})")
        if phi == "type2" and hold == "foh":
            raise ValueError("RCT filter phi 'type2' has a zero-order hold only (allowed with it: hold 'zoh')")
        self._foh = hold == "foh"
        self.type2 = phi == "type2"
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz must be a finite number > 0, got {rate_hz!r}")
        self._dt = 1.0 / rate_hz
        self._rate_form = form == "rate"
        self._enabled = bool(enabled)
        self.set_bandwidth(g_rad_s)
        self.set_input_model()
        self.reset()

    # ------------------------------------------------------------------------------------ setters
    def set_bandwidth(self, g_rad_s: float) -> None:
        """Filter parameter g (rad/s) of Phi (g^2 / (p + g)^2, or type 2's); recomputes the ZOH coefficients."""
        if not (math.isfinite(g_rad_s) and g_rad_s > 0.0):
            raise ValueError(f"RCT bandwidth g must be a finite number > 0 rad/s, got {g_rad_s!r}")
        self.g = float(g_rad_s)
        gt = self.g * self._dt
        a = math.exp(-gt)
        self._a = a
        self._b1 = 1.0 - a  # input to X1
        self._c21 = gt * a  # X1 to X2
        self._b2 = 1.0 - a - gt * a  # input to X2
        self._c31 = 0.5 * gt * gt * a  # X1 to X3 (type2; X2 to X3 is c21)
        self._b3 = 1.0 - a * (1.0 + gt + 0.5 * gt * gt)  # input to X3 (type2)
        # measurement chain: ZOH, or first-order hold (input linear between samples), x+ = .. + m1 x_k + n1 x_k+1
        if self._foh:
            # int_0^T exp(A s) B (1 - s/T) ds  and  int_0^T exp(A s) B s/T ds  for the chain
            i1 = (1.0 - a * (1.0 + gt)) / gt  # (1/T) int g s exp(-g s) ds
            i2 = (2.0 - a * (2.0 + 2.0 * gt + gt * gt)) / gt  # (1/T) int g^2 s^2 exp(-g s) ds
            self._n1, self._n2 = self._b1 - i1, self._b2 - i2  # weights of the new sample
            self._m1, self._m2 = i1, i2  # weights of the previous sample
        else:
            self._m1, self._m2, self._n1, self._n2 = self._b1, self._b2, 0.0, 0.0

    def set_input_model(self, delay_steps: int = 0, lags_s: tuple[float, ...] = ()) -> None:
        """What happens to the applied input before it shows in the measured e'': `delay_steps` periods of
        transport delay (actuator + sensor) and first-order lags (s; motor lag, the rate-error low-pass),
        each discretised exactly for a held input. w passes through the same before the filter chain, so
        Delta = e'' - w is estimated like with like (a disturbance observer with the nominal actuator and
        sensing model). Default: none (the paper's model). Resets the filter."""
        if delay_steps < 0 or any(not (math.isfinite(t) and t >= 0.0) for t in lags_s):
            raise ValueError(f"input model needs delay_steps >= 0 and lags >= 0 s, got {delay_steps}, {lags_s}")
        self.delay_steps = int(delay_steps)
        self.lags_s = tuple(float(t) for t in lags_s if t > 0.0)
        self._lag_a = tuple(math.exp(-self._dt / t) for t in self.lags_s)
        self.reset()

    def set_enabled(self, enabled: bool) -> None:
        """RCT on/off (off: v = 0, the paper's comparison). Switching on starts from a fresh state."""
        if enabled and not self._enabled:
            self.reset()
        self._enabled = bool(enabled)

    @property
    def enabled(self) -> bool:
        return self._enabled

    def reset(self) -> None:
        self._w1 = self._w2 = self._w3 = 0.0  # chain on the applied model acceleration w (W3: type2)
        self._r1 = self._r2 = self._r3 = 0.0  # chain on e' (form rate) or e (form error)
        self._x = 0.0  # last measurement fed to the second chain
        self._w = 0.0  # last applied model acceleration
        self._delay: deque[float] | None = None  # input model: transport delay line, then lags
        self._lag_y: list[float] = []
        self._primed = False
        self.v = 0.0  # last output

    @property
    def applied_w(self) -> float:
        """The applied model acceleration given by set_applied (last period)."""
        return self._w

    def set_applied(self, w: float) -> None:
        """Nominal-model error acceleration for the input applied this cycle (held over the period)."""
        self._w = w

    # ------------------------------------------------------------------------------------- update
    def _model(self, w: float) -> float:
        """The applied input as it shows in the measurement (input model of set_input_model)."""
        if self.delay_steps:
            if self._delay is None:
                self._delay = deque([w] * self.delay_steps)
            self._delay.append(w)
            w = self._delay.popleft()
        lag_y = self._lag_y
        if not lag_y:
            lag_y.extend([w] * len(self._lag_a))
        for i, a in enumerate(self._lag_a):
            lag_y[i] = w = a * lag_y[i] + (1.0 - a) * w
        return w

    def update(self, e: float, e_rate: float) -> float:
        """Advance one period (inputs of the previous cycle, zero-order hold) and return v_k."""
        if not self._enabled:
            self.v = 0.0
            return 0.0
        x = e_rate if self._rate_form else e
        if self.type2:
            return self._update_type2(e, x)
        a = self._a
        if self._primed:
            c21 = self._c21
            w, xp, w1, r1 = self._w, self._x, self._w1, self._r1
            if self.delay_steps or self._lag_a:
                w = self._model(w)
            self._w1 = a * w1 + self._b1 * w
            self._w2 = c21 * w1 + a * self._w2 + self._b2 * w
            self._r1 = a * r1 + self._m1 * xp + self._n1 * x
            self._r2 = c21 * r1 + a * self._r2 + self._m2 * xp + self._n2 * x
        else:
            # start the measurement chain in steady state, so that v starts at 0 (no kick from e(0))
            self._r1 = self._r2 = x
            self._primed = True
        self._x = x
        g = self.g
        if self._rate_form:
            v = self._w2 - g * (self._r1 - self._r2)
        else:
            v = self._w2 - g * g * (x - 2.0 * self._r1 + self._r2)
        self.v = v
        return v

    def _update_type2(self, e: float, x: float) -> float:
        """update() for phi='type2' (zero-order hold; the module docstring's third stage)."""
        a = self._a
        if self._primed:
            c21, c31, b1, b2, b3 = self._c21, self._c31, self._b1, self._b2, self._b3
            w, xp, w1, w2, r1, r2 = self._w, self._x, self._w1, self._w2, self._r1, self._r2
            if self.delay_steps or self._lag_a:
                w = self._model(w)
            self._w1 = a * w1 + b1 * w
            self._w2 = c21 * w1 + a * w2 + b2 * w
            self._w3 = c31 * w1 + c21 * w2 + a * self._w3 + b3 * w
            self._r1 = a * r1 + b1 * xp
            self._r2 = c21 * r1 + a * r2 + b2 * xp
            self._r3 = c31 * r1 + c21 * r2 + a * self._r3 + b3 * xp
        else:  # primed in steady state: v = 0 exactly (no kick, no rounding)
            self._r1 = self._r2 = self._r3 = x
            self._primed = True
            self._x = x
            self.v = 0.0
            return 0.0
        self._x = x
        g = self.g
        v = 3.0 * self._w2 - 2.0 * self._w3
        if self._rate_form:
            v -= g * (3.0 * self._r1 - 5.0 * self._r2 + 2.0 * self._r3)
        else:
            v -= g * g * (3.0 * x - 8.0 * self._r1 + 7.0 * self._r2 - 2.0 * self._r3)
        self.v = v
        return v
