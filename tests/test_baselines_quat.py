"""rctfc.quat.from_rotmat (added for the baselines): the inverse of rotmat on every branch."""

from __future__ import annotations

import math
import random

from rctfc.quat import from_euler, from_rotmat, qnormalize, rotmat


def _close(a: tuple[float, ...], b: tuple[float, ...], tol: float = 1e-9) -> bool:
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) < tol


def test_from_rotmat_inverts_rotmat_random() -> None:
    rng = random.Random(3)
    for _ in range(2000):
        q = qnormalize(tuple(rng.gauss(0.0, 1.0) for _ in range(4)))  # type: ignore[arg-type]
        if q[0] < 0.0:
            q = (-q[0], -q[1], -q[2], -q[3])
        assert _close(from_rotmat(rotmat(q)), q)


def test_from_rotmat_half_turns_and_identity() -> None:
    # trace <= 0 exercises the three non-trace branches; w = 0 there, so compare up to sign
    for q in [(0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0)]:
        p = from_rotmat(rotmat(q))
        assert _close(p, q) or _close(p, tuple(-a for a in q))
    q = from_euler(0.3, -0.2, 2.9)  # a yaw near pi: a large off-diagonal
    assert _close(from_rotmat(rotmat(q)), q if q[0] >= 0 else tuple(-a for a in q))
    assert math.isclose(sum(a * a for a in from_rotmat(rotmat(q))), 1.0, rel_tol=1e-12)


def test_qconj_mul_is_the_inverse_times_the_other():
    from rctfc.quat import from_euler, qconj, qconj_mul, qmul

    a, b = from_euler(0.3, -0.2, 0.5), from_euler(-0.1, 0.4, 1.2)
    assert all(abs(x - y) < 1e-15 for x, y in zip(qconj_mul(a, b), qmul(qconj(a), b), strict=True))
    w, *v = qconj_mul(a, a)
    assert abs(w - 1.0) < 1e-15 and max(map(abs, v)) < 1e-15
