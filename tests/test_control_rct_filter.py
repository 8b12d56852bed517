"""RCT filter (eqs 15-16): exact ZOH step responses against the continuous transfer functions, the
on/off switch, and the equivalence with the paper's eq (16) in a linear loop."""

from __future__ import annotations

import math

import pytest

from rctfc.control.rct_filter import RCTFilter

RATE = 1000.0
T = 1.0 / RATE


def phi_step(g: float, t: float) -> float:
    """Step response of g^2/(s+g)^2."""
    return 1.0 - math.exp(-g * t) * (1.0 + g * t)


def run(f: RCTFilter, n: int, e=lambda k: 0.0, r=lambda k: 0.0, w=lambda k: 0.0) -> list[float]:
    out = []
    for k in range(n):
        out.append(f.update(e(k), r(k)))
        f.set_applied(w(k))
    return out


@pytest.mark.parametrize("g", [50.0, 500.0])
@pytest.mark.parametrize("form", ["rate", "error"])
def test_step_in_applied_input_is_phi_step_sampled(g, form):
    # w = 1 from k = 0 on, measurements zero: v = Phi w exactly at the samples (ZOH is exact for steps)
    v = run(RCTFilter(g, RATE, form), 200, w=lambda k: 1.0)
    for k, vk in enumerate(v):
        assert vk == pytest.approx(phi_step(g, k * T), abs=1e-12)


def test_step_in_error_rate_is_minus_p_phi():
    # form rate, e' = 1 from the second sample on (the first sample primes the chain at 0):
    # v = -p Phi 1 = -g^2 t exp(-g t), t since the step
    g = 80.0
    v = run(RCTFilter(g, RATE, "rate"), 300, r=lambda k: 0.0 if k == 0 else 1.0)
    for k in range(1, 300):
        t = (k - 1) * T
        assert v[k] == pytest.approx(-(g * g) * t * math.exp(-g * t), abs=1e-9)
    assert min(v) == pytest.approx(-g / math.e, rel=0.02)  # peak of g^2 t e^{-gt} is g/e at t = 1/g


def test_step_in_error_is_minus_p2_phi():
    # form error, e = 1 from sample 1: v = -p^2 Phi 1 = -g^2 (1 - g t) exp(-g t) (feedthrough -g^2 at t=0)
    g = 40.0
    v = run(RCTFilter(g, RATE, "error"), 300, e=lambda k: 0.0 if k == 0 else 1.0)
    for k in range(1, 300):
        t = (k - 1) * T
        assert v[k] == pytest.approx(-(g * g) * (1.0 - g * t) * math.exp(-g * t), abs=1e-8)


def test_first_sample_primes_without_kick():
    for form in ("rate", "error"):
        f = RCTFilter(500.0, RATE, form)
        assert f.update(0.3, -2.0) == 0.0
        f.set_applied(0.0)
        assert f.update(0.3, -2.0) == pytest.approx(0.0, abs=1e-9)


def test_switch_off_gives_zero_and_on_restarts():
    f = RCTFilter(50.0, RATE)
    run(f, 50, w=lambda k: 2.0)
    assert f.v > 0.5
    f.set_enabled(False)
    assert not f.enabled
    assert run(f, 10, w=lambda k: 2.0, r=lambda k: 1.0) == [0.0] * 10
    f.set_enabled(True)
    assert f.update(0.0, 0.0) == 0.0  # fresh state


def test_bad_parameters():
    with pytest.raises(ValueError):
        RCTFilter(0.0, RATE)
    with pytest.raises(ValueError):
        RCTFilter(10.0, 0.0)
    with pytest.raises(ValueError):
        RCTFilter(10.0, RATE, "tustin")


def simulate_channel(form: str, paper_eq16: bool, rho: float, n: int = 6000, rct: bool = True):
    """Double integrator e'' = rho w + d(t) under ZOH, law w = -kp e - kd e' + v, returns e samples.

    paper_eq16: v from the literal eq (16) transfer function, discretised with fine Euler substeps
    (reference), else from RCTFilter fed with the applied w."""
    kp, kd, g = 25.0, 10.0, 50.0
    sub = 20
    h = T / sub
    e, ed = 0.0, 0.0
    # eq (16): v = -g^2 (s^2 + kd s + kp) / (s^2 + 2 g s) e = -g^2 e + g^2 ((2g - kd) s - kp)/(s (s + 2g)) e
    z1 = z2 = 0.0  # states of 1/(s (s+2g)) driven by e: z1' = z2, z2' = -2 g z2 + e
    f = RCTFilter(g, RATE, form, enabled=rct)
    out = []
    for k in range(n):
        if paper_eq16:
            v = -g * g * e + g * g * ((2 * g - kd) * z2 - kp * z1)
        else:
            v = f.update(e, ed)
        w = -kp * e - kd * ed + v
        f.set_applied(w)
        for _ in range(sub):
            t = k * T
            d = 2.0 + math.sin(3.0 * t)
            # fine explicit substeps for the plant and for the continuous eq (16) reference
            a = rho * w + d
            e, ed = e + h * ed + 0.5 * h * h * a, ed + h * a
            z1, z2 = z1 + h * z2, z2 + h * (-2 * g * z2 + e)
        out.append(e)
    return out


