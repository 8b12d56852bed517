"""Ground hold: while the vehicle stands on the ground the attitude and x/y compensators are held at v = 0.

On the ground the ground, not the plant model, takes the commanded torque and horizontal force: the
measured e'' stays 0, so each RCT channel sees Delta = -(A^N u) and its filter integrates its own output
(v = -Phi Delta = Phi A^N u, a positive feedback). Measured in the gusty scenario's take-off: 0.54 s on
the ground took the roll compensator to 1.4 rad/s^2 and the roll rotor pair to commands 0.05 / 0.55 before
the vehicle left the ground, the torque that tips a real vehicle over on one leg at lift-off (the sim's
ground holds the attitude, so there it only shows as the commands). PX4 resets its rate integrators while
its land detector says landed for the same reason.

    (G1) the caller's land detector reports landed (EXTENDED_SYS_STATE landed_state ON_GROUND, a plant's
         contact) after it did not: the hold starts, at the height measured in that cycle;
    (G2) the hold ends when the detector reports in air, or by itself once the measured height, low-passed
         at HEIGHT_FILTER_RAD_S, has risen LIFTOFF_M above its mean over the hold's first REF_S, whichever
         comes first: a detector streamed at a few Hz would otherwise hold it for up to a message period
         of flight (the filter and the mean keep white position noise, 1 cm per sample in gusty, from
         releasing it on the ground; a non-finite height is skipped); a detector still reporting landed
         after that does not start it again (only a new report of landed after one of in air does).
The vertical compensator keeps running: it supplies the thrust the nominal model lacks and lifts the
vehicle off. On a ground start the node asks for the detector (EXTENDED_SYS_STATE) at 50 Hz
(OffboardNode.request_land_detector), so the report, not the climb, normally ends the hold.
"""

from __future__ import annotations

import math

from rctfc.control.state_filter import lowpass_gain

LIFTOFF_M = 0.03  # m of measured climb above the held height that ends the hold (G2)
HEIGHT_FILTER_RAD_S = 10.0  # low-pass of the measured height for (G2)
REF_S = 0.1  # s of held samples whose mean height is the ground's, for (G2)


class GroundHold:
    """set_landed(landed) from the land detector; update(z_ned_m) -> held, once per control cycle."""

    def __init__(self, rate_hz: float, liftoff_m: float = LIFTOFF_M) -> None:
        self.liftoff_m = float(liftoff_m)
        self.a = lowpass_gain(HEIGHT_FILTER_RAD_S, rate_hz)
        self.n_ref = max(1, round(REF_S * rate_hz))
        self._reported = False
        self.reset()

    def reset(self) -> None:
        """Restart from the detector's last report (a controller reset at the mission start on the ground
        holds at once, not from the detector's next message)."""
        self.held = self._reported
        self._n = 0  # held samples so far; their mean height, the low-passed height
        self._z_mean = self._z_lp = 0.0

    def set_landed(self, landed: bool) -> None:
        landed = bool(landed)
        if landed and not self._reported:  # (G1)
            self.held, self._n = True, 0
        elif not landed:
            self.held = False  # (G2), the detector
        self._reported = landed

    def update(self, z_ned_m: float) -> bool:
        if self.held and math.isfinite(z_ned_m):  # a non-finite height is no news
            n = self._n
            if n == 0:
                self._z_mean = self._z_lp = z_ned_m
            else:
                self._z_lp += self.a * (z_ned_m - self._z_lp)
                if n < self.n_ref:
                    self._z_mean += (z_ned_m - self._z_mean) / (n + 1)
                elif self._z_mean - self._z_lp > self.liftoff_m:  # (G2), the climb (NED: up is -z)
                    self.held = False
                    return False
            self._n = n + 1
        return self.held
