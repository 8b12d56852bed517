"""Minimum-snap polynomial through waypoints (offline, numpy), sampled in plain floats.

Minimising the integral of |d^4 p / dt^4|^2 through fixed waypoints with fixed leg durations gives, per
axis, one degree-7 polynomial per leg, continuous up to the 6th derivative at interior waypoints (the
Euler-Lagrange condition of the problem: p^(8) = 0 on each leg). With the start and the end at rest
(velocity, acceleration and jerk zero) the conditions form a square linear system of 8 n equations for
the 8 n coefficients of n legs, solved here once for the three axes.
"""

from __future__ import annotations

from math import factorial

import numpy as np

from rctfc.quat import Vec3

DEGREE = 7
N_COEF = DEGREE + 1

# Coefficients of one leg: per axis, per derivative order 0..4, the tau-power coefficients.
LegCoefs = tuple[tuple[tuple[float, ...], ...], ...]


def _basis_row(s: float, order: int) -> np.ndarray:
    """d^order/ds^order of [1, s, s^2, ..., s^7] at s."""
    row = np.zeros(N_COEF)
    for k in range(order, N_COEF):
        row[k] = factorial(k) / factorial(k - order) * s ** (k - order)
    return row


def solve_min_snap(points: list[Vec3], durations_s: list[float]) -> list[np.ndarray]:
    """Coefficients per leg, shape (8, 3): p_i(tau) = sum_k c[k] tau^k for tau in [0, T_i], NED metres.

    points: n + 1 waypoints (NED, m); durations_s: n leg durations (s), all > 0.
    The trajectory starts and ends at rest (velocity, acceleration and jerk zero).
    """
    n = len(durations_s)
    if len(points) != n + 1 or n < 1:
        raise ValueError("need len(points) == len(durations_s) + 1 >= 2")
    # Unknowns a_i,k in normalised time s = tau / T_i (better conditioned); d^m/dtau^m = T_i^-m d^m/ds^m.
    size = N_COEF * n
    a = np.zeros((size, size))
    b = np.zeros((size, 3))
    row = 0
    pts = np.asarray(points, dtype=float)
    for i in range(n):
        cols = slice(N_COEF * i, N_COEF * (i + 1))
        a[row, cols] = _basis_row(0.0, 0)
        b[row] = pts[i]
        a[row + 1, cols] = _basis_row(1.0, 0)
        b[row + 1] = pts[i + 1]
        row += 2
    t_first, t_last = durations_s[0], durations_s[-1]
    for m in (1, 2, 3):  # rest at both ends
        a[row, 0:N_COEF] = _basis_row(0.0, m) / t_first**m
        a[row + 1, N_COEF * (n - 1) :] = _basis_row(1.0, m) / t_last**m
        row += 2
    for j in range(1, n):  # interior waypoints: derivatives 1..6 continuous
        t_prev, t_next = durations_s[j - 1], durations_s[j]
        for m in range(1, 7):
            a[row, N_COEF * (j - 1) : N_COEF * j] = _basis_row(1.0, m) / t_prev**m
            a[row, N_COEF * j : N_COEF * (j + 1)] = -_basis_row(0.0, m) / t_next**m
            row += 1
    assert row == size
    sol = np.linalg.solve(a, b)
    out = []
    for i in range(n):
        scale = np.array([durations_s[i] ** -k for k in range(N_COEF)])[:, None]
        out.append(sol[N_COEF * i : N_COEF * (i + 1)] * scale)
    return out


def leg_coefficients(c: np.ndarray) -> LegCoefs:
    """Plain-float coefficient tuples of a leg (c shape (8, 3)): [axis][order] -> powers of tau."""
    axes = []
    for ax in range(3):
        poly = [float(v) for v in c[:, ax]]
        orders = []
        for _ in range(5):
            orders.append(tuple(poly))
            poly = [k * poly[k] for k in range(1, len(poly))]
        axes.append(tuple(orders))
    return tuple(axes)


def snap_cost(coefs: list[np.ndarray], durations_s: list[float]) -> float:
    """Integral of |snap|^2 over the whole trajectory (m^2 s^-7), by exact polynomial integration."""
    total = 0.0
    for c, t in zip(coefs, durations_s, strict=True):
        for ax in range(3):
            p = np.polynomial.Polynomial(c[:, ax]).deriv(4)
            total += float((p * p).integ()(t))
    return total


def leg_deviation(c: np.ndarray, duration_s: float, a: Vec3, b: Vec3, n: int = 64) -> float:
    """Largest distance (m) of a leg's polynomial (c shape (8, 3)) from the straight segment a-b."""
    t = np.linspace(0.0, duration_s, n)
    p = np.polynomial.polynomial.polyval(t, c).T  # (n, 3)
    a_, ab = np.asarray(a, float), np.asarray(b, float) - np.asarray(a, float)
    u = np.clip((p - a_) @ ab / float(ab @ ab), 0.0, 1.0)
    return float(np.max(np.linalg.norm(p - a_ - u[:, None] * ab, axis=1)))


def corridor_points(points: list[Vec3], max_deviation_m: float, max_points: int = 400) -> list[Vec3] | None:
    """Waypoints with midpoints inserted on the straight legs until the minimum-snap path (leg times in
    proportion to distance) stays within max_deviation_m of the polyline; None if max_points is reached."""
    pts = list(points)
    while True:
        d = [float(np.linalg.norm(np.subtract(pts[i + 1], pts[i]))) for i in range(len(pts) - 1)]
        coefs = solve_min_snap(pts, d)
        devs = [leg_deviation(c, t, pts[i], pts[i + 1]) for i, (c, t) in enumerate(zip(coefs, d, strict=True))]
        worst = int(np.argmax(devs))
        if devs[worst] <= max_deviation_m:
            return pts
        if len(pts) >= max_points:
            return None
        a, b = pts[worst], pts[worst + 1]
        pts.insert(worst + 1, ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2))


def peak_speed(points: list[Vec3], durations_s: list[float], n_per_leg: int = 400) -> float:
    """Largest |velocity| (m/s) of the minimum-snap path, sampled densely on every leg (numpy)."""
    best = 0.0
    for c, t in zip(solve_min_snap(points, durations_s), durations_s, strict=True):
        vel = np.polynomial.polynomial.polyval(np.linspace(0.0, t, n_per_leg), np.polynomial.polynomial.polyder(c))
        best = max(best, float(np.max(np.linalg.norm(vel, axis=0))))
    return best
