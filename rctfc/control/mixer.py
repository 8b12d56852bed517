"""Mixer: the exact inverse of eq (5), from the inputs u1..u4 (rad^2/s^2) to rotor speeds squared.

Eq (5), "+" layout (rotor 1 front, 2 left, 3 behind, 4 right):
    u1 = w1^2 + w2^2 + w3^2 + w4^2,  u2 = w2^2 - w4^2,  u3 = w1^2 - w3^2,  u4 = w1^2 - w2^2 + w3^2 - w4^2
so that f_T = k_fw u1 and tau = (l k_fw u2, l k_fw u3, k_fm k_fw u4) (eqs 3-4).
Every w_i^2 is then clipped into [w_min^2, w_max^2] on its own (no priority between axes) and
normalised to the actuator command c_i = w_i^2 / w_max^2. The mixer also returns the inputs that the
clipped rotor speeds really produce (eq 5 forward), so the RCT filters can be fed the applied input.
"""

from __future__ import annotations

from rctfc.quat import Vec3
from rctfc.vehicle import VehicleParams

Rotor4 = tuple[float, float, float, float]


def inputs_to_w2(u1: float, u2: float, u3: float, u4: float) -> Rotor4:
    """Inverse of eq (5): rotor speeds squared (rad^2/s^2), unclipped."""
    s13 = 0.25 * (u1 + u4)  # (w1^2 + w3^2) / 2
    s24 = 0.25 * (u1 - u4)  # (w2^2 + w4^2) / 2
    return (s13 + 0.5 * u3, s24 + 0.5 * u2, s13 - 0.5 * u3, s24 - 0.5 * u2)


def w2_to_inputs(w2: Rotor4) -> Rotor4:
    """Eq (5) forward: (u1, u2, u3, u4) from rotor speeds squared."""
    a, b, c, d = w2
    return (a + b + c + d, b - d, a - c, a - b + c - d)


MODES = ("clip", "prioritized")


