"""Options of the RCT controller: every decision where the paper is ambiguous (docs/DESIGN.md, D1-D9) is a field.

Gains and bandwidths default to the paper scenario: section 4's numbers in the swapped reading, g_p = 50,
g_tau = (500, 500, 100). The structural defaults (rct_form, xy_model, ref_rate, mixer) are the robust
realisation chosen by closed-loop experiments (docs/rct_controller.md); PAPER_EQ16_OPTIONS selects the
literal eq (16) realisation. `RCTConfig.from_options(**kw)` validates; `option_specs()` describes the
fields for a CLI.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

from rctfc.errors import InputError
from rctfc.quat import Vec3

if TYPE_CHECKING:
    from rctfc.control.stability import LoopModel

GAIN_READINGS = ("swapped", "literal")
RCT_FORMS = ("rate", "error")
RCT_HOLDS = ("zoh", "foh")
REF_RATE_MODES = ("zero", "filtered", "feedforward")
XY_MODELS = ("reference", "measured")
ON_UNSTABLE = ("error", "warn")
TUNINGS = ("auto", "fixed")
MIXER_MODES = ("clip", "prioritized")
STAGES = ("all", "position")
XY_LAWS = ("auto", "cascade", "lqg")
XY_PHIS = ("paper", "type2")
PRESETS: dict[str, dict[str, Any]] = {
    # the defaults: accurate and quiet under real sensing (docs/rct_controller.md, issue 12)
    "default": {},
    # section 4 of the paper as this project reproduced it before issue 12 (the README's "RCT on" row of
    # the paper reproduction): the paper's gains and bandwidths, no reference feed-forward, no filters
    "paper": {
        "pos_kp": (2.0, 2.0, 10.0), "pos_kd": (1.0, 1.0, 25.0), "g_tau": (500.0, 500.0, 100.0),
        "acc_ff": False, "vel_err_filter_rad_s": 0.0, "rate_err_filter_rad_s": 0.0, "att_filter_rad_s": 0.0,
        "cmd_filter_rad_s": 0.0, "vel_err_estimator_rad_s": 0.0, "rate_err_estimator_rad_s": 0.0,
        "stability_rho": (0.5, 2.0), "att_soft_start_scale": 1.0, "thrust_estimator_rad_s": 0.0,
        "room_schedule_rad_s": 0.0, "sat_backoff_floor": 1.0,
    },
}


# The realisation closest to the paper's text: eq (16) from the error alone, q^r in the x/y model,
# w_b^r left to the RCT. Tracks the paper's sine best, but is fragile (see RCTConfig.rct_form).
PAPER_EQ16_OPTIONS: dict[str, str] = {
    "rct_form": "error", "xy_model": "reference", "ref_rate": "zero", "mixer": "clip",
}
PRESETS["paper_eq16"] = {**PRESETS["paper"], **PAPER_EQ16_OPTIONS}
PRESET_NAMES = tuple(PRESETS)


def _f(default: Any, help_text: str, choices: tuple[str, ...] = ()) -> Any:
    return field(default=default, metadata={"help": help_text, "choices": choices})


@dataclass(frozen=True)
class RCTConfig:
    """All options of RCTController. Gains are named as printed in section 4 of the paper."""

    preset: str = _f(
        "default",
        "starting point the other options change: 'default' (accurate and quiet under noise, delay and lag), "
        "'paper' (section 4's gains and bandwidths, no feed-forward or filters: the paper reproduction), "
        "'paper_eq16' (paper + the literal eq 16 realisation, PAPER_EQ16_OPTIONS)",
        PRESET_NAMES,
    )
    gain_reading: str = _f(
        "swapped",
        "how to read section 4's k^p/k^d: 'swapped' (default) multiplies the position error by the printed "
        "k^d and the rate error by k^p, giving (s+1)^2, (s+5)^2, (s+10)^2 loops; 'literal' as eqs 13/26/29 "
        "are written (docs/DESIGN.md#d1-gain-reading)",
        GAIN_READINGS,
    )
    pos_kp: Vec3 = _f(
        (4.0, 4.0, 10.0),
        "printed k^p_p1, k^p_p2, k^p_p3 (x, y, z; swapped reading: the velocity-error gain); paper: 2, 2, 10",
    )
    pos_kd: Vec3 = _f(
        (4.0, 4.0, 25.0),
        "printed k^d_p1, k^d_p2, k^d_p3 (swapped: the position-error gain); default (s+2)^2 in x/y, paper 1, 1, 25",
    )
    att_kp: Vec3 = _f((20.0, 20.0, 10.0), "printed k^p_tau (roll, pitch, yaw)")
    att_kd: Vec3 = _f((100.0, 100.0, 25.0), "printed k^d_tau (roll, pitch, yaw)")
    g_p: Vec3 = _f((50.0, 50.0, 50.0), "RCT filter bandwidths g_p1, g_p2, g_p3 (rad/s), eqs 15, 27")
    g_tau: Vec3 = _f(
        (50.0, 50.0, 50.0),
        "RCT filter bandwidths g_tau x, y, z (rad/s), eq 31; paper 500, 500, 100 (needs exact, undelayed state)",
    )
    rct_enabled: bool = _f(True, "robust compensators on (False: v = 0, the paper's 'without RCT')")
    rct_form: str = _f(
        "rate",
        "Delta estimate of the RCT filters: 'rate' (default) = from the measured error rate and the applied "
        "input; 'error' = from the error alone and the applied input (eq 16 with anti-windup: gain g^2 on "
        "the error, absorbs the motion of q^r, but limit-cycles after a 10 cm step, see docs)",
        RCT_FORMS,
    )
    rct_hold: str = _f(
        "zoh",
        "discretisation of the RCT filters' measurement chain: 'zoh' (zero-order hold, default) or 'foh' "
        "(first-order hold: the error is interpolated linearly between samples; removes a slow mode of "
        "form 'error' and tolerates lower rates). The applied input is always zero-order held",
        RCT_HOLDS,
    )
    xy_phi: str = _f(
        "paper",
        "filter of the x/y compensators: 'paper' (Phi = g^2 / (p + g)^2, eqs 15, 27; leaves about 2 w / g of a "
        "disturbance at w) or 'type2' (Phi = (3 g^2 p + g^3) / (p + g)^3: leaves about 3 (w / g)^2, rejects ramps, "
        "passes 2.6x the noise std at the same g; zero-order hold only). tuning=auto picks 'type2' where velocity "
        "noise lowers g_p (R8)",
        XY_PHIS,
    )
    xy_internal_model_rad_s: float = _f(
        0.0, "frequency (rad/s, 0 = off) of an x/y internal model of a sine disturbance: a resonator on the position "
        "error (rctfc/control/internal_model.py, M1-M3) that removes what the x/y RCT leaves at that frequency "
        "through a slow attitude loop; tuning=auto sets it to a stated sine disturbance's (R9; docs/rct_controller.md, "
        "round 13)")
    xy_internal_model_gain: float = _f(0.2, "gain K (1/s^3, 0.001..10) of the x/y internal model (M1)")
    xy_internal_model_phase_deg: float = _f(-135.0, "phase phi (deg, -180..180) of the x/y internal model (M1)")
    gravity_ff: bool = _f(True, "feed nominal gravity forward in eq 13 (docs/DESIGN.md#d3-gravity-feed-forward)")
    acc_ff: bool = _f(True, "feed the reference acceleration forward in eqs 13, 26 (extension; paper: false)")
    gyro_ff: bool = _f(False, "feed the gyroscopic term J^-1 w x J w forward in eq 29 (extension)")
    ref_rate: str = _f(
        "feedforward",
        "desired body rate w_b^r and its derivative (docs/DESIGN.md#d6-desired-body-rate): 'feedforward' "
        "(default, from the "
        "reference's acceleration, jerk and snap; noise-free), 'filtered' (filtered derivatives of q^r: "
        "also follows the feedback part of q^r, needed by the literal gain reading, but differentiates "
        "sensor noise), 'zero' (left to the RCT: only works with rct_form=error)",
        REF_RATE_MODES,
    )
    ref_rate_tau_s: float = _f(0.02, "time constant of the 'filtered' w_b^r derivative (s)")
    xy_model: str = _f(
        "measured",
        "attitude in the nominal x/y model (eq 25) the RCT compares against: 'measured' (default, q as eq 25 "
        "is written) or 'reference' (q^r: the attitude lag counts as Delta, as eq 16 implies; unstable "
        "with rct_form=rate)",
        XY_MODELS,
    )
    mixer: str = _f(
        "prioritized",
        "rotor saturation: 'prioritized' (default: thrust first, then roll/pitch scaled together, then yaw, "
        "then clip) or 'clip' (each w_i^2 clipped on its own, docs/DESIGN.md#conventions; a saturated roll "
        "then also moves "
        "thrust and yaw)",
        MIXER_MODES,
    )
    vel_err_filter_rad_s: float = _f(
        0.0, "low-pass (rad/s, 0 = none) on the velocity error e' of the position channels (D-term filter)")
    rate_err_filter_rad_s: float = _f(
        0.0, "low-pass (rad/s, 0 = none) on the rate error e_w of the attitude channels (gyro/D-term filter)")
    cmd_filter_rad_s: float = _f(
        0.0, "low-pass (rad/s, 0 = none) on the position loop's outputs u1, u_p1, u_p2 before the desired attitude "
        "and the mixer: keeps the position loop's sensor noise out of the attitude loop")
    vel_err_estimator_rad_s: float = _f(
        0.0, "model-based estimate of the velocity error e' (state_filter.RateEstimator; rad/s, 0 = measured): "
        "predicted with the applied input and the RCT's Delta estimate, corrected at this rate")
    rate_err_estimator_rad_s: float = _f(
        0.0, "the same for the attitude rate error e_w (rad/s, 0 = measured)")
    thrust_estimator_rad_s: float = _f(
        1.0, "bandwidth (rad/s; 0 = the nominal k_fw/m, paper preset) of the estimate of the true/nominal specific "
        "thrust that the x/y model (eqs 25-26) uses, from the vertical RCT's Delta (rctfc/control/thrust_ratio.py); "
        "tuning=auto turns it off where the stated velocity noise needs the x/y filters (R4)")
    att_filter_rad_s: float = _f(
        10.0, "complementary attitude filter bandwidth (rad/s, 0 = raw attitude): gyro-propagated, pulled to the "
        "measured attitude at this rate")
    att_soft_start_scale: float = _f(
        0.5, "attitude bandwidth at the start as a share of its gains' (0 < k0 <= 1; 1 = off; paper preset 1): "
        "poles (s + k w0)^2 held for att_soft_start_s, then ramped to 1 (rctfc/control/soft_start.py); only with "
        "rct_enabled at construction")
    att_soft_start_s: float = _f(1.5, "seconds the start-up attitude bandwidth is held (from the controller's reset)")
    att_soft_start_ramp_s: float = _f(1.0, "seconds of the linear ramp from the start-up bandwidth to the gains'")
    xy_soft_start: bool = _f(
        False, "the start-up schedule (att_soft_start_*) also scales the x/y position bandwidth, keeping the cascade's "
        "bandwidth ratio during the start (rctfc/control/soft_start.py, S3); with stages=all only; tuning=auto's R9 "
        "turns it on with the internal model")
    room_schedule_rad_s: float = _f(
        1.0, "bandwidth (rad/s; 0 = off, paper preset) of the hover-collective estimate that scales the attitude "
        "and x/y bandwidths by sqrt(rotor room at hover / the nominal vehicle's), at most 1 "
        "(rctfc/control/room_schedule.py, H1-H3): a plant hovering near a rotor limit flies slower")
    room_schedule_floor: float = _f(0.5, "least bandwidth scale of the room schedule (0 < k_min <= 1)")
    sat_backoff_floor: float = _f(
        0.25, "least scale of the saturation backoff (0 < s_min <= 1; 1 = off, paper preset): while the mixer "
        "clips, the attitude and x/y bandwidths drop towards s_min x the room schedule's, and recover when it does "
        "not (rctfc/control/saturation_backoff.py, B1-B2); off with the RCT off and with stages=position")
    sat_backoff_drop_s: float = _f(0.05, "time constant (s, 0.0001-10000) of the saturation backoff's drop")
    sat_backoff_recover_s: float = _f(
        1.0, "time constant (s, 0.0001-10000) of the saturation backoff's recovery (tuning=auto's R7: 2 s with "
        "noisy gyros)")
    lqg_gain_id_s: float = _f(
        2.0, "xy_law=lqg: seconds of the start-up dither that identifies the true/nominal roll and pitch input "
        "gains (rctfc/control/gain_id.py, I1-I2) while the cascade flies; the LQG is then designed for them "
        "(horizontal_lqg.py, L4-L5); 0 = the nominal design from the release (round 8)")
    lqg_gain_id_amp_rad_s2: float = _f(
        0.1, "amplitude of the identification dither (nominal angular acceleration, rad/s^2)")
    lqg_gain_id_freq_rad_s: float = _f(20.0, "frequency of the identification dither (rad/s, 5..100)")
    model_delay_s: float = _f(
        0.0, "round-trip transport delay (s, sensor + actuator) the RCT filters' input model assumes")
    model_motor_tau_s: float = _f(0.0, "motor lag (s) the RCT filters' input model assumes")
    tuning: str = _f(
        "auto",
        "'auto' (default): with the default preset, filter bandwidths chosen from the stated sensor specs "
        "(sensor_* options; rctfc/control/tuning.py, rules R1-R8; exact or mocap-grade sensing changes "
        "nothing; an option the caller gives is left as given, also at its default); 'fixed': the options "
        "exactly as given",
        TUNINGS,
    )
    sensor_pos_std_m: float = _f(0.0, "stated white position noise per sample (m), for tuning=auto")
    sensor_vel_std_m_s: float = _f(
        0.0, "stated white velocity noise per sample (m/s) of a measured velocity, for tuning=auto")
    sensor_vel_estimator_rad_s: float = _f(
        0.0, "stated bandwidth (rad/s) of the estimator that derives the velocity from the position "
        "(0 = velocity measured), for tuning=auto")
    sensor_rate_std_rad_s: float = _f(0.0, "stated white gyro noise per sample (rad/s), for tuning=auto")
    sensor_att_std_rad: float = _f(0.0, "stated white attitude noise per sample (rad), for xy_law=lqg")
    wind_force_std_n: float = _f(
        0.0, "stated horizontal gust force std (N, per axis; an Ornstein-Uhlenbeck gust as sim.disturbance's "
        "'gust'), for xy_law=lqg; 0 = not stated")
    wind_force_corr_s: float = _f(1.0, "stated correlation time of the horizontal gust force (s)")
    wind_torque_std_n_m: float = _f(0.0, "stated roll/pitch gust torque std (N m, per axis), for xy_law=lqg")
    wind_torque_corr_s: float = _f(1.0, "stated correlation time of the gust torque (s)")
    disturbance_sine_rad_s: float = _f(
        0.0, "stated frequency (rad/s) of a sinusoidal horizontal disturbance (force or roll/pitch torque), for "
        "tuning=auto's R9 (the x/y internal model); 0 = not stated")
    vehicle_motor_tau_s: float = _f(
        0.0, "stated rotor speed lag (s, the motors' first-order time constant: a data-sheet value), for "
        "xy_law=lqg (the cascade's RCT input model uses model_motor_tau_s)")
    xy_law: str = _f(
        "auto",
        "the x/y position and roll/pitch law: 'cascade' (eqs 12-16 -> q^r -> eqs 28-31, the paper's), 'lqg' (per "
        "axis a Kalman filter and an LQR designed together from the nominal vehicle, the stated sensor, gust and "
        "motor specs and a start-up identification of the roll/pitch gains: rctfc/control/horizontal_lqg.py) or "
        "'auto' (default: with tuning=auto and the default preset, 'lqg' where gusts are stated and the velocity "
        "is measured, rule R6 in rctfc/control/tuning.py; else 'cascade')",
        XY_LAWS,
    )
    lqg_penalty: float = _f(
        0.0, "xy_law=lqg: the LQR's penalty lambda on E[u^2] (m^2 s^4 / rad^2; 0 = the least whose command "
        "saturates <= 0.5 % of the cycles per axis on the nominal vehicle, horizontal_lqg.py L1)")
    tilt_max_deg: float = _f(35.0, "limit on the desired tilt from u_p1, u_p2 (deg); not in the paper")
    r33_floor: float = _f(0.5, "floor on (1-2q1^2-2q2^2) in eq 13 (cos of 60 deg); not in the paper")
    on_unstable: str = _f(
        "error",
        "if the discretised loop would be unstable at this rate: 'error' refuses (InputError), 'warn' "
        "flies anyway with a warning",
        ON_UNSTABLE,
    )
    stability_rho: tuple[float, float] = _f(
        (0.0, 0.0), "range of true/nominal input-gain ratio the discrete stability check must cover, every "
        "channel (0, 0 = per channel from stability_uncertainty; paper preset: 0.5, 2)"
    )
    stability_uncertainty: float = _f(
        0.4, "each plant parameter (m, J, l, k_fm, k_fw) within nominal x (1 +- this), independently: the "
        "check covers the input-gain range that follows per channel (stability.input_gain_range)"
    )
    stability_delay_steps: int = _f(0, "samples of transport delay assumed by the stability check")
    stability_delay_s: float = _f(
        0.0, "round-trip transport delay (s) assumed by the stability check, added to stability_delay_steps")
    stages: str = _f(
        "all",
        "stages that run offboard: 'all' (output rotors, px4-actuators) or 'position' (output attitude, "
        "rates: the autopilot closes the attitude loop, eqs 28-31 stay unused and the stability check "
        "covers g_p only); set by --output",
        STAGES,
    )
    # not an option: the names the caller gave (from_options), which tuning=auto leaves as set
    given: frozenset[str] = field(default=frozenset(), compare=False, repr=False, metadata={"internal": True})

    # ------------------------------------------------------------------------------------ readings
    def position_gains(self) -> tuple[Vec3, Vec3]:
        """(k_p on the position error, k_d on the velocity error) per axis, after gain_reading."""
        if self.gain_reading == "swapped":
            return self.pos_kd, self.pos_kp
        return self.pos_kp, self.pos_kd

    def attitude_gains(self) -> tuple[Vec3, Vec3]:
        """(K_p on e_q, K_d on e_w) per axis, after gain_reading."""
        if self.gain_reading == "swapped":
            return self.att_kd, self.att_kp
        return self.att_kp, self.att_kd

    def gains_scheduled(self) -> bool:
        """Whether the room schedule and the saturation backoff may run (room_schedule.py, saturation_backoff.py):
        with the RCT on (off: the paper's comparison, as the soft start) and the attitude loop offboard."""
        return self.stages == "all" and self.rct_enabled

    def least_gain_scale(self) -> float:
        """The least bandwidth scale k the room schedule (H2) times the saturation backoff (B1) can fly: x/y
        position gains (k^2 k_p, k k_d), attitude gains likewise (H3, B2); 1 where neither runs. The soft start's
        attitude scale on top (0.5 for its first 1.5 s, ramped to 1 by 2.5 s) is not in it: with the default
        gains the check's loop is no less stable at 0.0625x than at 0.125x (scanned over 0-40 samples of delay)."""
        if not self.gains_scheduled():
            return 1.0
        return (self.room_schedule_floor if self.room_schedule_rad_s > 0.0 else 1.0) * self.sat_backoff_floor

    def stability_gain_range(self, channel: str) -> tuple[float, float]:
        """The true/nominal input-gain range the stability checks cover for a channel ('g_p[x]', 'g_tau[y]',
        ...): stability_rho if given, else stability.input_gain_range from stability_uncertainty."""
        if self.stability_rho != (0.0, 0.0):
            return self.stability_rho
        from rctfc.control.stability import input_gain_range

        return input_gain_range(channel, self.stability_uncertainty)

    def stability_delay(self, rate_hz: float) -> int:
        """Samples of transport delay the stability check covers at rate_hz (both delay options)."""
        return self.stability_delay_steps + round(self.stability_delay_s * rate_hz)

    def internal_model_misfit(self, rate_hz: float) -> str | None:
        """internal_model.fits for the x/y internal model (None when it is off or fits): its frequency at rate_hz, and
        its DC gain against the x/y position-error gain the start flies (the soft start's scale with S3)."""
        if self.xy_internal_model_rad_s <= 0.0:
            return None
        from rctfc.control.internal_model import fits

        k0 = self.att_soft_start_scale if self.xy_soft_start and self.stages == "all" else 1.0
        k_p = min(self.position_gains()[0][:2]) * k0 * k0
        return fits(self.xy_internal_model_rad_s, self.xy_internal_model_gain,
                    math.radians(self.xy_internal_model_phase_deg), k_p, rate_hz)

    def stability_model(self, channel: str, rate_hz: float) -> LoopModel:
        """The stability.LoopModel the checks fly a channel ('g_p[x]', 'g_tau[y] (gains x0.125: ...)', ...) in:
        form, hold, stability_gain_range, stability_delay, the RCT on or off, and the channel's Phi (xy_phi for
        g_p[x] and g_p[y], the paper's elsewhere)."""
        from rctfc.control.stability import LoopModel

        phi = self.xy_phi if channel[:6] in ("g_p[x]", "g_p[y]") else "paper"
        return LoopModel(self.rct_form, self.rct_hold, self.stability_gain_range(channel),
                         self.stability_delay(rate_hz), self.rct_enabled, phi)

    # ---------------------------------------------------------------------------------- validation
    @classmethod
    def from_options(cls, base: RCTConfig | None = None, **options: Any) -> RCTConfig:
        """base (default: defaults) with options replaced, validated (InputError on bad input). The names
        given (and base's) are recorded in `given`: tuning=auto leaves them as set, even at their defaults."""
        names = _option_names()
        unknown = sorted(set(options) - set(names))
        if unknown:
            raise InputError(f"rct: unknown option {unknown[0]!r} (allowed: {', '.join(names)})")
        if "preset" in options:
            preset = str(options["preset"])
            if preset not in PRESETS:
                raise InputError(f"rct: option preset = {preset!r} unknown (allowed: {', '.join(PRESET_NAMES)})")
            base = replace(base or cls(), preset=preset, **PRESETS[preset])
        given = (base.given if base is not None else frozenset()) | frozenset(options)
        cfg = replace(base or cls(), given=given, **{k: _coerce(k, v) for k, v in options.items() if k != "preset"})
        cfg.validate()
        return cfg

    def validate(self) -> None:
        for f in fields(self):
            choices = f.metadata.get("choices") or ()
            v = getattr(self, f.name)
            if choices and v not in choices:
                raise InputError(f"rct: option {f.name} = {v!r} unknown (allowed: {', '.join(choices)})")
        for name in ("pos_kp", "pos_kd", "att_kp", "att_kd", "g_p", "g_tau"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(x) and x > 0.0 for x in v):
                raise InputError(f"rct: option {name} = {v!r} invalid (allowed: 3 finite numbers > 0)")
        for name in ("vel_err_filter_rad_s", "rate_err_filter_rad_s", "att_filter_rad_s", "cmd_filter_rad_s",
                     "vel_err_estimator_rad_s", "rate_err_estimator_rad_s", "thrust_estimator_rad_s",
                     "model_delay_s", "model_motor_tau_s", "att_soft_start_s", "att_soft_start_ramp_s",
                     "sensor_pos_std_m", "sensor_vel_std_m_s",
                     "sensor_vel_estimator_rad_s", "sensor_rate_std_rad_s", "sensor_att_std_rad",
                     "wind_force_std_n", "wind_torque_std_n_m", "lqg_penalty", "vehicle_motor_tau_s",
                     "room_schedule_rad_s", "lqg_gain_id_s", "lqg_gain_id_amp_rad_s2", "xy_internal_model_rad_s",
                     "disturbance_sine_rad_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 1e4):
                raise InputError(f"rct: option {name} = {v!r} invalid (allowed: 0 <= x <= 10000)")
        if not (math.isfinite(self.xy_internal_model_gain) and 1e-3 <= self.xy_internal_model_gain <= 10.0):
            raise InputError(f"rct: option xy_internal_model_gain = {self.xy_internal_model_gain!r} invalid "
                             "(allowed: 0.001 <= x <= 10 1/s^3)")
        if not (math.isfinite(self.xy_internal_model_phase_deg) and abs(self.xy_internal_model_phase_deg) <= 180.0):
            raise InputError(f"rct: option xy_internal_model_phase_deg = {self.xy_internal_model_phase_deg!r} "
                             "invalid (allowed: -180 <= x <= 180 deg)")
        if not (math.isfinite(self.att_soft_start_scale) and 0.0 < self.att_soft_start_scale <= 1.0):
            raise InputError(f"rct: option att_soft_start_scale = {self.att_soft_start_scale!r} invalid "
                             "(allowed: 0 < x <= 1; 1 = off)")
        if not (math.isfinite(self.lqg_gain_id_freq_rad_s) and 5.0 <= self.lqg_gain_id_freq_rad_s <= 100.0):
            raise InputError(f"rct: option lqg_gain_id_freq_rad_s = {self.lqg_gain_id_freq_rad_s!r} invalid "
                             "(allowed: 5 <= x <= 100 rad/s)")
        if self.lqg_gain_id_s > 0.0 and self.lqg_gain_id_s < 1.0:
            raise InputError(f"rct: option lqg_gain_id_s = {self.lqg_gain_id_s!r} invalid (allowed: 0 = off, or "
                             ">= 1 s: the estimate needs several dither periods after its 0.5 s settle)")
        if self.lqg_gain_id_s > 0.0 and not self.lqg_gain_id_amp_rad_s2 > 0.0:
            raise InputError(f"rct: option lqg_gain_id_amp_rad_s2 = {self.lqg_gain_id_amp_rad_s2!r} invalid with "
                             "lqg_gain_id_s > 0 (allowed: > 0; lqg_gain_id_s = 0 turns the identification off)")
        for name in ("room_schedule_floor", "sat_backoff_floor"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 < v <= 1.0):
                raise InputError(f"rct: option {name} = {v!r} invalid (allowed: 0 < x <= 1)")
        for name in ("sat_backoff_drop_s", "sat_backoff_recover_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 1e-4 <= v <= 1e4):
                raise InputError(f"rct: option {name} = {v!r} invalid (allowed: 0.0001 <= x <= 10000 s)")
        if not (math.isfinite(self.ref_rate_tau_s) and self.ref_rate_tau_s > 0.0):
            raise InputError(f"rct: option ref_rate_tau_s = {self.ref_rate_tau_s!r} invalid (allowed: > 0 s)")
        for name in ("wind_force_corr_s", "wind_torque_corr_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.01 <= v <= 1e4):
                raise InputError(f"rct: option {name} = {v!r} invalid (allowed: 0.01 <= x <= 10000 s)")
        if self.xy_law == "lqg" and self.stages != "all":
            raise InputError("rct: option xy_law = 'lqg' needs stages = 'all' (it commands the roll and pitch "
                             "torques; with 'position' the autopilot closes the attitude loop)")
        if self.xy_law == "lqg" and not self.wind_force_std_n > 0.0:
            raise InputError("rct: option xy_law = 'lqg' needs the stated gust statistics (wind_force_std_n > 0, "
                             "wind_force_corr_s): without them its penalty search has nothing to weigh")
        if self.xy_law == "lqg" and not self.rct_enabled:
            raise InputError("rct: option xy_law = 'lqg' with rct_enabled = false: the RCT-off comparison is the "
                             "cascade's (allowed: xy_law = 'cascade')")
        if self.xy_law == "lqg" and self.sensor_vel_estimator_rad_s > 0.0:
            raise InputError("rct: option xy_law = 'lqg' needs a measured velocity (sensor_vel_estimator_rad_s "
                             "= 0): its Kalman filter takes the velocity noise as white")
        if self.xy_phi == "type2" and self.rct_hold == "foh":
            raise InputError("rct: option xy_phi = 'type2' has a zero-order hold only (allowed with it: "
                             "rct_hold = 'zoh')")
        if not 0.0 < self.tilt_max_deg < 90.0:
            raise InputError(f"rct: option tilt_max_deg = {self.tilt_max_deg!r} invalid (allowed: 0 < x < 90)")
        if not 0.0 < self.r33_floor <= 1.0:
            raise InputError(f"rct: option r33_floor = {self.r33_floor!r} invalid (allowed: 0 < x <= 1)")
        lo, hi = self.stability_rho
        if not ((lo == hi == 0.0) or 0.0 < lo <= hi):
            raise InputError(
                f"rct: option stability_rho = {self.stability_rho!r} invalid (allowed: 0 < lo <= hi, or 0, 0)")
        if not 0.0 <= self.stability_uncertainty < 1.0:
            raise InputError(f"rct: option stability_uncertainty = {self.stability_uncertainty!r} invalid "
                             "(allowed: 0 <= x < 1)")
        if not 0 <= self.stability_delay_steps <= 100:
            raise InputError(
                f"rct: option stability_delay_steps = {self.stability_delay_steps!r} invalid (allowed: 0..100)"
            )
        if not 0.0 <= self.stability_delay_s <= 0.1:
            raise InputError(
                f"rct: option stability_delay_s = {self.stability_delay_s!r} invalid (allowed: 0..0.1 s)")

    def as_dict(self) -> dict[str, Any]:
        """The options by name (not `given`)."""
        d = asdict(self)
        return {name: d[name] for name in _option_names()}


def _option_fields() -> list[Any]:
    """RCTConfig's fields that are options (not `given`)."""
    return [f for f in fields(RCTConfig) if not f.metadata.get("internal")]


def _option_names() -> list[str]:
    return [f.name for f in _option_fields()]


def _coerce(name: str, value: Any) -> Any:
    """Accept CLI-ish values: '500,500,100' or one number for 3-vectors, 'true'/'false' for bools."""
    default = next(f.default for f in fields(RCTConfig) if f.name == name)
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                low = value.strip().lower()
                if low not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
                    raise ValueError(value)
                return low in ("true", "1", "yes", "on")
            if not isinstance(value, bool | int):
                raise ValueError(value)
            return bool(value)
        if isinstance(default, tuple):
            items = value.split(",") if isinstance(value, str) else value
            if isinstance(items, int | float):
                items = [items]
            vals = tuple(float(x) for x in items)
            if len(vals) == 1 and len(default) == 3:
                vals = vals * 3
            if len(vals) != len(default):
                raise ValueError(value)
            return vals
        if isinstance(default, int):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise ValueError(value)
            return float(value)
        return str(value)
    except (TypeError, ValueError):
        want = {bool: "true or false", tuple: f"{len(default) if isinstance(default, tuple) else 3} "
                "comma-separated numbers", int: "an integer", float: "a number", str: "a string"}
        kind = next(v for k, v in want.items() if isinstance(default, k))
        raise InputError(f"rct: option {name} = {value!r} invalid (allowed: {kind})") from None


@dataclass(frozen=True)
class OptionSpec:
    """One controller option for a CLI: name, default, help, allowed choices (empty: any value)."""

    name: str
    default: Any
    help: str
    choices: tuple[str, ...] = ()


def option_specs() -> list[OptionSpec]:
    out = []
    for f in _option_fields():
        default = f.default if f.default is not MISSING else None
        out.append(OptionSpec(f.name, default, f.metadata.get("help", ""), f.metadata.get("choices", ())))
    return out
