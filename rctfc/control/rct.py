"""The paper's robust trajectory tracking controller (RCT), composed from its stages (Figure 2):

    PositionControl (eqs 12-16, 25-27): u1, f_T first, then u_p1, u_p2
 -> DesiredAttitude (zero-yaw q^r, tilt limit) and DesiredRate (w_b^r, w_b^r')
 -> AttitudeControl (eqs 28-31): u2, u3, u4
 -> Mixer (inverse of eq 5, clipping) -> rotor commands c_i
 -> the applied (clipped) inputs go back to the RCT filters (anti-windup, see rct_filter.py).

Only nominal VehicleParams are known. One update() per control period 1/rate_hz; the RCT filters are
discretised exactly (ZOH) at that period, and the constructor refuses (or warns about) gains whose
discretised loop would be unstable at this rate (stability.py). Options: RCTConfig (rct_config.py);
the defaults and the experiments behind them are in docs/rct_controller.md. In short, each compensator
estimates the Delta of its own stage (x/y against the measured attitude, attitude from the measured
rates with a feed-forward w_b^r), which stays stable after steps and tilts; the literal eq (16) reading
(PAPER_EQ16_OPTIONS) tracks the paper's sine a little better but limit-cycles after a 10 cm step.
"""

from __future__ import annotations

import math
import threading
import warnings
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from rctfc.control.attitude import AttitudeControl
from rctfc.control.desired_attitude import DesiredAttitude, DesiredRate
from rctfc.control.gain_id import InputGainID
from rctfc.control.ground_hold import GroundHold
from rctfc.control.horizontal_lqg import (
    ID_MARGIN,
    IDENTIFIED_FALLBACK_FACTOR,
    HorizontalLQG,
    identified_design,
    nominal_models,
)
from rctfc.control.lqg_model import unstable_gains
from rctfc.control.mixer import Mixer
from rctfc.control.position import PositionControl
from rctfc.control.rct_config import RCTConfig
from rctfc.control.room_schedule import RoomSchedule
from rctfc.control.saturation_backoff import SaturationBackoff
from rctfc.control.soft_start import SoftStart
from rctfc.control.stability import ChannelIssue, check_channels
from rctfc.control.state_filter import AttitudeFilter, LowPass
from rctfc.control.tuning import auto_changes
from rctfc.errors import InputError
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams


