"""Quadrotor parameters shared by the plant and the controller.

Frames: inertial NED, body FRD. "+" rotor layout from eq (3) of the paper:
rotor 1 front (+x), 2 left (-y), 3 behind (-x), 4 right (+y);
rotors 1 and 3 give +k_fm f of yaw torque, 2 and 4 give -k_fm f.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters (SI). The plant uses the true ones, the controller only nominal ones."""

    mass_kg: float = 2.0
    jx_kg_m2: float = 1.25
    jy_kg_m2: float = 1.25
    jz_kg_m2: float = 2.5
    arm_length_m: float = 0.2  # l_rc, rotor to mass centre
    k_fm_m: float = 1.0  # yaw torque per unit thrust (eq 3)
    k_fw_n_s2: float = 1.3e-5  # thrust per rotor speed squared, f_i = k_fw w_i^2 (eq 4), N s^2/rad^2
    w_min_rad_s: float = 100.0  # rotor speed limits
    w_max_rad_s: float = 1100.0
    g_m_s2: float = GRAVITY_M_S2

    def scaled(self, **factors: float) -> VehicleParams:
        """Copy with fields multiplied by factors, e.g. scaled(mass_kg=1.4)."""
        names = {f.name for f in fields(self)}
        for k in factors:
            if k not in names:
                raise KeyError(f"unknown vehicle parameter {k!r} (allowed: {', '.join(sorted(names))})")
        return replace(self, **{k: getattr(self, k) * v for k, v in factors.items()})

    @property
    def hover_w_rad_s(self) -> float:
        """Rotor speed at which four rotors carry the weight."""
        return (self.mass_kg * self.g_m_s2 / (4.0 * self.k_fw_n_s2)) ** 0.5

    @property
    def w2_max(self) -> float:
        return self.w_max_rad_s * self.w_max_rad_s

    @property
    def w2_min(self) -> float:
        return self.w_min_rad_s * self.w_min_rad_s


def rotor_command_to_w2(c: float, params: VehicleParams) -> float:
    """Actuator command c in [0, 1] to rotor speed squared: w^2 = c w_max^2 (linear in thrust)."""
    return c * params.w2_max


def w2_to_rotor_command(w2: float, params: VehicleParams) -> float:
    """Inverse of rotor_command_to_w2."""
    return w2 / params.w2_max
