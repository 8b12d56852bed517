"""Bandwidths chosen from the stated sensor specs: RCTConfig.tuning = 'auto' (issue 12).

A real controller knows its sensors' data sheet, not the plant. The stated specs are RCTConfig's
`sensor_*` options (the callers fill them from a scenario's `sensors` block, `stated_sensor_options`, or
`--set` gives them). With the default preset, `tuning='auto'` turns them into filter bandwidths; exact
sensing (all specs 0) and mocap-grade sensing leave every default as it is. Per control period T:

  (T1) velocity noise per sample, sigma_v (m/s): the stated white velocity noise, plus, for a velocity
       estimated from the position by the complementary filter w_e^2 s / (s^2 + sqrt2 w_e s + w_e^2)
       (sim.sensors.VelocityEstimator), its output noise sigma_p sqrt(T w_e^3 / (2 sqrt2)) (the integral
       of |H|^2 over white position noise of density sigma_p^2 T);
  (T2) in-band velocity noise sigma_b (m/s): the part of (T1) below W_BAND = 20 rad/s (the attitude
       loop's band, where no filter can remove it without slowing the position loop): white noise
       sigma_v sqrt(T W_BAND / pi), the estimator's share F(W_BAND / w_e) of its variance;
  (R1) k_d,x sigma_v > ACC_NOISE_MAX_M_S2 (the D term's white acceleration noise): low-pass e' and the
       position loop's outputs (u1, u_p1, u_p2) at W_VEL_RAD_S (vel_err_filter_rad_s, cmd_filter_rad_s);
  (R2) g_p,x = g_p,y = g_p,x * min(1, SIGMA_B_REF_M_S / sigma_b), at least G_P_MIN_RAD_S: the RCT filter's
       noise output p Phi e' grows with g, so the x/y compensator's bandwidth falls in proportion to the
       in-band velocity noise;
  (R3) k_d,roll sigma_w > ANG_ACC_NOISE_MAX_RAD_S2 (sigma_w: stated rate noise): low-pass e_w at
       W_RATE_RAD_S (rate_err_filter_rad_s; the RCT's input model carries the filter's lag);
  (R4) the specific-thrust estimate (rctfc/control/thrust_ratio.py) raises the tilt per unit of commanded
       acceleration by 1 / rho on a heavy plant (rho < 1), and with it the velocity noise that reaches q^r.
       Where R2 lowers g_p, R2 budgets for the heaviest plant of the stated uncertainty u
       (stability_uncertainty): g_p times rho_min = (1 - u) / (1 + u). Where R1 applies without R2 (white
       velocity noise above the band, filtered with lag), the estimate is off (thrust_estimator_rad_s = 0);
  (R5) R1's two low-passes sit inside the x/y loop and take its phase margin (xy_phase_margin_deg: the
       (s+2)^2 default over the nominal (s+10)^2 attitude loop has 34.5 deg, with both low-passes at 30
       rad/s 20.7 deg). Where R1 applies without R2, with the RCT on and the attitude loop offboard
       (stages 'all', swapped gain reading), the x/y position-error gain k_p (RCTConfig.pos_kd in the
       swapped reading) falls to the largest value whose margin is at least PM_MIN_DEG, and at most to
       half; k_d stays. Not with R2: the x/y compensator is then slow (g_p ~5) and the PD terms carry the
       disturbance (R5 cost paper_noisy 0.0167 -> 0.0201 m, its Monte Carlo median 0.0155 -> 0.0193 m, and
       saved none of its 7 lost plants); not with the RCT off (the PD terms carry it too). The margin's
       model leaves out the motor lag (about 4 deg at gusty's crossover), the soft start and the attitude
       filter.
The thresholds are set so that the rules switch on only where the default saturates (measured on the
shipped scenarios, docs/rct_controller.md "Targets"): paper, paper_delay, paper_lag (exact state) and
paper_mocap keep the defaults; paper_noisy gets R1-R3 with R4's g_p budget; gusty (white 2 cm/s velocity
noise) R1 with the estimate off, and R5 (x/y k_p 4 -> 2.253). PM_MIN_DEG was chosen on gusty's gust and
noise seeds 0-19 (in-process): k_p 4 loses 5 of 20, 3.06 (24.5 deg) 2, and 1.5-2.5 (31-27 deg) none;
over sweeps/gusty_seeds.yaml's 40 seeds R5 loses 1 (k_p 4: 3).
  (R6, round 9) xy_law 'auto' (the default) becomes 'lqg' where gusts are stated (wind_force_std_n > 0), the
       velocity is measured, the attitude loop runs offboard, the RCT is on and lqg_gain_id_s > 0
       (lqg_applies): the horizontal LQG designed for the identified roll/pitch gains (horizontal_lqg.py,
       L1-L5). Measured on gusty (docs/rct_controller.md, "Round 9"): 0.029 m against the cascade's 0.052 m
       on the shipped seed, 0 of 40 in-process gust and noise seeds lost (the cascade 0; of the sweep's 40,
       1), median 0.034 m (0.052 m). Elsewhere 'auto' is the cascade (RCTController), also with tuning=fixed.
  (R7, round 10) where R3 applies (the gyro noise through the roll D term clips the rotors of a weak
       plant now and then), the saturation backoff (saturation_backoff.py, B1) recovers over
       BACKOFF_RECOVER_NOISY_S instead of sat_backoff_recover_s's 1 s: a fast recovery raises the gains back
       into the noise that clipped them. Measured on the paper_noisy step-onset Monte Carlo: 1 s loses 2 of
       its weakest plants (runs 29, 32), 2 s none; 1 s elsewhere (the mocap sweep's worst flown 0.074 m at 2 s,
       0.035 m at 1 s).
  (R8, round 11) where the in-band velocity noise is above R2's reference (sigma_b > SIGMA_B_REF_M_S: R2
       slows the x/y compensators), they use the type-2 filter (RCTConfig.xy_phi = 'type2',
       rct_filter.py): at R2's g_p (5.4 rad/s in paper_noisy) the paper's Phi leaves 36 % of a 1 rad/s
       disturbance (about 2 w / g) to the PD terms, the type-2 Phi 9.7 % (about 3 (w / g)^2), at 2.6x the
       noise std (a low g_p keeps that small against the attitude loop's own). Measured on the paper_noisy
       step-onset Monte Carlo (docs/results/mc_step_paper_noisy): worst flown 0.166 -> 0.133 m, median
       0.0193 -> 0.0166 m, plants above 0.05 m 8 -> 2 (the two weakest, runs 32 and 29: 0.31 and 0.37 of the
       nominal roll/pitch authority x rotor room); the paper_noisy target flight 0.0168 -> 0.0135 m. Not
       with rct_hold = 'foh' (the type-2 chain has a zero-order hold only), nor where the constructor's
       stability check would refuse the type-2 loop in x or y (the autopilot attitude and rates outputs'
       g_p 35 with one sample of delay at 100 Hz, rctfc/node/output.py; the paper's Phi is stable there).
  (R9, round 13) where a sinusoidal horizontal disturbance is stated (disturbance_sine_rad_s > 0), the RCT is
       on, the cascade flies x/y and the frequency fits (internal_model.fits: w T <= 0.05 and the model's DC gain
       at most half the x/y k_p at the start-up scale): the x/y internal model at that frequency
       (xy_internal_model_rad_s; internal_model.py, M1-M3), and the x/y soft start (xy_soft_start, soft_start.py
       S3). The x/y RCT rejects a disturbance through the attitude loop and leaves (1 - T_att Phi) of it; the
       resonator removes that residual at the one frequency, where the noise is small. S3 only with the model:
       without it S3 was a wash on the stress Monte Carlos (round 12), and on gusty it costs a little (0.0290 ->
       0.0295 m; the 40 seeds' worst 0.0543 -> 0.0555 m).
  (R10, round 13) where R3 applies and the internal model is on (R9 or given): the saturation backoff's floor
       BACKOFF_FLOOR_NOISY instead of 0.25, so that the backoff keeps enough attitude bandwidth for the internal
       model to act through. Measured (R9, R10 and the x/y soft start S3) on the step-onset Monte Carlos
       (docs/rct_controller.md, round 13).
An option the caller set (RCTConfig.given: every name passed to from_options, also at its default value) is
left as set; the rules change only options nobody gave. The stated gust statistics
and motor lag (stated_options: wind_*, vehicle_motor_tau_s) change none of R1-R5, R7 and R8; R6 and the LQG are
designed from them.
"""

