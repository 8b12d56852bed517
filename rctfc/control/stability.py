"""Discrete-time stability of one RCT channel as implemented (offline check, numpy; not the hot loop).

Model of every channel (eqs 14, 30, 34 linearised): the error is a double integrator driven by the
applied input under a zero-order hold, e'' = rho w (rho = true/nominal input gain; the paper assumes
0 < rho < 2), sampled at T = 1/rate. The controller samples e, e' at t_k and applies
w_k = -k_p e_k - k_d e'_k + v_k over [t_k, t_k+1) (after `delay_steps` extra samples of transport
delay, if any); v_k comes from RCTFilter with the very coefficients the controller uses. The check is
the spectral radius of that closed loop over a log grid of rho.

Findings (k_p = 100, k_d = 20, rho in [0.5, 2]): form 'error' with the zero-order hold reproduces the
rules of thumb of docs/DESIGN.md#d9-rate-and-delay (g T < ~1.4 at rho = 1, < ~0.76 with one sample of delay) and needs
>= ~515 Hz for g = 500; it also has a slow closed-loop mode (~0.6 rad/s at 1 kHz) that the continuous
design does not have. A first-order hold on the measurement chain removes that mode and is stable
down to far lower rates (see RCTConfig.rct_hold).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rctfc.control.rct_filter import RCTFilter

N_RHO = 9
RECOMMEND_MARGIN = 0.8  # recommended g = margin * largest stable g
MAX_GT = 1.5  # g T above this is refused: the discretised filter is no longer Phi (see module docstring)


def input_gain_range(channel: str, u: float) -> tuple[float, float]:
    """True/nominal input-gain range of a channel when every parameter lies in nominal x [1 - u, 1 + u]
    independently: x/y/z position a_f f_T ~ k_fw / m; roll/pitch l k_fw / J; yaw k_fm k_fw / J_z (eqs 5, 12,
    25, 28). Two factors up, one down: [(1-u)^2/(1+u), (1+u)^2/(1-u)] (0.26..3.27 at 40 %), one over one
    for position [(1-u)/(1+u), (1+u)/(1-u)] (0.43..2.33)."""
    if channel.startswith("g_p"):
        return ((1.0 - u) / (1.0 + u), (1.0 + u) / (1.0 - u))
    return ((1.0 - u) ** 2 / (1.0 + u), (1.0 + u) ** 2 / (1.0 - u))


@dataclass(frozen=True)
class LoopModel:
    """How the channel is discretised and what it must tolerate."""

    form: str = "rate"  # RCTFilter form
    hold: str = "zoh"  # RCTFilter hold of the measurement chain
    rho_range: tuple[float, float] = (0.5, 2.0)  # true/nominal input gain to cover
    delay_steps: int = 0  # extra samples of transport delay
    rct: bool = True  # False: the PD loop alone (v = 0)
    phi: str = "paper"  # RCTFilter phi ('type2': a third stage on each chain)


def loop_matrix(g: float, k_p: float, k_d: float, rate_hz: float, rho: float, model: LoopModel) -> np.ndarray:
    """State transition of [e, e', W1, W2, R1, R2, w_{k-1}, ..., w_{k-d}] (then W3, R3 with phi 'type2') over
    one period."""
    t = 1.0 / rate_hz
    d = model.delay_steps
    type2 = model.phi == "type2"
    n = 6 + d + (2 if type2 else 0)
    eye = np.eye(n)
    f = RCTFilter(g, rate_hz, model.form, hold=model.hold, phi=model.phi)  # the coefficients the controller uses
    rate_form = model.form == "rate"
    v = np.zeros(n)
    if model.rct and type2:  # rct_filter.py: Phi w = 3 W2 - 2 W3, p Phi e' = g (3 R1 - 5 R2 + 2 R3), ...
        w3, r3 = eye[6 + d], eye[7 + d]
        v = 3.0 * eye[3] - 2.0 * w3
        if rate_form:
            v += -g * (3.0 * eye[4] - 5.0 * eye[5] + 2.0 * r3)
        else:
            v += -g * g * (3.0 * eye[0] - 8.0 * eye[4] + 7.0 * eye[5] - 2.0 * r3)
    elif model.rct:
        v = eye[3].copy()
        if rate_form:
            v += -g * eye[4] + g * eye[5]
        else:
            v += -g * g * eye[0] + 2.0 * g * g * eye[4] - g * g * eye[5]
    x = eye[1] if rate_form else eye[0]
    w = -k_p * eye[0] - k_d * eye[1] + v  # input computed at t_k, as the filter sees it
    wp = w if d == 0 else eye[5 + d]  # input the plant gets
    m = np.zeros((n, n))
    m[0] = eye[0] + t * eye[1] + 0.5 * t * t * rho * wp
    m[1] = eye[1] + t * rho * wp
    m[2] = f._a * eye[2] + f._b1 * w
    m[3] = f._c21 * eye[2] + f._a * eye[3] + f._b2 * w
    x_next = m[1] if rate_form else m[0]  # the measurement at k+1 (the first-order hold uses it)
    m[4] = f._a * eye[4] + f._m1 * x + f._n1 * x_next
    m[5] = f._c21 * eye[4] + f._a * eye[5] + f._m2 * x + f._n2 * x_next
    for i in range(d):
        m[6 + i] = w if i == 0 else eye[5 + i]
    if type2:  # the third stages (zero-order hold: the measurement of period k)
        m[6 + d] = f._c31 * eye[2] + f._c21 * eye[3] + f._a * eye[6 + d] + f._b3 * w
        m[7 + d] = f._c31 * eye[4] + f._c21 * eye[5] + f._a * eye[7 + d] + f._b3 * x
    return m


def worst_radius(g: float, k_p: float, k_d: float, rate_hz: float, model: LoopModel = LoopModel()) -> float:
    """Largest spectral radius over the rho grid (the matrix is affine in rho: one batched eig call)."""
    lo, hi = model.rho_range
    rhos = np.geomspace(lo, hi, N_RHO) if hi > lo else np.array([lo])
    m0 = loop_matrix(g, k_p, k_d, rate_hz, 0.0, model)
    m1 = loop_matrix(g, k_p, k_d, rate_hz, 1.0, model)
    stack = m0[None, :, :] + rhos[:, None, None] * (m1 - m0)[None, :, :]
    return float(np.max(np.abs(np.linalg.eigvals(stack))))


def is_stable(g: float, k_p: float, k_d: float, rate_hz: float, model: LoopModel = LoopModel()) -> bool:
    """Asymptotically stable for every rho of the grid, with g T <= MAX_GT? Without that bound the
    stable set was not an interval in the rate: at g T >> 1 (a = exp(-g T) ~ 0) the ZOH chains settle
    within one sample, so the filter is a one-sample-delayed estimate Delta_k ~ e''_{k-1} - w_{k-1} rather
    than Phi with bandwidth g, and that loop is stable again (the paper's g_tau = 500 passed at 100 and
    150 Hz, g T = 5 and 3.3, but not at 200 and 250 Hz, g T = 2.5 and 2). The bound refuses the
    degenerate regime, so the set of accepted rates is monotonic."""
    if model.rct and g / rate_hz > MAX_GT:
        return False
    return worst_radius(g, k_p, k_d, rate_hz, model) < 1.0 - 1e-9


def _last_ok(start: float, factor: float, stop: float, ok: Callable[[float], bool]) -> float | None:
    """Walk start, start*factor, ... towards stop while ok(); refine the first failure by bisection.
    Returns the last ok value (None if start already fails, stop if nothing fails)."""
    if not ok(start):
        return None
    x = start
    up = factor > 1.0
    while (x < stop) if up else (x > stop):
        nxt = min(x * factor, stop) if up else max(x * factor, stop)
        if not ok(nxt):
            good, bad = x, nxt
            for _ in range(12):
                mid = math.sqrt(good * bad)
                good, bad = (mid, bad) if ok(mid) else (good, mid)
            return good
        x = nxt
    return stop


def max_stable_g(k_p: float, k_d: float, rate_hz: float, model: LoopModel = LoopModel(),
                 g_hi: float | None = None) -> float:
    """Largest g (rad/s) such that every g' in (0, g] is stable, up to g_hi (default 10 * rate); 0 if none."""
    g = _last_ok(1e-3 * rate_hz, 1.05, 10.0 * rate_hz if g_hi is None else g_hi,
                 lambda g: is_stable(g, k_p, k_d, rate_hz, model))
    return 0.0 if g is None else g


def recommend_g(k_p: float, k_d: float, rate_hz: float, model: LoopModel = LoopModel()) -> float:
    """RECOMMEND_MARGIN of max_stable_g (every smaller g is stable too); 0 if none is."""
    return RECOMMEND_MARGIN * max_stable_g(k_p, k_d, rate_hz, model)


def min_rate_hz(g: float, k_p: float, k_d: float, model: LoopModel = LoopModel(),  # noqa: B008
                rate_hi: float = 100_000.0) -> float | None:
    """Lowest control rate (Hz) from which up to rate_hi g is stable at every rate; None if none."""
    return _last_ok(rate_hi, 1 / 1.05, 1.0, lambda r: is_stable(g, k_p, k_d, r, model))


@dataclass(frozen=True)
class ChannelIssue:
    """A channel whose discretised loop is unstable at the requested rate."""

    channel: str  # e.g. "g_tau[x]"
    g: float
    recommended_g: float
    min_rate_hz: float | None

    def describe(self) -> str:
        if self.recommended_g <= 0.0:
            return f"{self.channel} = {self.g:g}: no bandwidth is stable with these gains at this rate"
        rate = f"{self.min_rate_hz:.0f} Hz" if self.min_rate_hz is not None else "no rate"
        return f"{self.channel} = {self.g:g} (use <= {self.recommended_g:.0f}, or a control rate >= {rate})"


def check_channels(
    channels: list[tuple[str, float, float, float]], rate_hz: float, model: LoopModel = LoopModel()
) -> list[ChannelIssue]:
    """channels: (name, g, k_p, k_d). Returns the unstable ones with a recommended g and minimum rate."""
    issues = []
    for name, g, kp, kd in channels:
        if is_stable(g, kp, kd, rate_hz, model):
            continue
        if not model.rct:
            issues.append(ChannelIssue(name, g, 0.0, None))
            continue
        issues.append(ChannelIssue(name, g, recommend_g(kp, kd, rate_hz, model), min_rate_hz(g, kp, kd, model)))
    return issues
