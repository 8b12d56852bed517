"""Discrete-time stability of one RCT channel as implemented (offline check, numpy; not the hot loop).

Model of every channel (eqs 14, 30, 34 linearised): the error is a double integrator driven by the
applied input under a zero-order hold, e'' = rho w (rho = true/nominal input gain; the paper assumes
0 < rho < 2), sampled at T = 1/rate. The controller samples e, e' at t_k and applies
w_k = -k_p e_k - k_d e'_k + v_k over [t_k, t_k+1) (plus optional samples of transport delay); v_k comes
from RCTFilter (both forms, exactly as rct_filter.py discretises them). The check is the spectral
radius of that closed loop, over a grid of rho. It reproduces the rules of thumb of NOTES.md for the
eq-16-like form ('error': ZOH g T < ~1.4, one sample of delay g T < ~0.76 at rho = 1); form 'rate'
tolerates more at rho <= 1 but less for rho > 2 (see the docstring of is_stable).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

N_RHO = 9
RECOMMEND_MARGIN = 0.8  # recommended g = margin * largest stable g


def loop_matrix(
    g: float, k_p: float, k_d: float, rate_hz: float, rho: float = 1.0, delay_steps: int = 0,
    form: str = "error", rct: bool = True,
) -> np.ndarray:
    """State transition of [e, e', W1, W2, R1, R2, w_{k-1}, ..., w_{k-d}] over one period."""
    t = 1.0 / rate_hz
    n = 6 + delay_steps
    eye = np.eye(n)
    a = math.exp(-g * t)
    b1, c21, b2 = 1.0 - a, g * t * a, 1.0 - a - g * t * a
    v = np.zeros(n)
    if rct:
        v = eye[3].copy()
        if form == "rate":
            v += -g * eye[4] + g * eye[5]
        else:
            v += -g * g * eye[0] + 2.0 * g * g * eye[4] - g * g * eye[5]
    x = eye[1] if form == "rate" else eye[0]
    w = -k_p * eye[0] - k_d * eye[1] + v  # input computed at t_k, as the filter sees it
    wp = w if delay_steps == 0 else eye[5 + delay_steps]  # input the plant gets
    m = np.zeros((n, n))
    m[0] = eye[0] + t * eye[1] + 0.5 * t * t * rho * wp
    m[1] = eye[1] + t * rho * wp
    m[2] = a * eye[2] + b1 * w
    m[3] = c21 * eye[2] + a * eye[3] + b2 * w
    m[4] = a * eye[4] + b1 * x
    m[5] = c21 * eye[4] + a * eye[5] + b2 * x
    for i in range(delay_steps):
        m[6 + i] = w if i == 0 else eye[5 + i]
    return m


def spectral_radius(
    g: float, k_p: float, k_d: float, rate_hz: float, rho: float = 1.0, delay_steps: int = 0,
    form: str = "error", rct: bool = True,
) -> float:
    """Largest |eigenvalue| of loop_matrix(...); < 1 means asymptotically stable."""
    m = loop_matrix(g, k_p, k_d, rate_hz, rho, delay_steps, form, rct)
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def _rhos(rho_range: tuple[float, float]) -> np.ndarray:
    lo, hi = rho_range
    return np.geomspace(lo, hi, N_RHO) if hi > lo else np.array([lo])


def worst_radius(
    g: float, k_p: float, k_d: float, rate_hz: float, rho_range: tuple[float, float] = (0.5, 2.0),
    delay_steps: int = 0, form: str = "error", rct: bool = True,
) -> float:
    """Largest spectral radius over the rho grid (one batched eigenvalue call)."""
    rhos = _rhos(rho_range)
    m1 = loop_matrix(g, k_p, k_d, rate_hz, 1.0, delay_steps, form, rct)
    m0 = loop_matrix(g, k_p, k_d, rate_hz, 0.0, delay_steps, form, rct)
    stack = m0[None, :, :] + rhos[:, None, None] * (m1 - m0)[None, :, :]  # linear in rho
    return float(np.max(np.abs(np.linalg.eigvals(stack))))


def is_stable(
    g: float, k_p: float, k_d: float, rate_hz: float, rho_range: tuple[float, float] = (0.5, 2.0),
    delay_steps: int = 0, form: str = "error", rct: bool = True,
) -> bool:
    """Stable for every rho in rho_range (log grid of N_RHO points including both ends)?

    Examples (k_p = 100, k_d = 20, rho in [0.5, 2]): g = 500 is stable at 1 kHz in both forms, unstable
    at 250 Hz in both (form 'error' already at rho = 1, form 'rate' at rho = 2). The stable set is not
    always an interval: form 'rate' at large g T turns into a deadbeat estimator that is stable again,
    so the searches below scan from the safe end instead of bisecting blindly."""
    return worst_radius(g, k_p, k_d, rate_hz, rho_range, delay_steps, form, rct) < 1.0 - 1e-9


def _last_ok(start: float, factor: float, stop: float, ok: Callable[[float], bool]) -> float | None:
    """Walk start, start*factor, ... towards stop while ok(); refine the first failure by bisection.
    Returns the last ok value (None if start already fails, stop if nothing fails)."""
    if not ok(start):
        return None
    x = start
    while (x < stop) if factor > 1.0 else (x > stop):
        nxt = x * factor
        nxt = min(nxt, stop) if factor > 1.0 else max(nxt, stop)
        if not ok(nxt):
            good, bad = x, nxt
            for _ in range(12):
                mid = math.sqrt(good * bad)
                good, bad = (mid, bad) if ok(mid) else (good, mid)
            return good
        x = nxt
    return stop


def max_stable_g(
    k_p: float, k_d: float, rate_hz: float, rho_range: tuple[float, float] = (0.5, 2.0),
    delay_steps: int = 0, form: str = "error", g_hi: float | None = None,
) -> float:
    """Largest g (rad/s) such that every g' in (0, g] is stable, up to g_hi (default 10 * rate); 0 if none."""
    def ok(g: float) -> bool:
        return is_stable(g, k_p, k_d, rate_hz, rho_range, delay_steps, form)

    hi = 10.0 * rate_hz if g_hi is None else g_hi
    g = _last_ok(1e-3 * rate_hz, 1.05, hi, ok)
    return 0.0 if g is None else g


def recommend_g(
    k_p: float, k_d: float, rate_hz: float, rho_range: tuple[float, float] = (0.5, 2.0),
    delay_steps: int = 0, form: str = "error",
) -> float:
    """RECOMMEND_MARGIN of max_stable_g (every smaller g is stable too); 0 if none is."""
    return RECOMMEND_MARGIN * max_stable_g(k_p, k_d, rate_hz, rho_range, delay_steps, form)


def min_rate_hz(
    g: float, k_p: float, k_d: float, rho_range: tuple[float, float] = (0.5, 2.0), delay_steps: int = 0,
    form: str = "error", rate_hi: float = 100_000.0,
) -> float | None:
    """Lowest control rate (Hz) such that g is stable at every rate from it up to rate_hi; None if not
    even at rate_hi."""
    def ok(r: float) -> bool:
        return is_stable(g, k_p, k_d, r, rho_range, delay_steps, form)

    return _last_ok(rate_hi, 1 / 1.05, 1.0, ok)


@dataclass(frozen=True)
class ChannelIssue:
    """A channel whose discretised loop is unstable at the requested rate."""

    channel: str  # e.g. "g_tau[x]"
    g: float
    recommended_g: float
    min_rate_hz: float | None

    def describe(self) -> str:
        rate = f"{self.min_rate_hz:.0f} Hz" if self.min_rate_hz is not None else "no rate"
        return f"{self.channel} = {self.g:g} (use <= {self.recommended_g:.0f}, or a control rate >= {rate})"


def check_channels(
    channels: list[tuple[str, float, float, float]], rate_hz: float, rho_range: tuple[float, float] = (0.5, 2.0),
    delay_steps: int = 0, form: str = "error", rct: bool = True,
) -> list[ChannelIssue]:
    """channels: (name, g, k_p, k_d). Returns the unstable ones with a recommended g and minimum rate."""
    issues = []
    for name, g, kp, kd in channels:
        if is_stable(g, kp, kd, rate_hz, rho_range, delay_steps, form, rct):
            continue
        if not rct:  # the PD loop alone is unstable: no g helps
            issues.append(ChannelIssue(name.replace("g_", "gains_"), g, 0.0, None))
            continue
        rec = recommend_g(kp, kd, rate_hz, rho_range, delay_steps, form)
        issues.append(ChannelIssue(name, g, rec, min_rate_hz(g, kp, kd, rho_range, delay_steps, form)))
    return issues