from __future__ import annotations

import cmath
import math
from typing import Any

W_BAND_RAD_S = 20.0
ACC_NOISE_MAX_M_S2 = 0.02
SIGMA_B_REF_M_S = 0.002
G_P_MIN_RAD_S = 5.0
W_VEL_RAD_S = 30.0
ANG_ACC_NOISE_MAX_RAD_S2 = 0.15
W_RATE_RAD_S = 100.0
PM_MIN_DEG = 28.0
BACKOFF_RECOVER_NOISY_S = 2.0
BACKOFF_FLOOR_NOISY = 0.45


def xy_phase_margin_deg(k_p: float, k_d: float, w_vel_rad_s: float, w_cmd_rad_s: float,
                        k_att_q: float, k_att_w: float) -> float:
    """(R5) Phase margin (deg, in (-180, 180]) of the nominal x/y loop L = (k_p + k_d s F_v) F_c A / s^2: the
    PD law on the error (k_p in 1/s^2, k_d in 1/s), F_v, F_c the first-order low-passes on e' and on the
    command (rad/s, 0 = none), A = K_q / (s^2 + K_w s + K_q) the nominal attitude loop with the gains on
    e_q (k_att_q, 1/s^2) and on e_w (k_att_w, 1/s) after the gain reading (the RCT makes each loop nominal;
    its x/y compensator acts beside it)."""
    def loop(w: float) -> complex:
        s = 1j * w
        f_v = w_vel_rad_s / (s + w_vel_rad_s) if w_vel_rad_s > 0.0 else 1.0
        f_c = w_cmd_rad_s / (s + w_cmd_rad_s) if w_cmd_rad_s > 0.0 else 1.0
        return (k_p + k_d * s * f_v) * f_c * k_att_q / (s * s + k_att_w * s + k_att_q) / (s * s)

    lo, hi = 1e-3, 1e3  # |L| falls through 1 once: bisect in log w
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if abs(loop(mid)) > 1.0 else (lo, mid)
    return math.degrees(cmath.phase(-loop(lo)))  # 180 deg + arg L, wrapped


