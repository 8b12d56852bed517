"""Helpers shared by the baseline controllers (pid.py, se3.py): option checking, 3-vector maths.

Plain floats and tuples throughout (hot loop). Frames: NED inertial, FRD body, SI units.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from rctfc.control.mixer import Allocator  # noqa: F401 (re-exported for the baselines)
from rctfc.errors import InputError
from rctfc.quat import Vec3
from rctfc.vehicle import VehicleParams


def check_rate(owner: str, rate_hz: float) -> float:
    """The control rate as a positive finite float (Hz)."""
    try:
        r = float(rate_hz)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: rate_hz must be a number, got {rate_hz!r}") from None
    if not (math.isfinite(r) and r > 0.0):
        raise InputError(f"{owner}: rate_hz must be a finite number > 0 Hz, got {rate_hz!r}")
    return r


def merge_options(owner: str, defaults: Mapping[str, Any], options: Mapping[str, Any]) -> dict[str, Any]:
    """defaults updated by options; an unknown option name is an InputError listing the allowed ones."""
    unknown = sorted(set(options) - set(defaults))
    if unknown:
        raise InputError(
            f"{owner}: unknown option {unknown[0]!r} (allowed: {', '.join(sorted(defaults))})"
        )
    merged = dict(defaults)
    merged.update(options)
    return merged


def as_float(owner: str, name: str, value: Any, *, positive: bool = False) -> float:
    """One finite float >= 0 (> 0 if positive)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: option {name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        bound = "> 0" if positive else ">= 0"
        raise InputError(f"{owner}: option {name} must be a finite number {bound}, got {value!r}")
    return v


def as_vec3(owner: str, name: str, value: Any, *, positive: bool = False) -> Vec3:
    """A gain given as one number (all three axes) or three numbers (x, y, z), each finite and >= 0."""
    if isinstance(value, int | float):
        v = as_float(owner, name, value, positive=positive)
        return (v, v, v)
    try:
        if isinstance(value, str):
            raise TypeError
        items = list(value)
    except TypeError:
        raise InputError(f"{owner}: option {name} must be a number or 3 numbers, got {value!r}") from None
    if len(items) != 3:
        raise InputError(f"{owner}: option {name} must be a number or 3 numbers, got {len(items)} values")
    a, b, c = (as_float(owner, f"{name}[{i}]", x, positive=positive) for i, x in enumerate(items))
    return (a, b, c)


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a: Vec3) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x





def hover_authority(p: VehicleParams, fraction: float = 1.0) -> Vec3:
    """fraction x the angular acceleration (rad/s^2, roll, pitch, yaw) the rotors can give about each
    axis alone while the collective stays at hover thrust (eqs 3-5, nominal parameters)."""
    w2h = p.mass_kg * p.g_m_s2 / (4.0 * p.k_fw_n_s2)
    room = min(p.w2_max - w2h, w2h - p.w2_min)
    if room <= 0.0:
        return (0.0, 0.0, 0.0)
    k = p.k_fw_n_s2 * room * fraction
    return (2.0 * p.arm_length_m * k / p.jx_kg_m2, 2.0 * p.arm_length_m * k / p.jy_kg_m2,
            4.0 * p.k_fm_m * k / p.jz_kg_m2)
