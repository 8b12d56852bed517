"""Estimate of the true/nominal specific thrust rho = (k_fw / m) / (k_fw^N / m^N), from the vertical channel.

The x/y channels (eqs 25-26) turn a desired acceleration into a tilt through the specific thrust
a_f1 f_T = 2 k_fw u1 / m. With the nominal k_fw^N / m^N that gain is off by rho, which the +-40 % draws
put anywhere in 0.43..2.3: the x/y loop then runs rho times too fast or too slow, and the x/y RCT must
absorb rho - 1 of its own input, which on a light plant (rho ~ 1.7) with little attitude authority ends
in a saturated oscillation. Gravity makes rho observable: the vertical channel's RCT estimates
Delta_z = e_z'' - w_z, and with w_z = g - a_f3^N r33 u1 (eq 12, input as applied)

    Delta_z = (a_f3^N - a_f3) r33 u1 + d_z     =>    rho = a_f3 / a_f3^N = 1 - (Delta_z - d_z) / (a_f3^N r33 u1).

The external vertical force d_z is not known and is taken as 0; Delta_z is the RCT's own -v_z. So

    rho_k = 1 + v_z / (a_f3^N r33 u1)                                                        (T1)

low-passed at w (rad/s), updated only while the applied vertical specific thrust is at least half of g (not
while sitting on the ground), and clamped to [lo, hi]. w = 0: rho = 1 (the nominal model, the paper).
Measured at w = 1 rad/s in the paper scenario (tests/test_control_thrust_ratio.py): true rho 1.63 and 0.62
read 1.63 and 0.62 on average, moved 5 % and 3 % by the unknown 1 N vertical sine; the lightest corner of
the +-40 % box (rho 2.33) reads 2.04, 12 % low, with 17 % ripple.

On by default (docs/rct_controller.md): with the x/y gain right, heavy plants (rho < 1) track about twice
as well (paper scenario, rho 0.71: 0.0088 -> 0.0041 m). But the tilt per unit of commanded acceleration,
and with it the sensor noise that reaches q^r, grows by 1 / rho: the gusty scenario (rho 0.75, white
2 cm/s velocity noise) then saturates its roll loop and crashes, so tuning=auto turns the estimate off
where the stated velocity noise needs the x/y filters (rule R4 of tuning.py).
"""

from __future__ import annotations

import math

from rctfc.control.state_filter import lowpass_gain


class ThrustRatio:
    """update(s_applied, v_z) -> rho for the next cycle; reset() restarts at rho = 1."""

    def __init__(self, w_rad_s: float, rate_hz: float, g_m_s2: float, lo: float = 0.25, hi: float = 4.0) -> None:
        self._rate = rate_hz
        self._s_min = 0.5 * g_m_s2
        self.set_bandwidth(w_rad_s)
        self.set_limits(lo, hi)
        self.reset()

    def set_bandwidth(self, w_rad_s: float) -> None:
        self.w_rad_s = float(w_rad_s)
        self._a = lowpass_gain(w_rad_s, self._rate) if w_rad_s > 0.0 else 0.0

    def set_limits(self, lo: float, hi: float) -> None:
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= 1.0 <= hi):
            raise ValueError(f"rho limits must satisfy 0 < lo <= 1 <= hi, got {lo!r}, {hi!r}")
        self._lo, self._hi = float(lo), float(hi)

    def reset(self) -> None:
        self.rho = 1.0
        self.held = False  # on the ground (ground_hold.py): the ground carries part of the weight

    def update(self, s_applied: float, v_z: float) -> float:
        """s_applied = a_f3^N r33 u1 of the applied u1 (m/s^2), v_z the vertical RCT output (m/s^2)."""
        a = self._a
        if a > 0.0 and s_applied >= self._s_min and not self.held:
            r = 1.0 + v_z / s_applied  # (T1)
            r = self._lo if r < self._lo else (self._hi if r > self._hi else r)
            self.rho += a * (r - self.rho)
        return self.rho