def estimator_noise_m_s(pos_std_m: float, w_e_rad_s: float, rate_hz: float) -> float:
    """(T1) Output noise (m/s) of the velocity estimator of bandwidth w_e fed white position noise."""
    if pos_std_m <= 0.0 or w_e_rad_s <= 0.0:
        return 0.0
    return pos_std_m * math.sqrt(w_e_rad_s**3 / (rate_hz * 2.0 * math.sqrt(2.0)))


def _estimator_share(x: float, n: int = 200) -> float:
    """(T2) Share of the estimator's noise variance below x w_e: int_0^x u^2/(1+u^4) du / (pi / (2 sqrt2))."""
    h = x / n
    s = sum((u := (i + 0.5) * h) ** 2 / (1.0 + u**4) for i in range(n)) * h  # midpoint rule
    return min(1.0, s / (math.pi / (2.0 * math.sqrt(2.0))))


def velocity_noise(pos_std_m: float, vel_std_m_s: float, w_e_rad_s: float, rate_hz: float) -> tuple[float, float]:
    """(sigma_v, sigma_b) in m/s, (T1) and (T2). w_e = 0: the velocity is measured (vel_std_m_s, white)."""
    white = vel_std_m_s if w_e_rad_s <= 0.0 else 0.0
    est = estimator_noise_m_s(pos_std_m, w_e_rad_s, rate_hz)
    sigma_v = math.hypot(white, est)
    band2 = white * white * min(1.0, W_BAND_RAD_S / (math.pi * rate_hz))
    if est > 0.0:
        band2 += est * est * _estimator_share(W_BAND_RAD_S / w_e_rad_s)
    return sigma_v, math.sqrt(band2)