@pytest.mark.parametrize("form", ["rate", "error"])
def test_matches_eq16_in_a_linear_loop_and_beats_no_rct(form):
    # a constant + sine disturbance of 2-3 m/s^2 on a kp=25 loop: without RCT the error is ~0.1 m
    ref = simulate_channel(form, paper_eq16=True, rho=0.7)
    ours = simulate_channel(form, paper_eq16=False, rho=0.7)
    late = slice(2000, None)
    err_ref = max(abs(x) for x in ref[late])
    err_ours = max(abs(x) for x in ours[late])
    assert err_ref < 0.01  # the continuous design: (1 - Phi) d / (s^2 + kd s + kp)
    assert err_ours == pytest.approx(err_ref, rel=0.15)
    assert max(abs(a - b) for a, b in zip(ref[late], ours[late], strict=True)) < 0.2 * err_ref
    off = simulate_channel(form, paper_eq16=False, rho=0.7, rct=False)
    assert max(abs(x) for x in off[late]) > 10 * err_ours


@pytest.mark.parametrize("form", ["rate", "error"])
def test_first_order_hold_is_exact_for_a_ramp(form):
    # FOH interpolates the measurement linearly: a ramp from 0 is reproduced exactly.
    # form rate, e' = t:  v = -p Phi t = -(1 - exp(-g t)(1 + g t));  form error, e = t:  v = -g^2 t exp(-g t)
    g = 120.0
    f = RCTFilter(g, RATE, form, hold="foh")
    for k in range(300):
        t = k * T
        v = f.update(t, t)
        f.set_applied(0.0)
        want = -phi_step(g, t) if form == "rate" else -(g * g) * t * math.exp(-g * t)
        assert v == pytest.approx(want, abs=1e-9)
    z = RCTFilter(g, RATE, form, hold="zoh")
    errs = []
    for k in range(300):
        t = k * T
        errs.append(abs(z.update(t, t) - (-phi_step(g, t) if form == "rate" else -(g * g) * t * math.exp(-g * t))))
    assert max(errs) > 1e-3  # the zero-order hold is not exact for a ramp


# ------------------------------------------------------------------ phi='type2' (RCTConfig.xy_phi, R8)
def phi2_step(g: float, t: float) -> float:
    """Step response of (3 g^2 s + g^3) / (s + g)^3."""
    return 1.0 - math.exp(-g * t) * (1.0 + g * t - (g * t) ** 2)


@pytest.mark.parametrize("form", ["rate", "error"])
def test_type2_step_in_applied_input_is_its_phi_step_sampled(form):
    g = 30.0
    v = run(RCTFilter(g, RATE, form, phi="type2"), 400, w=lambda k: 1.0)
    for k, vk in enumerate(v):
        assert vk == pytest.approx(phi2_step(g, k * T), abs=1e-12)
    assert max(v) > 1.05  # the zero in its numerator overshoots, as the paper's Phi does not
    assert max(run(RCTFilter(g, RATE, form), 400, w=lambda k: 1.0)) <= 1.0


def test_type2_step_in_error_rate_and_error():
    # rate form: v = -p Phi 1 = -exp(-g t) (3 g^2 t - g^3 t^2); error form: -p^2 Phi 1 = -exp(-g t) (3 g^2 -
    # 5 g^3 t + g^4 t^2) (feedthrough -3 g^2), t since the step at sample 1
    g = 40.0
    vr = run(RCTFilter(g, RATE, "rate", phi="type2"), 300, r=lambda k: 0.0 if k == 0 else 1.0)
    ve = run(RCTFilter(g, RATE, "error", phi="type2"), 300, e=lambda k: 0.0 if k == 0 else 1.0)
    for k in range(1, 300):
        t = (k - 1) * T
        assert vr[k] == pytest.approx(-math.exp(-g * t) * (3 * g * g * t - g**3 * t * t), abs=1e-8)
        assert ve[k] == pytest.approx(-math.exp(-g * t) * (3 * g * g - 5 * g**3 * t + g**4 * t * t), abs=1e-6)


def test_type2_primes_without_kick():
    for form in ("rate", "error"):
        f = RCTFilter(50.0, RATE, form, phi="type2")
        assert f.update(0.3, -2.0) == 0.0
        f.set_applied(0.0)
        assert f.update(0.3, -2.0) == pytest.approx(0.0, abs=1e-9)


def test_type2_follows_a_ramp_disturbance_the_paper_filter_lags():
    # e'' = Delta = c t with nothing applied (w = 0), so e' = c t^2 / 2 and v = -Phi Delta: after the
    # transient the paper's Phi lags the ramp by 2 c / g, the type-2 Phi by about one sample
    g, c, n = 20.0, 1.0, 2000
    last = {}
    for phi in ("paper", "type2"):
        v = run(RCTFilter(g, RATE, "rate", phi=phi), n, r=lambda k: 0.5 * c * (k * T) ** 2)
        last[phi] = v[-1] + c * (n - 1) * T  # residual of v against -Delta at the last sample
    assert last["paper"] == pytest.approx(2.0 * c / g, rel=0.05)
    assert abs(last["type2"]) < 0.01 * last["paper"]


def test_type2_refuses_the_first_order_hold_and_unknown_phi():
    with pytest.raises(ValueError, match="zero-order hold only"):
        RCTFilter(50.0, RATE, hold="foh", phi="type2")
    with pytest.raises(ValueError, match="phi"):
        RCTFilter(50.0, RATE, phi="type3")
