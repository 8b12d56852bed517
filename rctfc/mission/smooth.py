"""Polynomial smoothsteps (rest-to-rest blends) and angle helpers, in plain floats for the 1 kHz loop.

`s7`: septic smoothstep, first three derivatives zero at both ends (C3 blend).
`s9`: nonic smoothstep, first four derivatives zero at both ends (C4 blend: snap continuous too).
Each returns (S, S', S'', S''', S'''') with derivatives taken with respect to u, u clamped into [0, 1].
"""

from __future__ import annotations

import math

Deriv5 = tuple[float, float, float, float, float]

TWO_PI = 2.0 * math.pi
S7_MAX_SLOPE = 140.0 / 64.0  # max of S7' (at u = 1/2)
S9_MAX_SLOPE = 630.0 / 256.0  # max of S9' (at u = 1/2)


def s7(u: float) -> Deriv5:
    """S(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7 and its derivatives 1..4."""
    if u <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 840.0)
    if u >= 1.0:
        return (1.0, 0.0, 0.0, 0.0, -840.0)
    return (
        u**4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u))),
        u**3 * (140.0 + u * (-420.0 + u * (420.0 - 140.0 * u))),
        u * u * (420.0 + u * (-1680.0 + u * (2100.0 - 840.0 * u))),
        u * (840.0 + u * (-5040.0 + u * (8400.0 - 4200.0 * u))),
        840.0 + u * (-10080.0 + u * (25200.0 - 16800.0 * u)),
    )


def s7_integral(u: float) -> float:
    """Integral of S7 from 0 to u (equals 1/2 at u = 1)."""
    u = min(max(u, 0.0), 1.0)
    return u**5 * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)))


def s9(u: float) -> Deriv5:
    """S(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9 (S' = 630 u^4 (1-u)^4) and derivatives 1..4."""
    if u <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0)
    if u >= 1.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    return (
        u**5 * (126.0 + u * (-420.0 + u * (540.0 + u * (-315.0 + 70.0 * u)))),
        u**4 * (630.0 + u * (-2520.0 + u * (3780.0 + u * (-2520.0 + 630.0 * u)))),
        u**3 * (2520.0 + u * (-12600.0 + u * (22680.0 + u * (-17640.0 + 5040.0 * u)))),
        u * u * (7560.0 + u * (-50400.0 + u * (113400.0 + u * (-105840.0 + 35280.0 * u)))),
        u * (15120.0 + u * (-151200.0 + u * (453600.0 + u * (-529200.0 + 211680.0 * u)))),
    )


def wrap_pi(a_rad: float) -> float:
    """Angle wrapped into [-pi, pi)."""
    return (a_rad + math.pi) % TWO_PI - math.pi