def auto_changes(cfg: Any, rate_hz: float) -> dict[str, Any]:
    """The option changes rules R1-R10 make for cfg (an RCTConfig) at rate_hz; {} when nothing applies."""
    from rctfc.control.rct_config import RCTConfig

    if cfg.tuning != "auto" or cfg.preset != "default":
        return {}
    d = RCTConfig()

    def free(name: str) -> bool:  # nobody gave it (RCTConfig.given) and it is at its default
        return name not in cfg.given and getattr(cfg, name) == getattr(d, name)

    sigma_v, sigma_b = velocity_noise(cfg.sensor_pos_std_m, cfg.sensor_vel_std_m_s, cfg.sensor_vel_estimator_rad_s,
                                      rate_hz)
    kp_pos, kd_pos = cfg.position_gains()
    kp_att, kd_att = cfg.attitude_gains()
    out: dict[str, Any] = {}
    r1 = kd_pos[0] * sigma_v > ACC_NOISE_MAX_M_S2
    r2 = sigma_b > SIGMA_B_REF_M_S
    if r1:
        if free("vel_err_filter_rad_s"):
            out["vel_err_filter_rad_s"] = W_VEL_RAD_S
        if free("cmd_filter_rad_s"):
            out["cmd_filter_rad_s"] = W_VEL_RAD_S
        if not r2 and free("thrust_estimator_rad_s"):  # R4
            out["thrust_estimator_rad_s"] = 0.0
    if r2 and free("g_p"):  # R2
        u = cfg.stability_uncertainty
        rho_min = (1.0 - u) / (1.0 + u) if cfg.thrust_estimator_rad_s > 0.0 else 1.0  # R4
        g = max(G_P_MIN_RAD_S, cfg.g_p[0] * SIGMA_B_REF_M_S / sigma_b * rho_min)
        out["g_p"] = (g, g, cfg.g_p[2])
    if r1 and not r2 and cfg.rct_enabled and cfg.stages == "all" and cfg.gain_reading == "swapped":  # R5
        if free("pos_kd"):  # pos_kd: the position-error gain in the swapped reading
            k = _r5_gain(kp_pos[0], kd_pos[0], out.get("vel_err_filter_rad_s", cfg.vel_err_filter_rad_s),
                         out.get("cmd_filter_rad_s", cfg.cmd_filter_rad_s), kp_att[0], kd_att[0])
            if k < kp_pos[0]:
                out["pos_kd"] = (k, k, cfg.pos_kd[2])
    if kd_att[0] * cfg.sensor_rate_std_rad_s > ANG_ACC_NOISE_MAX_RAD_S2:  # R3
        if free("rate_err_filter_rad_s"):
            out["rate_err_filter_rad_s"] = W_RATE_RAD_S
        backoff_runs = cfg.sat_backoff_floor < 1.0 and cfg.gains_scheduled()
        if backoff_runs and free("sat_backoff_recover_s"):  # R7
            out["sat_backoff_recover_s"] = BACKOFF_RECOVER_NOISY_S
    r6 = cfg.xy_law == "auto" and lqg_applies(cfg)
    if r6:  # R6 (else RCTController reads 'auto' as the cascade)
        out["xy_law"] = "lqg"
    cascade = not r6 and cfg.xy_law != "lqg"
    r9 = cfg.disturbance_sine_rad_s > 0.0 and cfg.rct_enabled and cascade
    s3 = cfg.xy_soft_start or free("xy_soft_start")
    if r9 and free("xy_internal_model_rad_s") and _model_fits(cfg, out, s3, rate_hz):  # R9
        out["xy_internal_model_rad_s"] = cfg.disturbance_sine_rad_s
        if free("xy_soft_start"):
            out["xy_soft_start"] = True
    model_on = out.get("xy_internal_model_rad_s", cfg.xy_internal_model_rad_s) > 0.0 and cascade
    r3 = kd_att[0] * cfg.sensor_rate_std_rad_s > ANG_ACC_NOISE_MAX_RAD_S2
    if r3 and model_on and cfg.gains_scheduled() and free("sat_backoff_floor"):  # R10
        out["sat_backoff_floor"] = BACKOFF_FLOOR_NOISY
    # R8 last: its stability guard checks the least gain scale with R10's floor (R8 needs R2, R5 needs no R2)
    if r2 and free("xy_phi") and cfg.rct_hold == "zoh" and _type2_stable(cfg, out, rate_hz):  # R8
        out["xy_phi"] = "type2"
    return out


def _model_fits(cfg: Any, out: dict[str, Any], s3: bool, rate_hz: float) -> bool:
    """(R9) The model at the stated frequency passes the constructor's own check (RCTConfig.internal_model_misfit)
    at the x/y gains R1-R7 leave, with S3 as it will fly."""
    from dataclasses import replace

    c = replace(cfg, xy_internal_model_rad_s=cfg.disturbance_sine_rad_s, xy_soft_start=s3,
                **{k: v for k, v in out.items() if k in ("pos_kd", "pos_kp")})
    return c.internal_model_misfit(rate_hz) is None


def _type2_stable(cfg: Any, out: dict[str, Any], rate_hz: float) -> bool:
    """(R8) The x and y channels with the type-2 filter at the g_p and gains R1-R7 leave, stable in the
    constructor's discretised check (stability.py: its input-gain range and delay, the gains at 1 and at the
    least scale the room schedule and the backoff fly)."""
    from dataclasses import replace

    from rctfc.control.stability import is_stable

    c = replace(cfg, xy_phi="type2",
                **{k: v for k, v in out.items() if k in ("g_p", "pos_kd", "pos_kp", "sat_backoff_floor")})
    kp, kd = c.position_gains()
    return all(is_stable(c.g_p[i], kp[i] * k * k, kd[i] * k, rate_hz, c.stability_model(f"g_p[{a}]", rate_hz))
               for i, a in enumerate("xy") for k in {1.0, c.least_gain_scale()})