class RCTController:
    """update(state, ref) -> ControlOutput; reset(). See the module docstring and RCTConfig."""

    name = "rct"

    def __init__(
        self, nominal: VehicleParams, rate_hz: float, config: RCTConfig | None = None, **options: Any
    ) -> None:
        cfg = RCTConfig.from_options(config, **options)
        try:
            rate = float(rate_hz)
        except (TypeError, ValueError):
            raise InputError(f"rct: rate_hz must be a number, got {rate_hz!r}") from None
        if not (math.isfinite(rate) and rate > 0.0):
            raise InputError(f"rct: rate_hz must be a finite number > 0 Hz, got {rate_hz!r}")
        self.auto_tuned = auto_changes(cfg, rate)  # tuning=auto: bandwidths from the stated sensor specs
        if self.auto_tuned:
            cfg = replace(cfg, **self.auto_tuned)
        if cfg.xy_law == "auto":  # R6 did not pick the LQG (or tuning=fixed, another preset): the cascade
            cfg = replace(cfg, xy_law="cascade")
        if cfg.xy_law == "lqg" and cfg.lqg_gain_id_s > 0.0 and cfg.lqg_gain_id_freq_rad_s > 0.5 * rate:
            raise InputError(f"rct: option lqg_gain_id_freq_rad_s = {cfg.lqg_gain_id_freq_rad_s:g} invalid at "
                             f"{rate:g} Hz (allowed: <= {0.5 * rate:g} rad/s, half the control rate in rad/s, for "
                             "the band-pass to hold)")
        self.config = cfg
        self.nominal = nominal
        self.rate_hz = rate
        pkp, pkd = cfg.position_gains()
        akp, akd = cfg.attitude_gains()
        self.stability_issues = self._check_stability(cfg, rate)
        self.lqg_issues: list[str] = []  # xy_law=lqg: the (axis, rho) pairs its check found unstable
        self.position = PositionControl(
            nominal, rate, pkp, pkd, cfg.g_p, form=cfg.rct_form, hold=cfg.rct_hold,
            rct_enabled=cfg.rct_enabled, gravity_ff=cfg.gravity_ff, acc_ff=cfg.acc_ff, r33_floor=cfg.r33_floor,
            xy_model=cfg.xy_model, xy_phi=cfg.xy_phi,
        )
        self.desired = DesiredAttitude(math.radians(cfg.tilt_max_deg))
        self.desired_rate = DesiredRate(cfg.ref_rate, rate, cfg.ref_rate_tau_s, nominal.g_m_s2)
        self.attitude = AttitudeControl(
            nominal, rate, akp, akd, cfg.g_tau, form=cfg.rct_form, hold=cfg.rct_hold,
            rct_enabled=cfg.rct_enabled, gyro_ff=cfg.gyro_ff,
        )
        self._att_gains = (akp, akd)
        self._pos_gains = (pkp, pkd)
        # with the RCT off (the paper's comparison) there is no fast x/y compensator to saturate the start
        k0 = cfg.att_soft_start_scale if cfg.rct_enabled else 1.0
        self.soft_start = SoftStart(rate, k0, cfg.att_soft_start_s, cfg.att_soft_start_ramp_s)
        # (S3) only where the attitude loop is ours (stages=all): an autopilot's attitude loop has no soft start
        self._xy_soft = cfg.xy_soft_start and self.soft_start.enabled and cfg.stages == "all"
        if self._xy_soft:
            self._set_xy_gains(1.0)
        self.mixer = Mixer(nominal, cfg.mixer)
        # H1-H3, for the cascade wherever it flies (with xy_law=lqg: the take-off and the identification);
        # off with the RCT off (the paper's comparison, as the soft start) and with the autopilot's attitude loop
        w_room = cfg.room_schedule_rad_s if cfg.gains_scheduled() else 0.0
        self.room = RoomSchedule(nominal, rate, w_room, cfg.room_schedule_floor)
        # B1-B2, where the room schedule runs: the cascade slows while the rotors clip
        s_min = cfg.sat_backoff_floor if cfg.gains_scheduled() else 1.0
        self.backoff = SaturationBackoff(rate, s_min, cfg.sat_backoff_drop_s, cfg.sat_backoff_recover_s)
        self._scheduled = self.room.enabled or self.backoff.enabled
        # xy_law=lqg: the roll/pitch gain identified at the start, the LQG designed for it (gain_id.py, L4-L5)
        id_s = cfg.lqg_gain_id_s if cfg.xy_law == "lqg" else 0.0
        self.gain_id = InputGainID(rate, id_s, cfg.lqg_gain_id_amp_rad_s2, cfg.lqg_gain_id_freq_rad_s,
                                   cfg.vehicle_motor_tau_s)
        self._x_applied = (0.0, 0.0)
        self._lqg_job: Future | None = None
        self._lqg_wait = 0
        self._lqg_engaged = cfg.xy_law == "lqg" and not self.gain_id.enabled
        self.lqg_engage_issue: str | None = None  # why the identified LQG was not engaged (the cascade flies)
        self.ground = GroundHold(rate)
        self._rct_on = cfg.rct_enabled
        self._held = False
        self._held_cycles = 0  # control cycles held since the reset (estimates: ground_hold_s)
        self.att_filter = AttitudeFilter(rate, cfg.att_filter_rad_s)
        self.cmd_filter = LowPass(cfg.cmd_filter_rad_s, rate)
        delay = round(cfg.model_delay_s * rate)
        self.position.set_rate_filter(cfg.vel_err_filter_rad_s)
        self.position.set_input_model(delay, (cfg.model_motor_tau_s, _lag_s(cfg.vel_err_filter_rad_s)))
        self.position.set_rate_estimator(cfg.vel_err_estimator_rad_s)
        why = cfg.internal_model_misfit(rate)
        if why:
            raise InputError(f"rct: option xy_internal_model_rad_s = {cfg.xy_internal_model_rad_s!r} invalid: {why}")
        self.position.set_internal_model(cfg.xy_internal_model_rad_s, cfg.xy_internal_model_gain,
                                         math.radians(cfg.xy_internal_model_phase_deg))
        self.position.set_thrust_estimator(cfg.thrust_estimator_rad_s)
        self.attitude.set_rate_estimator(cfg.rate_err_estimator_rad_s)
        self.attitude.set_rate_filter(cfg.rate_err_filter_rad_s)
        self.attitude.set_input_model(delay, (cfg.model_motor_tau_s, _lag_s(cfg.rate_err_filter_rad_s)))
        self.lqg: HorizontalLQG | None = None  # xy_law=lqg: x/y and roll/pitch together (horizontal_lqg.py)
        if cfg.xy_law == "lqg":
            self.lqg = HorizontalLQG(nominal_models(
                nominal, rate, pos_std_m=cfg.sensor_pos_std_m, vel_std_m_s=cfg.sensor_vel_std_m_s,
                att_std_rad=cfg.sensor_att_std_rad, rate_std_rad_s=cfg.sensor_rate_std_rad_s,
                force_std_n=cfg.wind_force_std_n, force_corr_s=cfg.wind_force_corr_s,
                torque_std_n_m=cfg.wind_torque_std_n_m, torque_corr_s=cfg.wind_torque_corr_s,
                motor_tau_s=cfg.vehicle_motor_tau_s), cfg.lqg_penalty)
            self._lqg_nominal = self.lqg.models
            if not self.gain_id.enabled:  # with the identification the nominal design is never flown
                self.lqg_issues = self._check_lqg(cfg, self.lqg)

    @staticmethod
    def _check_stability(cfg: RCTConfig, rate: float) -> list[ChannelIssue]:
        """Each channel's discretised loop (stability.py) over its input-gain range (cfg.stability_gain_range:
        stability_rho if given, else from stability_uncertainty) and delay (cfg.stability_delay)."""
        pkp, pkd = cfg.position_gains()
        akp, akd = cfg.attitude_gains()
        # the LQG replaces the x/y and roll/pitch channels, from the release on, unless the cascade flies the
        # identification first (L4)
        axes = "z" if cfg.xy_law == "lqg" and cfg.lqg_gain_id_s == 0.0 else "xyz"
        chans = [(f"g_p[{a}]", cfg.g_p[i], pkp[i], pkd[i]) for i, a in enumerate("xyz") if a in axes]
        if cfg.stages == "all":  # with 'position' the autopilot's attitude loop replaces eqs 28-31
            chans += [(f"g_tau[{a}]", cfg.g_tau[i], akp[i], akd[i]) for i, a in enumerate("xyz") if a in axes]
        k_low = cfg.least_gain_scale()
        if k_low < 1.0:  # (H3, B2) the room schedule and the saturation backoff fly these gains down to k_low
            low = [(f"{n} (gains x{k_low:g}: room_schedule_floor x sat_backoff_floor; or raise those)", g,
                    kp * k_low * k_low, kd * k_low)
                   for n, g, kp, kd in chans if n[-2] in "xy" or n.startswith("g_tau")]
            chans += low
        delay = cfg.stability_delay(rate)
        issues: list[ChannelIssue] = []
        ranges = []
        for ch in chans:
            model = cfg.stability_model(ch[0], rate)
            ranges.append(model.rho_range)
            issues += check_channels([ch], rate, model)
        if issues:
            lo, hi = min(r[0] for r in ranges), max(r[1] for r in ranges)
            msg = (
                f"rct: discretised loop unstable at {rate:g} Hz (form {cfg.rct_form}, hold {cfg.rct_hold}, "
                + (f"x/y phi {cfg.xy_phi}, " if cfg.xy_phi != "paper" else "")
                + f"true/nominal gain {lo:.3g}..{hi:.3g}, delay {delay} samples): "
                + "; ".join(i.describe() for i in issues)
                + " (option on_unstable=warn flies anyway)"
            )
            if cfg.on_unstable == "error":
                raise InputError(msg)
            warnings.warn(msg, RuntimeWarning, stacklevel=3)
        return issues

    @staticmethod
    def _check_lqg(cfg: RCTConfig, lqg: HorizontalLQG) -> list[str]:
        """xy_law=lqg: the horizontal loop (nominal estimator, true plant driven by rho x the command) with
        its law and its saturation fallback (horizontal_lqg.py L2) stable over the roll/pitch input-gain
        range the cascade's g_tau channels are checked for. Continuous time, without transport delay (the
        LQG's model has none)."""
        fixed = cfg.stability_rho != (0.0, 0.0)
        lo, hi = cfg.stability_gain_range("g_tau[x]")
        rhos = np.geomspace(lo, hi, 25)
        bad, unstable = [], set()
        for axis, m, lam, k_lo in zip("xy", lqg.models, lqg.penalties, lqg.fallback_k, strict=True):
            worst = sorted(set(unstable_gains(m, lam, rhos)) | set(unstable_gains(m, lam, rhos, k_lo[None, :])))
            bad += [f"{axis} at {rho:.2f}" for rho in worst]
            unstable |= set(worst)
        if bad:
            source = (f"stability_rho {lo:g}, {hi:g}" if fixed
                      else f"stability_uncertainty {cfg.stability_uncertainty:g}")
            stable = [float(r) for r in rhos if float(r) not in unstable]
            if stable and max(unstable) < min(stable):  # only the low gains: the range is too wide
                advice = (f"it takes gains from {min(stable):.2f} up: state "
                          + ("a higher lower bound" if fixed else "a smaller stability_uncertainty, e.g. 0.2"))
            else:
                advice = "check the stated sensor, wind and motor specs and lqg_penalty"
            msg = (f"rct: xy_law=lqg: the horizontal LQG loop is unstable over the true/nominal roll/pitch gain "
                   f"{lo:.3g}..{hi:.3g} (from {source}): axis " + ", ".join(bad[:4])
                   + (", ..." if len(bad) > 4 else "") + f" ({advice}; on_unstable=warn flies anyway)")
            if cfg.on_unstable == "error":
                raise InputError(msg)
            warnings.warn(msg, RuntimeWarning, stacklevel=3)
        return bad

    # ---------------------------------------------------------------------------------- setters
    def set_rct_enabled(self, enabled: bool) -> None:
        """Robust compensators on/off (the paper's comparison); switching on starts them fresh."""
        self._rct_on = bool(enabled)
        self.position.filters[2].set_enabled(enabled)
        self._apply_hold()

    def set_landed(self, landed: bool) -> None:
        """The land detector's report (ground_hold.py, G1-G2): on the ground the attitude and x/y
        compensators and the specific-thrust estimate are held."""
        self.ground.set_landed(landed)

    def _apply_hold(self) -> None:
        on = self._rct_on and not self._held
        for f in (*self.attitude.filters, *self.position.filters[:2]):
            f.set_enabled(on)
        self.position.thrust_ratio.held = self._held
        self.position.internal_model.set_held(self._held)

    def reset(self) -> None:
        self._held_cycles = 0
        self.ground.reset()
        if self._held:
            self._held = False
            self._apply_hold()
        self.att_filter.reset()
        self.cmd_filter.reset()
        self.position.reset()
        self.desired.reset()
        self.desired_rate.reset()
        self.attitude.reset()
        self.mixer.reset()
        self.soft_start.reset()
        self.room.reset()
        self.backoff.reset()
        self.gain_id.reset()
        self._x_applied = (0.0, 0.0)
        if self.gain_id.enabled:  # back to the nominal models until the next identification
            self.attitude.set_input_gain_scale(1.0, 1.0)
            if self._lqg_job is not None:
                self._lqg_job.cancel()
            self._lqg_job, self._lqg_engaged, self.lqg_engage_issue = None, False, None
            self.lqg.set_models(self._lqg_nominal, self.config.lqg_penalty)
        if self._scheduled:
            self.position.set_gains(*self._pos_gains)
            self.attitude.set_gains(*self._att_gains)
        if self._xy_soft:  # (S3) from the first cycle
            self._set_xy_gains(1.0)
        if self.lqg is not None:
            self.lqg.reset()

    def estimates(self) -> dict[str, float]:
        """What the controller has learned (run.json `controller_estimates`): the specific-thrust ratio rho
        (true/nominal k_fw/m, thrust_ratio.py; 1 while its estimate is off) and its bandwidth, and the seconds
        since the reset that the ground hold (ground_hold.py) held the compensators, and the room schedule's
        bandwidth scale k and hover estimate h (w^2 per rotor, rad^2/s^2; room_schedule.py); with xy_law=lqg's
        identification the identified roll and pitch gains and whether the LQG flies (1) or the cascade (0)."""
        tr = self.position.thrust_ratio
        return {"thrust_ratio_rho": tr.rho, "thrust_estimator_rad_s": tr.w_rad_s,
                "ground_hold_s": self._held_cycles / self.rate_hz,
                "room_scale_k": float(self.room.k), "room_hover_w2_rad2_s2": float(self.room.h),
                "sat_backoff_s_least": float(self.backoff.s_least),
                **({"lqg_gain_id_rho_roll": self.gain_id.rho[0], "lqg_gain_id_rho_pitch": self.gain_id.rho[1],
                    "lqg_engaged": float(self._lqg_engaged)} if self.gain_id.enabled else {})}

    def _collect_lqg(self) -> None:
        """The design job's result (it blocks if the design is not done: a fixed cycle, deterministic); a
        failed design leaves the cascade flying, with the reason."""
        job, self._lqg_job = self._lqg_job, None
        try:
            result = job.result()
        except Exception as e:  # noqa: BLE001 (numpy's LinAlgError, a pool shut down): never into the loop
            self.lqg_engage_issue = (f"xy_law=lqg: the identified design failed ({type(e).__name__}: {e}); "
                                     "the cascade flies on")
            warnings.warn(self.lqg_engage_issue, RuntimeWarning, stacklevel=3)
            return
        self._engage_lqg(result)

    def _engage_lqg(self, job: tuple) -> None:
        """(L5) The identified design, if the identification is valid and the design's loop is stable over
        the identification's error: the LQG flies from the next cycle (fresh estimates), with eq (29)'s model
        at the identified gain; else the cascade flies on."""
        models, issues, (rho_roll, rho_pitch), designs = job
        if not self.gain_id.valid:
            issues = ["the identification saw too little of its dither or read a gain at its clamp"] + issues
        if issues:
            self.lqg_engage_issue = (f"xy_law=lqg: the LQG for the identified roll/pitch gain {rho_roll:.2f} / "
                                     f"{rho_pitch:.2f} is not flown ({', '.join(issues[:4])}; its design must be "
                                     f"stable within x{1 / ID_MARGIN:.2f}..{ID_MARGIN:.2f} of it); the cascade "
                                     "flies on")
            warnings.warn(self.lqg_engage_issue, RuntimeWarning, stacklevel=3)
            return
        self.lqg.set_models(models, self.config.lqg_penalty, IDENTIFIED_FALLBACK_FACTOR, designs)
        self.lqg.reset()
        self.attitude.set_input_gain_scale(rho_roll, rho_pitch)
        self._lqg_engaged = True

    def _schedule_gains(self, u1_applied: float, saturated: bool) -> None:
        """(H1-H3) and (B1-B2) for the next cycle: x/y position and attitude gains scaled by the room schedule's
        k times the saturation backoff's s."""
        rs, bo = self.room, self.backoff
        k_old = rs.k * bo.s
        if rs.enabled:
            rs.update_one(u1_applied)
        # at s = 1 without clipping (B1) leaves s at 1 exactly; after a clip the recovery's rounding settles s a
        # few 1e-14 below 1, so the skip holds until the first clip
        if bo.enabled and (saturated or bo.s < 1.0):
            bo.update_one(saturated)
        k = rs.k * bo.s
        if k == k_old:
            return
        self._set_xy_gains(k)
        self.attitude.set_gains(*RoomSchedule.attitude_gains(*self._att_gains, k, self.soft_start))

    def _set_xy_gains(self, k: float) -> None:
        """(H3, B2) the x/y position gains at the schedules' scale k, times the soft start's k with S3."""
        k_xy = k * self.soft_start.k if self._xy_soft else k
        self.position.set_gains(*RoomSchedule.position_gains(*self._pos_gains, k_xy))

    # ----------------------------------------------------------------------------------- update
    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
        raw = state
        state = self.att_filter.update(state)
        q = state.quat
        if self.ground.update(state.pos_ned_m[2]) != self._held:  # (G1, G2)
            self._held = not self._held
            self._apply_hold()
        if self._held:
            self._held_cycles += 1
        pos = self.position
        u1, f_t, up1, up2 = pos.update(state.pos_ned_m, state.vel_ned_m_s, q, ref)
        if self.cmd_filter.w_rad_s > 0.0:
            u1, up1, up2 = self.cmd_filter.update(u1, up1, up2)
        des = self.desired
        q_r = des.update(up1, up2)
        w_r, w_r_dot = self.desired_rate.update(q_r, ref.acc, ref.jerk, ref.snap)
        att = self.attitude
        ss = self.soft_start
        if ss.enabled and ss.k < 1.0:
            ss.update()
            att.set_gains(*RoomSchedule.attitude_gains(*self._att_gains, self.room.k * self.backoff.s, ss))
            if self._xy_soft:  # (S3), for the next cycle
                self._set_xy_gains(self.room.k * self.backoff.s)
        u2, u3, u4 = att.update(q, state.omega_frd_rad_s, q_r, w_r, w_r_dot)
        lqg = self.lqg if self.lqg is not None and not self._held and self._lqg_engaged else None
        if lqg is not None:  # on the unfiltered state: its Kalman filter does the filtering
            wx_dot, wy_dot = lqg.command(raw.quat, raw.omega_frd_rad_s, raw.pos_ned_m, raw.vel_ned_m_s, ref)
            a = att.input_gains
            u2, u3 = wx_dot * (1.0 / a[0]), wy_dot * (1.0 / a[1])  # as eq (29) scales: by the inverse
        gid = self.gain_id
        if not gid.done and not self._held:  # xy_law=lqg: (I1) the dither on the cascade's command, (I2)
            d_x, d_y = gid.update(raw.omega_frd_rad_s[0], raw.omega_frd_rad_s[1], *self._x_applied)
            a = att.input_gains
            u2, u3 = u2 + d_x / a[0], u3 + d_y / a[1]
            if gid.done:
                self._lqg_job = _identified_lqg_job(self.lqg, gid.rho, self.room.room_ratio(), self.config)
                self._lqg_wait = round(LQG_DESIGN_WAIT_S * self.rate_hz)
        elif self._lqg_job is not None and not self._held:
            self._lqg_wait -= 1
            if self._lqg_wait <= 0:
                self._collect_lqg()
        mix = self.mixer
        c = mix.update(u1, u2, u3, u4)
        ua = mix.applied
        pos.set_applied(ua[0], des.up1, des.up2)
        att.set_applied(ua[1], ua[2], ua[3])
        if not gid.done:  # (I2) reads last cycle's applied nominal angular accelerations
            a = att.input_gains
            self._x_applied = (a[0] * ua[1], a[1] * ua[2])
        if self._scheduled and not self._held:
            self._schedule_gains(ua[0], mix.saturated)
        if lqg is not None:
            a = att.input_gains
            lqg.command_applied(a[0] * ua[1], a[1] * ua[2], mix.saturated)  # (L3) what the clipped rotors give
        elif self.lqg is not None:  # held on the ground: the LQG starts afresh at the release
            self.lqg.reset()
        eq, va, vp = att.e_q, att.v, pos.v
        extra = {
            "e_q_x": eq[0], "e_q_y": eq[1], "e_q_z": eq[2],
            "v_p_x": vp[0], "v_p_y": vp[1], "v_p_z": vp[2],
            "v_a_x": va[0], "v_a_y": va[1], "v_a_z": va[2],
            "f_t_n": f_t, "tilt_limited": 1.0 if des.limited else 0.0,
            "sat_count": float(mix.saturation_count),
        }
        return ControlOutput(c, mix.saturated, f_t, q_r, extra)