class Mixer:
    """u1..u4 -> clipped w_i^2 -> commands c_i in [0, 1]. Nominal parameters only (rotor limits).

    mode 'clip': every w_i^2 clipped on its own (docs/DESIGN.md#conventions); a saturated roll demand then also changes
    thrust and yaw. mode 'prioritized': first fit the thrust, then scale roll and pitch together (same
    torque direction) into the room the thrust leaves, then clamp yaw into what is left, so that a
    saturated axis does not disturb the axes of higher priority (thrust > roll/pitch > yaw)."""

    def __init__(self, nominal: VehicleParams, mode: str = "clip") -> None:
        if mode not in MODES:
            raise ValueError(f"mixer mode {mode!r} unknown (allowed: {', '.join(MODES)})")
        self._prioritized = mode == "prioritized"
        self.set_limits(nominal.w_min_rad_s, nominal.w_max_rad_s)
        self.reset()

    def set_limits(self, w_min_rad_s: float, w_max_rad_s: float) -> None:
        if not 0.0 <= w_min_rad_s < w_max_rad_s:
            raise ValueError(f"rotor limits must satisfy 0 <= w_min < w_max, got {w_min_rad_s}, {w_max_rad_s}")
        self._w2_min = w_min_rad_s * w_min_rad_s
        self._w2_max = w_max_rad_s * w_max_rad_s
        self._inv_w2_max = 1.0 / self._w2_max

    def reset(self) -> None:
        self.w2: Rotor4 = (0.0, 0.0, 0.0, 0.0)  # last clipped rotor speeds squared
        self.applied: Rotor4 = (0.0, 0.0, 0.0, 0.0)  # inputs (u1..u4) the clipped w^2 produce
        self.saturated = False  # last cycle clipped a rotor or reduced an input to fit the limits
        self.saturation_count = 0  # cycles with clipping since reset()

    def update(self, u1: float, u2: float, u3: float, u4: float) -> Rotor4:
        """Commands c_i = w_i^2 / w_max^2 for the requested inputs; sets w2, applied, saturated."""
        lo, hi = self._w2_min, self._w2_max
        reduced = False
        if self._prioritized:
            p1, p2, p3, p4 = self._prioritize(u1, u2, u3, u4, lo, hi)
            reduced = p1 != u1 or p2 != u2 or p3 != u3 or p4 != u4
            u1, u2, u3, u4 = p1, p2, p3, p4
        s13 = 0.25 * (u1 + u4)
        s24 = 0.25 * (u1 - u4)
        h2 = 0.5 * u2
        h3 = 0.5 * u3
        a, b, c, d = s13 + h3, s24 + h2, s13 - h3, s24 - h2
        sat = False
        if a < lo:
            a, sat = lo, True
        elif a > hi:
            a, sat = hi, True
        if b < lo:
            b, sat = lo, True
        elif b > hi:
            b, sat = hi, True
        if c < lo:
            c, sat = lo, True
        elif c > hi:
            c, sat = hi, True
        if d < lo:
            d, sat = lo, True
        elif d > hi:
            d, sat = hi, True
        self.w2 = (a, b, c, d)
        self.saturated = sat or reduced
        if sat:
            self.applied = (a + b + c + d, b - d, a - c, a - b + c - d)
        else:
            self.applied = (u1, u2, u3, u4)
        if self.saturated:
            self.saturation_count += 1
        k = self._inv_w2_max
        return (a * k, b * k, c * k, d * k)

    @staticmethod
    def _prioritize(
        u1: float, u2: float, u3: float, u4: float, lo: float, hi: float
    ) -> tuple[float, float, float, float]:
        """Reduce the inputs so that the inverse of eq (5) stays within [lo, hi] (up to rounding)."""
        t4 = min(max(0.25 * u1, lo), hi)  # thrust per rotor
        room = min(t4 - lo, hi - t4)  # symmetric room around it
        a2, a3 = abs(u2), abs(u3)
        k = 1.0
        if 0.5 * a2 > room:
            k = room / (0.5 * a2)
        if 0.5 * a3 > room:
            k = min(k, room / (0.5 * a3))
        u2 *= k
        u3 *= k
        h2, h3 = 0.5 * abs(u2), 0.5 * abs(u3)
        # yaw: rotors 1, 3 get +u4/4 (around t4 +- u3/2), rotors 2, 4 get -u4/4 (around t4 +- u2/2)
        y_hi = 4.0 * min(hi - t4 - h3, t4 - h2 - lo)
        y_lo = -4.0 * min(hi - t4 - h2, t4 - h3 - lo)
        u4 = min(max(u4, y_lo), y_hi) if y_hi >= y_lo else 0.0
        return 4.0 * t4, u2, u3, u4


class Allocator:
    """Collective thrust (N) and body torque (N m) to rotor commands, nominal parameters only:
    u = (f_T / k_fw, tau_x / (l k_fw), tau_y / (l k_fw), tau_z / (k_fm k_fw)) (eqs 3-5), then the
    shared Mixer (exact inverse of eq 5). desaturation=True uses its 'prioritized' mode (thrust, then
    roll/pitch scaled together, then yaw fitted into the rotor limits), False its plain 'clip'.
    saturated: an input was reduced or a rotor clipped this cycle."""

    def __init__(self, nominal: VehicleParams, desaturation: bool = True) -> None:
        k = nominal.k_fw_n_s2
        self._k_thrust = 1.0 / k
        self._k_rp = 1.0 / (nominal.arm_length_m * k)
        self._k_yaw = 1.0 / (nominal.k_fm_m * k)
        self.mixer = Mixer(nominal, "prioritized" if desaturation else "clip")

    @property
    def saturated(self) -> bool:
        return self.mixer.saturated

    def reset(self) -> None:
        self.mixer.reset()

    def update(self, thrust_n: float, tau_nm: Vec3) -> tuple[float, float, float, float]:
        k = self._k_rp
        return self.mixer.update(
            thrust_n * self._k_thrust, tau_nm[0] * k, tau_nm[1] * k, tau_nm[2] * self._k_yaw
        )