def lqg_applies(cfg: Any) -> bool:
    """(R6) xy_law=auto flies the horizontal LQG with its identification (horizontal_lqg.py, L1-L5) where
    gusts are stated (wind_force_std_n > 0: the design has something to weigh), the velocity is measured
    (the filter takes its noise as white), the attitude loop runs offboard, the RCT is on and the
    identification is on; else the cascade."""
    return (cfg.wind_force_std_n > 0.0 and cfg.sensor_vel_estimator_rad_s == 0.0 and cfg.stages == "all"
            and cfg.rct_enabled and cfg.lqg_gain_id_s > 0.0)


def _r5_gain(k_p: float, k_d: float, w_vel_rad_s: float, w_cmd_rad_s: float, k_att_q: float,
             k_att_w: float) -> float:
    """(R5) The largest x/y k_p <= k_p with xy_phase_margin_deg >= PM_MIN_DEG (the margin falls as k_p rises),
    at least k_p / 2 (where even that falls short, k_p / 2: the most margin R5 may buy)."""
    def margin(k: float) -> float:
        return xy_phase_margin_deg(k, k_d, w_vel_rad_s, w_cmd_rad_s, k_att_q, k_att_w)

    if margin(k_p) >= PM_MIN_DEG:
        return k_p
    if margin(0.5 * k_p) < PM_MIN_DEG:
        return 0.5 * k_p
    lo, hi = 0.5 * k_p, k_p
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if margin(mid) >= PM_MIN_DEG else (lo, mid)
    return math.floor(lo * 1000.0) / 1000.0  # rounded down: the margin stays >= PM_MIN_DEG


def stated_disturbance_options(disturbance: Any) -> dict[str, float]:
    """RCTConfig's wind_* options from a scenario's disturbance block (sim.disturbance): the horizontal
    gust statistics a user would state (the larger of the x and y force gusts, of the roll and pitch
    torque gusts); disturbance_sine_rad_s where the horizontal sines (x, y force, roll, pitch torque) share
    one frequency (a periodic disturbance a user knows, as a rotor imbalance or a swell); nothing for other
    disturbance types (not statistics a controller could be told)."""
    out: dict[str, float] = {}
    sines = [a for a in (*disturbance.force[:2], *disturbance.torque[:2]) if a.type == "sine" and a.amplitude != 0.0]
    if sines and len({a.freq_rad_s for a in sines}) == 1 and sines[0].freq_rad_s > 0.0:
        out["disturbance_sine_rad_s"] = float(sines[0].freq_rad_s)
    for std_key, corr_key, axes in (("wind_force_std_n", "wind_force_corr_s", disturbance.force[:2]),
                                    ("wind_torque_std_n_m", "wind_torque_corr_s", disturbance.torque[:2])):
        gusts = [a for a in axes if a.type == "gust" and a.std > 0.0]
        if gusts:
            big = max(gusts, key=lambda a: a.std)
            out[std_key], out[corr_key] = float(big.std), float(big.corr_time_s)
    return out


def stated_options(sensors: Any, disturbance: Any, motor_tau_s: float = 0.0) -> dict[str, float]:
    """What the controller is told (the data sheets): stated_sensor_options, stated_disturbance_options
    and the motors' lag (vehicle_motor_tau_s)."""
    return {**stated_sensor_options(sensors), **stated_disturbance_options(disturbance),
            "vehicle_motor_tau_s": float(motor_tau_s)}


def stated_sensor_options(sensors: Any) -> dict[str, float]:
    """RCTConfig's sensor_* options from a scenario's sensor block (sim.sensors.SensorNoiseConfig): what the
    controller is told about its sensors (the data sheet), never the plant."""
    estimated = getattr(sensors, "vel_source", "measured") == "estimated"
    return {
        "sensor_pos_std_m": float(sensors.pos_std_m),
        "sensor_vel_std_m_s": 0.0 if estimated else float(sensors.vel_std_m_s),
        "sensor_vel_estimator_rad_s": float(sensors.estimator_bandwidth_rad_s) if estimated else 0.0,
        "sensor_rate_std_rad_s": float(sensors.rate_std_rad_s),
        "sensor_att_std_rad": float(sensors.att_std_rad),
    }