LQG_DESIGN_WAIT_S = 0.2  # (L5) the design runs beside the loop; the LQG engages this long after the window
_DESIGNER: ThreadPoolExecutor | None = None
_DESIGNER_LOCK = threading.Lock()


def _identified_lqg_job(lqg: HorizontalLQG, rho: list[float], room_ratio: float, cfg: RCTConfig) -> Future:
    """(L4) The LQG's models with the identified authority, designed off the control thread (a design takes
    about 50 ms); the controller collects it LQG_DESIGN_WAIT_S later, at a fixed cycle, so a lockstep flight
    stays deterministic."""
    global _DESIGNER
    with _DESIGNER_LOCK:
        if _DESIGNER is None:
            _DESIGNER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rctfc-lqg-design")
        designer = _DESIGNER
    try:
        return designer.submit(identified_design, lqg.models, (rho[0], rho[1]), room_ratio, cfg.lqg_penalty)
    except RuntimeError as e:  # the pool is shut down (interpreter exit): the collection reports it
        failed: Future = Future()
        failed.set_exception(e)
        return failed


def _lag_s(w_rad_s: float) -> float:
    """Time constant (s) of a first-order low-pass of bandwidth w (0 = none)."""
    return 1.0 / w_rad_s if w_rad_s > 0.0 else 0.0
