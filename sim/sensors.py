"""Sensor and estimator model of the reported state: noise, bias, random walk, a velocity estimate.

Per channel c in (pos, vel, att, rate): reported = true + bias_c + walk_c(t) + white_c, where
    bias_c   is drawn once per flight, N(0, c_bias^2) per axis (e.g. a mocap calibration offset),
    walk_c   is a random walk, walk_{k+1} = walk_k + c_walk sqrt(T) N(0, 1) per axis (T = 1 / rate_hz),
    white_c  is N(0, c_std^2) per sample and axis.
Attitude errors are small body-frame rotations: q_reported = q (x) exp((bias + walk + white) / 2).

vel_source: 'measured' (default) reports the true velocity plus its own noise, as if measured
independently; 'estimated' reports the velocity of a complementary filter (VelocityEstimator) fed by the
reported position and an accelerometer (true acceleration + N(0, acc_std^2)), so the velocity noise
follows from the position noise and the filter's bandwidth, as from a real estimator. The state's age
(sensor latency and transport delay) is applied by sim.rig.Rig, not here.

Each random source has its own seeded stream, so that switching one feature on does not change the
others' samples (the white-noise stream is the one the scenario's seed always gave). No I/O.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, fields

from rctfc.quat import Vec3, qmul, qnormalize
from rctfc.types import VehicleState

VEL_SOURCES = ("measured", "estimated")
ZERO3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SensorNoiseConfig:
    """Standard deviations (0 = exact), bias and random-walk sizes of the reported state, SI units."""

    pos_std_m: float = 0.0
    vel_std_m_s: float = 0.0
    att_std_rad: float = 0.0  # per body axis, small rotation
    rate_std_rad_s: float = 0.0
    pos_bias_m: float = 0.0  # std of the per-flight constant bias, per axis
    att_bias_rad: float = 0.0
    rate_bias_rad_s: float = 0.0
    pos_walk_m_sqrt_s: float = 0.0  # random-walk density: std grows as walk sqrt(t)
    rate_walk_rad_s_sqrt_s: float = 0.0
    vel_source: str = "measured"  # or "estimated" (VelocityEstimator on the reported position)
    estimator_bandwidth_rad_s: float = 20.0  # natural frequency of the velocity estimator
    acc_std_m_s2: float = 0.0  # accelerometer white noise fed to the estimator
    latency_s: float = 0.0  # age of the measurement (applied by sim.rig.Rig with the transport delay)

    @property
    def is_zero(self) -> bool:
        return all(getattr(self, f.name) == 0.0 for f in fields(self) if f.name not in _NOT_NOISE) and (
            self.vel_source == "measured"
        )


_NOT_NOISE = ("vel_source", "estimator_bandwidth_rad_s", "latency_s")


class VelocityEstimator:
    """Complementary filter per axis (a steady-state Kalman filter of p'' = a with a position fix):

        p_hat' = v_hat + 2 zeta w (p_m - p_hat),   v_hat' = a_m + w^2 (p_m - p_hat),   zeta = 1/sqrt(2),

    discretised predict-then-correct per sample (prediction with the previous accelerometer sample, then
    the correction with gains k1 T, k2 T by the new fix), so v_hat is the estimate at the fix's time.
    Position noise reaches v_hat with gain about w (its bandwidth), the accelerometer noise with about 1/w.
    Starts at the first fix, at rest."""

    def __init__(self, bandwidth_rad_s: float, rate_hz: float) -> None:
        if not (bandwidth_rad_s > 0.0 and rate_hz > 0.0 and bandwidth_rad_s / rate_hz < 0.5):
            raise ValueError(f"estimator bandwidth {bandwidth_rad_s!r} rad/s must be in (0, rate/2 = {rate_hz / 2:g})")
        self._dt = dt = 1.0 / rate_hz
        self._k1 = math.sqrt(2.0) * bandwidth_rad_s * dt
        self._k2 = bandwidth_rad_s * bandwidth_rad_s * dt
        self.reset()

    def reset(self) -> None:
        self.pos: Vec3 | None = None
        self.vel: Vec3 = ZERO3
        self._acc: Vec3 = ZERO3

    def update(self, pos_m: Vec3, acc_m_s2: Vec3) -> Vec3:
        """One sample: reported position (m) and measured acceleration (m/s^2, NED) -> velocity (m/s)."""
        a = self._acc
        self._acc = acc_m_s2
        if self.pos is None:
            self.pos = pos_m
            return self.vel
        dt, k1, k2 = self._dt, self._k1, self._k2
        hdt = 0.5 * dt * dt
        p, v = self.pos, self.vel
        pp = (p[0] + dt * v[0] + hdt * a[0], p[1] + dt * v[1] + hdt * a[1], p[2] + dt * v[2] + hdt * a[2])
        vp = (v[0] + dt * a[0], v[1] + dt * a[1], v[2] + dt * a[2])
        r = (pos_m[0] - pp[0], pos_m[1] - pp[1], pos_m[2] - pp[2])
        self.pos = (pp[0] + k1 * r[0], pp[1] + k1 * r[1], pp[2] + k1 * r[2])
        self.vel = (vp[0] + k2 * r[0], vp[1] + k2 * r[1], vp[2] + k2 * r[2])
        return self.vel


def _gauss3(rng: random.Random, sd: float) -> Vec3:
    g = rng.gauss
    return (g(0.0, sd), g(0.0, sd), g(0.0, sd))


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _rotate_small(q, d: Vec3):
    ang = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    k = math.sin(0.5 * ang) / ang if ang > 1e-12 else 0.5
    return qnormalize(qmul(q, (math.cos(0.5 * ang), k * d[0], k * d[1], k * d[2])))


class SensorModel:
    """measure(true_state, accel) -> reported state, once per sample at rate_hz. Deterministic given the
    seed and the call sequence."""

    def __init__(self, config: SensorNoiseConfig = SensorNoiseConfig(), seed: int | str = 0,
                 rate_hz: float = 1000.0) -> None:
        for f in fields(config):
            if f.name != "vel_source" and not getattr(config, f.name) >= 0.0:
                raise ValueError(f"{f.name} must be >= 0")
        if config.vel_source not in VEL_SOURCES:
            raise ValueError(f"vel_source {config.vel_source!r} unknown (allowed: {', '.join(VEL_SOURCES)})")
        self.config = config
        self._exact = config.is_zero  # the config is frozen: decided once, not on every sample
        self._seed = seed
        self._sqrt_dt = math.sqrt(1.0 / rate_hz)
        self.estimator = (
            VelocityEstimator(config.estimator_bandwidth_rad_s, rate_hz) if config.vel_source == "estimated" else None
        )
        self.reset()

    def reset(self) -> None:
        c, seed = self.config, self._seed
        self._rng = random.Random(f"{seed}:sensors")
        self._walk_rng = random.Random(f"{seed}:sensors:walk")
        self._acc_rng = random.Random(f"{seed}:sensors:acc")
        bias = random.Random(f"{seed}:sensors:bias")
        self.pos_bias = _gauss3(bias, c.pos_bias_m) if c.pos_bias_m > 0.0 else ZERO3
        self.att_bias = _gauss3(bias, c.att_bias_rad) if c.att_bias_rad > 0.0 else ZERO3
        self.rate_bias = _gauss3(bias, c.rate_bias_rad_s) if c.rate_bias_rad_s > 0.0 else ZERO3
        self.pos_walk = self.rate_walk = ZERO3
        if self.estimator is not None:
            self.estimator.reset()

    def measure(self, s: VehicleState, accel_ned_m_s2: Vec3 = ZERO3) -> VehicleState:
        if self._exact:
            return s
        c = self.config
        g = self._rng.gauss
        pos, vel, quat, omega = s.pos_ned_m, s.vel_ned_m_s, s.quat, s.omega_frd_rad_s
        # white noise first, in the order (and from the stream) of the original white-only model
        if c.pos_std_m > 0.0:
            sd = c.pos_std_m
            pos = (pos[0] + g(0.0, sd), pos[1] + g(0.0, sd), pos[2] + g(0.0, sd))
        if c.vel_std_m_s > 0.0 and self.estimator is None:
            sd = c.vel_std_m_s
            vel = (vel[0] + g(0.0, sd), vel[1] + g(0.0, sd), vel[2] + g(0.0, sd))
        att = _gauss3(self._rng, c.att_std_rad) if c.att_std_rad > 0.0 else ZERO3
        if c.rate_std_rad_s > 0.0:
            sd = c.rate_std_rad_s
            omega = (omega[0] + g(0.0, sd), omega[1] + g(0.0, sd), omega[2] + g(0.0, sd))
        # bias and random walk
        if c.pos_walk_m_sqrt_s > 0.0:
            self.pos_walk = _add(self.pos_walk, _gauss3(self._walk_rng, c.pos_walk_m_sqrt_s * self._sqrt_dt))
        if c.rate_walk_rad_s_sqrt_s > 0.0:
            self.rate_walk = _add(self.rate_walk, _gauss3(self._walk_rng, c.rate_walk_rad_s_sqrt_s * self._sqrt_dt))
        pos = _add(pos, _add(self.pos_bias, self.pos_walk))
        omega = _add(omega, _add(self.rate_bias, self.rate_walk))
        att = _add(att, self.att_bias)
        if att != ZERO3:
            quat = _rotate_small(quat, att)
        if self.estimator is not None:
            acc = accel_ned_m_s2
            if c.acc_std_m_s2 > 0.0:
                acc = _add(acc, _gauss3(self._acc_rng, c.acc_std_m_s2))
            vel = self.estimator.update(pos, acc)
        return VehicleState(s.t_s, pos, vel, quat, omega)
