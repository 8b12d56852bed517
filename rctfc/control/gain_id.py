"""Roll/pitch input gain identified from a short dither at the start of the flight.

The attitude model e'' = A_tau^N u + Delta knows the nominal l k_fw / J only; a +-40 % plant's true gain
rho A_tau^N has rho from about 0.26 to 3.3, and the light, low-gain plants are the ones the saturated
cascade loses (docs/rct_controller.md, Monte Carlo). In closed loop rho is not observable from the
flight's own signals at the disturbance's and the reference's frequency (the command cancels the
disturbance there). A small known dither at a frequency of its own makes it so:

    roll:  x_d = a_d sin(w_d t),  pitch: x_d = a_d cos(w_d t)   (nominal angular acceleration, rad/s^2)   (I1)

is added to the attitude loop's command for window_s seconds from the start (the release from the
ground); the applied command x = A_tau^N u (after the mixer), lagged by the stated motor time constant,
is integrated to a model rate m_k = m_(k-1) + dt lag(x)_(k-1); the measured body rate w and m pass through
the same band-pass at w_d (a biquad, zeta 0.5), and

    rho = sum(BP(m) BP(w)) / sum(BP(m)^2),  clamped to [rho_min, rho_max]                         (I2)

over the window after its first settle_s. The band-pass keeps the disturbance, the reference and a
gyro bias out; the same filter on both sides makes (I2) exact for w' = rho lag(x) + d whatever the
filter's own discretisation, as far as d has nothing in the band that correlates with x (in closed loop
the command answers d and noise: the estimate reads within 4 % in the shipped flights, not exactly).
Until the window has closed, rho reads 1. valid: the window saw at least a quarter of the dither's
expected band-passed energy and rho is inside its clamps (else the caller keeps its nominal model).
Not modelled: a transport delay between command and rate (a bias of about cos(w_d delay)).
"""

from __future__ import annotations

import math

from rctfc.control.state_filter import lowpass_gain


class InputGainID:
    """update(w_x, w_y, x_x, x_y) once per cycle -> (dither_x, dither_y) to add to this cycle's command."""

    def __init__(self, rate_hz: float, window_s: float, amp_rad_s2: float, freq_rad_s: float,
                 motor_tau_s: float, settle_s: float = 0.5, rho_min: float = 0.25, rho_max: float = 4.0) -> None:
        self._dt = dt = 1.0 / float(rate_hz)
        self.window_s, self.amp, self.w_d = float(window_s), float(amp_rad_s2), float(freq_rad_s)
        self.settle_s, self.rho_min, self.rho_max = float(settle_s), float(rho_min), float(rho_max)
        self._lag_a = lowpass_gain(1.0 / motor_tau_s, rate_hz) if motor_tau_s > 0.0 else 1.0
        self._tau = max(float(motor_tau_s), 0.0)
        # biquad band-pass at w_d (bilinear with prewarping), zeta 0.5
        w = 2.0 / dt * math.tan(self.w_d * dt / 2.0)
        k = 2.0 / dt
        z = 0.5
        a0 = k * k + 2.0 * z * w * k + w * w
        self._b = (2.0 * z * w * k / a0, 0.0, -2.0 * z * w * k / a0)
        self._a = (2.0 * (w * w - k * k) / a0, (k * k - 2.0 * z * w * k + w * w) / a0)
        self._hp_a = lowpass_gain(0.25 * self.w_d, rate_hz)  # first-order high-pass at w_d / 4 before it
        self.reset()

    @property
    def enabled(self) -> bool:
        return self.window_s > 0.0 and self.amp > 0.0

    def reset(self) -> None:
        self.rho = [1.0, 1.0]
        self.valid = False
        self.done = not self.enabled
        self._n = 0
        self._lag = [0.0, 0.0]
        self._m = [0.0, 0.0]
        self._bp = [[0.0] * 4 for _ in range(4)]  # (m_x, w_x, m_y, w_y): x1, x2, y1, y2
        self._hp: list[float | None] = [None] * 4  # the high-pass's low-passed input per signal
        self._sxy = [0.0, 0.0]
        self._sxx = [0.0, 0.0]

    def _highpass(self, i: int, x: float) -> float:
        """First-order high-pass at w_d / 4, starting at its first input."""
        lp = self._hp[i]
        lp = x if lp is None else lp + self._hp_a * (x - lp)
        self._hp[i] = lp
        return x - lp

    def _bandpass(self, i: int, x: float) -> float:
        s = self._bp[i]
        b, a = self._b, self._a
        y = b[0] * x + b[2] * s[1] - a[0] * s[2] - a[1] * s[3]
        s[1], s[0] = s[0], x
        s[3], s[2] = s[2], y
        return y

    def update(self, w_x: float, w_y: float, x_x: float, x_y: float) -> tuple[float, float]:
        """This cycle's measured body rates (rad/s) and last cycle's applied nominal angular accelerations
        (A_tau^N u after the mixer, rad/s^2); returns the dither (I1) to add to this cycle's command."""
        if self.done:
            return 0.0, 0.0
        t = self._n * self._dt
        self._n += 1
        a = self._lag_a
        for i, (x, w) in enumerate(((x_x, w_x), (x_y, w_y))):
            # the same LTI filter on both sides of w' = rho lag(x) + d: the high-pass before the integration
            # (the offset that cancels a steady disturbance would make m a ramp), then the band-pass
            self._lag[i] += a * (self._highpass(2 * i, x) - self._lag[i])
            self._m[i] += self._dt * self._lag[i]  # the model rate at this cycle's measurement
            bm = self._bandpass(2 * i, self._m[i])
            bw = self._bandpass(2 * i + 1, self._highpass(2 * i + 1, w))
            if t >= self.settle_s:
                self._sxy[i] += bm * bw
                self._sxx[i] += bm * bm
        if t >= self.window_s:  # (I2)
            raw = [sxy / sxx if sxx > 0.0 else 1.0 for sxy, sxx in zip(self._sxy, self._sxx, strict=True)]
            self.rho = [min(max(r, self.rho_min), self.rho_max) for r in raw]
            lag = 1.0 / math.hypot(1.0, self.w_d * self._tau)  # the motor lag's gain at w_d
            expected = 0.5 * (self.amp * lag / self.w_d) ** 2 * (self.window_s - self.settle_s) / self._dt
            self.valid = all(sxx >= 0.25 * expected for sxx in self._sxx) and all(
                self.rho_min < r < self.rho_max for r in raw)
            self.done = True
            return 0.0, 0.0
        ph = self.w_d * t
        return self.amp * math.sin(ph), self.amp * math.cos(ph)
