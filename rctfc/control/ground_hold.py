"""Ground hold: while the vehicle stands on the ground the attitude and x/y compensators are held at v = 0.

On the ground the ground, not the plant model, takes the commanded torque and horizontal force: the
measured e'' stays 0, so each RCT channel sees Delta = -(A^N u) and its filter integrates its own output
(v = -Phi Delta = Phi A^N u, a positive feedback). Measured in the gusty scenario's take-off: 0.6 s on
the ground took the roll compensator to 1.4 rad/s^2 and the roll rotor pair to commands 0.05 / 0.55 before
the vehicle left the ground, the torque that tips a real vehicle over on one leg at lift-off (the sim's
ground holds the attitude, so there it only shows as the commands). PX4 resets its rate integrators while
its land detector says landed for the same reason.

    (G1) the caller's land detector reports landed (EXTENDED_SYS_STATE landed_state ON_GROUND, a plant's
         contact) after it did not: the hold starts, at the height measured in that cycle;
    (G2) the hold ends when the detector reports in air, or by itself once the measured height has risen
         LIFTOFF_M above where the hold started, so that a land detector streamed at a few Hz releases it
         at lift-off and not up to one message period later; a detector still reporting landed after that
         does not start it again (only a new report of landed after one of in air does).
The vertical compensator keeps running: it supplies the thrust the nominal model lacks and lifts the
vehicle off.
"""

from __future__ import annotations

LIFTOFF_M = 0.05  # m of measured climb above the held height that ends the hold (G2)


class GroundHold:
    """set_landed(landed) from the land detector; update(z_ned_m) -> held, once per control cycle."""

    def __init__(self, liftoff_m: float = LIFTOFF_M) -> None:
        self.liftoff_m = float(liftoff_m)
        self._reported = False
        self.reset()

    def reset(self) -> None:
        """Restart from the detector's last report (a controller reset at the mission start on the ground
        holds at once, not from the detector's next message)."""
        self.held = self._reported
        self._z0: float | None = None

    def set_landed(self, landed: bool) -> None:
        landed = bool(landed)
        if landed and not self._reported:  # (G1)
            self.held, self._z0 = True, None
        elif not landed:
            self.held = False  # (G2), the detector
        self._reported = landed

    def update(self, z_ned_m: float) -> bool:
        if self.held:
            if self._z0 is None:
                self._z0 = z_ned_m
            elif self._z0 - z_ned_m > self.liftoff_m:  # (G2), the climb (NED: up is -z)
                self.held = False
        return self.held
