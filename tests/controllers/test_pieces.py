"""Each controller piece against the paper equation it implements.

sig (27)/(52)/(55), sats (12)-(14) and the eq. (76) virtual limits, the fast nonsingular terminal
surface (27)/(52) and its drift (28)/(53), the new reaching law (31)/(32), the dead-zone adaptive law
(34)/(57)-(59), the NDOB (18)-(20), the anti-saturation compensator (15), the attitude command filter,
its ZOH discretization, and eqs. (7)/(8). References are closed forms derived in the comments, or
scipy, never the piece under test. Run with ``-s`` to see each measured error next to its tolerance.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from quadctl.controllers.adaptive import DeadZoneAdaptiveGain
from quadctl.controllers.compensator import SaturationCompensator
from quadctl.controllers.double_loop import attitude_from_virtual_inputs, virtual_inputs_from_attitude
from quadctl.controllers.filters import CommandFilter, CommandFilterGains, zoh_discretize
from quadctl.controllers.functions import Switching, saturate, sig
from quadctl.controllers.observer import DisturbanceObserver
from quadctl.controllers.reaching import nrl_magnitude
from quadctl.controllers.saturation import VirtualLimits
from quadctl.controllers.surfaces import FastTerminalSurface
from quadctl.errors import ConfigError

FAST = settings(max_examples=60, deadline=None)
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
MASS, G = 1.5, 9.8  # paper, "Simulation results"


def check(label: str, measured: float, tol: float) -> None:
    print(f"[{label}] measured {measured:.3e}  tol {tol:.1e}")
    assert measured <= tol, f"{label}: measured {measured:.3e} > tolerance {tol:.1e}"


# --- sig(x, r) = sign(x)|x|^r ------------------------------------------------------------------------
def test_sig_is_the_real_odd_power():
    # (-8)^(1/3) in Python is complex; eq. (27)/(52)/(55) mean the real odd root: -2.
    assert sig(-8.0, 1.0 / 3.0) == pytest.approx(-2.0, abs=1e-15)
    assert isinstance(sig(-8.0, 1.0 / 3.0), float)
    assert sig(-4.0, 1.5) == pytest.approx(-8.0, abs=1e-14)
    assert sig(0.0, 0.6) == 0.0 and sig(0.0, 1.8) == 0.0


@FAST
@given(x=finite, r=st.floats(min_value=0.05, max_value=3.0))
def test_sig_matches_sign_times_abs_power(x, r):
    expected = math.copysign(abs(x) ** r, x) if x != 0.0 else 0.0
    assert sig(x, r) == pytest.approx(expected, rel=1e-15, abs=0.0)  # same IEEE pow: identical
    assert sig(-x, r) == -sig(x, r)  # odd, exactly


@FAST
@given(
    x=st.floats(min_value=-10.0, max_value=10.0),
    y=st.floats(min_value=-10.0, max_value=10.0),
    r=st.floats(min_value=0.1, max_value=2.0),
)
def test_sig_is_continuous_across_zero(x, y, r):
    """Hoelder for r <= 1: |sig(x)-sig(y)| <= 2^(1-r)|x-y|^r (concavity of t^r, also across 0);
    Lipschitz for r >= 1 with constant r max(|x|,|y|)^(r-1) (mean value theorem)."""
    diff = abs(sig(x, r) - sig(y, r))
    if r <= 1.0:
        bound = 2.0 ** (1.0 - r) * abs(x - y) ** r
    else:
        bound = r * max(abs(x), abs(y)) ** (r - 1.0) * abs(x - y)
    assert diff <= bound * (1.0 + 1e-12) + 1e-300


# --- sats (12)-(14) and the eq. (76) virtual limits ----------------------------------------------
@FAST
@given(u=finite, limit=st.floats(min_value=1e-6, max_value=1e3))
def test_saturate_stays_in_bounds_and_delta_is_eq14(u, limit):
    s = saturate(u, limit)
    assert -limit <= s <= limit
    delta = s - u  # eq. (14): U = sats(U*) = U* + delta
    if abs(u) <= limit:
        assert delta == 0.0 and s == u  # identity inside
    else:
        assert s == math.copysign(limit, u)  # clamps to the violated bound
        assert math.copysign(1.0, delta) == -math.copysign(1.0, u)  # delta opposes U*
        assert abs(delta) == pytest.approx(abs(u) - limit, rel=1e-15, abs=1e-9)


@FAST
@given(ux=finite, uy=finite, uz=finite)
def test_virtual_limits_never_leave_eq76(ux, uy, uz):
    lim = VirtualLimits()
    assert (lim.ux_max, lim.uy_max, lim.uz_max) == (2.0, 2.0, 7.0)  # eq. (76)
    sx, sy, sz = lim.saturate(ux, uy, uz)
    assert abs(sx) <= 2.0 and abs(sy) <= 2.0 and abs(sz) <= 7.0
    for star, sat, m in ((ux, sx, 2.0), (uy, sy, 2.0), (uz, sz, 7.0)):
        assert sat == saturate(star, m)
        assert star + (sat - star) == pytest.approx(sat, abs=1e-9)  # U* + delta = U (14)


def test_virtual_limits_reject_nonpositive():
    with pytest.raises(ConfigError, match="uz_max"):
        VirtualLimits(uz_max=0.0)


def test_switching_sign_and_tanh():
    sign, smooth = Switching("sign"), Switching("tanh", boundary_layer=0.2)
    assert (sign(3.0), sign(-1e-300), sign(0.0)) == (1.0, -1.0, 0.0)
    assert smooth(0.1) == pytest.approx(math.tanh(0.5), abs=1e-16)
    with pytest.raises(ConfigError, match="switching"):
        Switching("relay")


# --- fast nonsingular terminal surface, eqs. (27)/(52), and its drift (28)/(53) ------------------
@FAST
@given(
    alpha=st.floats(0.1, 5.0),
    beta=st.floats(0.05, 5.0),
    r=st.floats(1.01, 1.99),
    e=st.floats(0.05, 3.0),
    negative=st.booleans(),
    de=st.floats(-5.0, 5.0),
    dde=st.floats(-5.0, 5.0),
)
def test_surface_value_and_drift_is_time_derivative(alpha, beta, r, e, negative, de, dde):
    """Along e(t) = e + de t + dde t^2/2, drift(e, de) = d/dt [alpha e + beta sig(e)^r] at t = 0.

    Central difference with h = 1e-5; its error is h^2/6 |f'''| with
    f''' = beta [r(r-1)(r-2)|e|^(r-3) sgn(e) de^3 + 3 r(r-1)|e|^(r-2) de dde] (e''' = 0), |e| >= 0.05,
    plus roundoff ~ eps |f| / h (eps = 2.2e-16, the machine epsilon: each of f(h), f(-h) is off by up to
    ~eps |f| / 2 after its few operations). The tolerance is twice that bound (f''' barely changes on +-h).
    """
    e = -e if negative else e
    surf = FastTerminalSurface(alpha, beta, r)
    expected_sigma = de + alpha * e + beta * math.copysign(abs(e) ** r, e)  # eq. (27)
    assert surf.value(e, de) == pytest.approx(expected_sigma, rel=1e-13, abs=1e-13)

    def f(t: float) -> float:
        x = e + de * t + 0.5 * dde * t * t
        return alpha * x + beta * math.copysign(abs(x) ** r, x)

    h = 1e-5
    fd = (f(h) - f(-h)) / (2.0 * h)
    a = abs(e)
    f3 = beta * (r * (r - 1) * abs(r - 2) * a ** (r - 3) * abs(de) ** 3 + 3 * r * (r - 1) * a ** (r - 2) * abs(de * dde))
    tol = 2.0 * (h * h / 6.0 * f3 + sys.float_info.epsilon * (abs(f(0.0)) + 1.0) / h) + 1e-12
    assert abs(surf.drift(e, de) - fd) <= tol


def test_surface_is_nonsingular_at_zero_error():
    # r > 1: beta r |e|^(r-1) de -> 0 as e -> 0, so the drift is alpha de, finite (no singularity).
    surf = FastTerminalSurface(2.5, 0.1, 1.5)
    assert surf.drift(0.0, 3.0) == 2.5 * 3.0
    assert surf.drift(1e-12, 3.0) == pytest.approx(7.5, abs=0.1 * 1.5 * 1e-6 * 3 * 1.01)
    assert surf.value(0.0, -0.7) == -0.7


# --- new reaching law, eq. (31)/(32) ----------------------------------------------------------------
def nrl_closed_form(s: float, l1: float, l2: float, b: float) -> float:
    """lambda1 (b^|s| - 1) + lambda2 |s|^ln(1+|s|), as exp/log (independent of the code's pow)."""
    a = abs(s)
    power = math.exp(math.log1p(a) * math.log(a)) if a > 0.0 else 1.0
    return l1 * math.expm1(a * math.log(b)) + l2 * power


@FAST
@given(s=st.floats(-50.0, 50.0), l1=st.floats(1e-3, 10.0), l2=st.floats(1e-3, 10.0), b=st.floats(1.001, 3.0))
def test_nrl_matches_eq31(s, l1, l2, b):
    got = nrl_magnitude(s, l1, l2, b)
    assert got == pytest.approx(nrl_closed_form(s, l1, l2, b), rel=1e-12)
    assert nrl_magnitude(-s, l1, l2, b) == got  # even in sigma: the law is magnitude * sign(sigma)
    assert got > 0.0  # the NRL term never vanishes: sigma dsigma/dt < 0 (eq. (31) analysis)


def test_nrl_limit_at_zero_is_lambda2():
    l1, l2, b = 0.01, 0.01, 1.1  # the paper's x/y gains
    assert nrl_magnitude(0.0, l1, l2, b) == l2
    for a in (1e-4, 1e-8, 1e-12):
        # |s|^ln(1+|s|) = exp(ln(1+a) ln a) = 1 + a ln a + O((a ln a)^2); b^a - 1 = a ln b + O(a^2)
        tol = 1.01 * (l2 * abs(a * math.log(a)) + l1 * a * math.log(b))
        check(f"nrl({a:g}) - lambda2", abs(nrl_magnitude(a, l1, l2, b) - l2), tol)


def _power_term_slope(a: float) -> float:
    """d/da ln(a^ln(1+a)) = ln(a)/(1+a) + ln(1+a)/a: negative near 0, positive beyond its root."""
    return math.log(a) / (1.0 + a) + math.log1p(a) / a


S_STAR = brentq(_power_term_slope, 0.05, 1.0)  # ~0.3185: the minimum of |s|^ln(1+|s|)


def test_nrl_power_term_dips_below_lambda2_near_the_surface():
    """The 'monotone growth' of eq. (31) only holds beyond s*: |s|^ln(1+|s|) falls from 1 at s = 0
    to exp(ln(1+s*) ln s*) ~ 0.728 at s* ~ 0.318, then grows. With the paper's x/y gains the whole
    NRL magnitude dips too (lambda1 ln b = 0.00095 cannot offset lambda2's slope)."""
    assert 0.31 < S_STAR < 0.33
    dip = math.exp(math.log1p(S_STAR) * math.log(S_STAR))
    assert dip == pytest.approx(0.728, abs=1e-3)
    assert nrl_magnitude(S_STAR, 0.0, 1.0, 1.1) == pytest.approx(dip, rel=1e-12)
    assert nrl_magnitude(S_STAR, 0.01, 0.01, 1.1) < nrl_magnitude(0.0, 0.01, 0.01, 1.1)


@FAST
@given(
    a=st.floats(0.0, 40.0),
    da=st.floats(1e-6, 10.0),
    l1=st.floats(0.0, 10.0),
    l2=st.floats(1e-3, 10.0),
    b=st.floats(1.001, 3.0),
)
def test_nrl_grows_monotonically_beyond_s_star(a, da, l1, l2, b):
    lo = S_STAR + a
    assert nrl_magnitude(lo + da, l1, l2, b) >= nrl_magnitude(lo, l1, l2, b) * (1.0 - 1e-15)
    # and on the far side of e - 1 (the paper's threshold) the exponent ln(1+|s|) exceeds 1
    if lo > math.e - 1.0:
        assert math.log1p(lo) > 1.0


# --- dead-zone adaptive law, eqs. (34), (57)-(59) ----------------------------------------------------
@FAST
@given(
    steps=st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(0.0, 5.0)), min_size=1, max_size=60),
    mu=st.floats(1e-3, 10.0),
    eps=st.floats(1e-3, 1.0),
    dt=st.floats(1e-4, 0.05),
    initial=st.floats(0.0, 2.0),
)
def test_dead_zone_gain_grows_outside_and_freezes_inside(steps, mu, eps, dt, initial):
    gain = DeadZoneAdaptiveGain(mu, eps, initial)
    expected = initial
    for sigma, w in steps:
        before = gain.value
        gain.advance(sigma, w, dt)
        if abs(sigma) < eps:
            assert gain.value == before  # exactly frozen (Remark 4)
        else:
            assert gain.value == pytest.approx(before + mu * abs(sigma) * w * dt, rel=1e-15, abs=1e-300)
            expected += mu * abs(sigma) * w * dt
        assert gain.value >= before  # L_hat never decreases (w >= 0)
    assert gain.value == pytest.approx(expected, rel=1e-12, abs=1e-300)
    gain.reset()
    assert gain.value == initial


def test_dead_zone_boundary_belongs_to_the_growing_branch():
    gain = DeadZoneAdaptiveGain(0.01, 0.1)
    gain.advance(0.1, 1.0, 0.009)  # eq. (34): |sigma| >= eps grows
    assert gain.value == pytest.approx(0.01 * 0.1 * 0.009, rel=1e-15)
    gain.advance(math.nextafter(0.1, 0.0), 1.0, 0.009)
    assert gain.value == pytest.approx(0.01 * 0.1 * 0.009, rel=1e-15)


# --- NDOB, eqs. (18)-(20) -------------------------------------------------------------------------
@FAST
@given(
    eps=st.floats(0.6, 50.0),
    dt=st.floats(1e-4, 0.02),
    d=st.floats(-5.0, 5.0),
    v0=st.floats(-5.0, 5.0),
    accel=st.lists(st.floats(-20.0, 20.0), min_size=5, max_size=200),
)
def test_observer_error_shrinks_by_one_minus_eps_dt_per_step(eps, dt, d, v0, accel):
    """Body: dv/dt = a_k + d with a_k held over the step, so v_{k+1} = v_k + dt (a_k + d) exactly.
    Then d_hat_{k+1} = rho_{k+1} + eps v_{k+1} = (1 - eps dt) d_hat_k + eps dt d (eq. (20) by forward
    Euler), i.e. d - d_hat_k = (1 - eps dt)^k d whatever the model acceleration a_k.
    Roundoff: d_hat = rho + eps v cancels two numbers of size eps |v| <= 50 * 120: ~1e-12 a step."""
    obs = DisturbanceObserver(eps)
    v = v0
    ratio = 1.0 - eps * dt
    for k, a in enumerate(accel):
        d_hat = obs.estimate(v)
        assert abs((d - d_hat) - ratio**k * d) <= 1e-9
        obs.advance(v, a, dt)
        v += dt * (a + d)


def test_observer_converges_to_constant_disturbance():
    eps, dt, d = 5.0, 0.009, 0.8  # paper epsilon and step, d_x amplitude of eq. (78)
    obs, v = DisturbanceObserver(eps), 0.0
    rng = np.random.default_rng(3)
    for _ in range(1000):  # (1 - 0.045)^1000 = 1e-20
        a = float(rng.uniform(-3.0, 3.0))
        obs.estimate(v)
        obs.advance(v, a, dt)
        v += dt * (a + d)
    check("NDOB final error, constant d", abs(obs.estimate(v) - d), 1e-10)


@pytest.mark.parametrize("dt", [0.009, 0.0045])
def test_observer_ramp_lag_is_slope_over_eps(dt):
    """d(t) = s t. Integrating v exactly over a step adds s (t_k dt + dt^2/2) = dt d(t_k + dt/2), so
    d_hat_{k+1} = (1 - eps dt) d_hat_k + eps dt d(t_k + dt/2). Its steady solution d_hat_k = d(t_k) - L
    has L = s/eps - s dt/2 exactly: the continuous lag s/eps of eq. (20) to first order in dt, the
    discrete correction being -s dt/2."""
    eps, s = 5.0, 0.4
    obs, v = DisturbanceObserver(eps), 1.0
    n = int(round(12.0 / dt))  # (1 - eps dt)^n < 1e-26: the transient has died
    for k in range(n):
        t = k * dt
        a = math.sin(3.0 * t)  # arbitrary model acceleration: it must cancel out
        obs.estimate(v)
        obs.advance(v, a, dt)
        v += dt * a + s * (t * dt + 0.5 * dt * dt)
    lag = s * n * dt - obs.estimate(v)
    check(f"NDOB ramp lag vs s/eps - s dt/2 (dt={dt})", abs(lag - (s / eps - 0.5 * s * dt)), 1e-9)
    check(f"NDOB ramp lag vs s/eps, first order (dt={dt})", abs(lag - s / eps), 0.5 * s * dt * (1 + 1e-6))


# --- anti-saturation compensator, eq. (15) ---------------------------------------------------------
C_BAR, DELTA_R, DT = 2.0, 0.001, 0.009  # paper: c_bar_v = 2, delta_hat_vr = 0.001, step 0.009


def test_compensator_step_is_eq15_integrated_exactly():
    """Over a step with sigma, delta frozen, eq. (15) is x' = -a x + b with
    a = c + (|p sigma delta| + delta^2/2)/D^2 and b = p sigma + delta; exactly x e^{-a dt} + b/a (1 - e^{-a dt})."""
    for form in ("printed", "proof"):
        comp = SaturationCompensator(C_BAR, DELTA_R, form)
        comp.value = 0.3
        p_sigma, delta = -0.7, 0.25
        big_d = abs(delta) if form == "printed" else max(0.3, DELTA_R)
        a = C_BAR + (abs(p_sigma * delta) + 0.5 * delta**2) / big_d**2
        b = p_sigma + delta
        comp.advance(p_sigma, delta, DT)
        expected = 0.3 * math.exp(-a * DT) + b / a * (1.0 - math.exp(-a * DT))
        assert comp.value == pytest.approx(expected, rel=1e-14), form
        # and its rate at dt -> 0 is the right-hand side of eq. (15) at x = 0.3 (O(dt) difference)
        comp.value = 0.3
        comp.advance(p_sigma, delta, 1e-8)
        rhs = -C_BAR * 0.3 + p_sigma - (abs(p_sigma * delta) + 0.5 * delta**2) / big_d**2 * 0.3 + delta
        assert (comp.value - 0.3) / 1e-8 == pytest.approx(rhs, rel=1e-6), form


def test_printed_compensator_converges_to_delta_over_c_plus_half():
    """'printed' form, sigma = 0: a = c + (delta^2/2)/delta^2 = c + 1/2, b = delta, so
    x_k = delta/(c + 1/2) (1 - e^{-(c+1/2) k dt}) exactly."""
    delta = -0.9
    comp = SaturationCompensator(C_BAR, DELTA_R, "printed")
    worst = 0.0
    for k in range(1, 2001):
        comp.advance(0.0, delta, DT)
        expected = delta / (C_BAR + 0.5) * (1.0 - math.exp(-(C_BAR + 0.5) * k * DT))
        worst = max(worst, abs(comp.value - expected))
    check("printed compensator vs closed form", worst, 1e-13)
    check("printed compensator limit delta/(c+1/2)", abs(comp.value - delta / (C_BAR + 0.5)), 1e-15 + 0.36 * math.exp(-2.5 * 18.0))


@FAST
@given(deltas=st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=300), c=st.floats(0.51, 20.0), dr=st.floats(1e-5, 0.1))
def test_proof_compensator_from_zero_stays_below_dr_over_sqrt_2c(deltas, c, dr):
    """'proof' form, sigma = 0: D = max(|x|, dr). While |x| < dr the step moves x towards
    x* = delta / (c + delta^2/(2 dr^2)), and by AM-GM c + delta^2/(2 dr^2) >= |delta| sqrt(2c)/dr, so
    |x*| <= dr/sqrt(2c) < dr (c > 1/2). The step is a convex combination of x and x*, so from x = 0
    |x| <= dr/sqrt(2c) forever, whatever the delta sequence (delta = 0 with |x| < dr freezes it)."""
    comp = SaturationCompensator(c, dr, "proof")
    bound = dr / math.sqrt(2.0 * c) * (1.0 + 1e-12)
    for delta in deltas:
        comp.advance(0.0, delta, DT)
        assert abs(comp.value) <= bound


def test_proof_compensator_constant_delta_fixed_point():
    delta = 0.5
    comp = SaturationCompensator(C_BAR, DELTA_R, "proof")
    for _ in range(200):
        comp.advance(0.0, delta, DT)  # decay rate c + delta^2/(2 dr^2) = 1.25e5 1/s: one step settles
    expected = delta / (C_BAR + delta**2 / (2.0 * DELTA_R**2))
    assert comp.value == pytest.approx(expected, rel=1e-12)
    check("proof compensator |x*| / dr", abs(comp.value) / DELTA_R, 1.0 / math.sqrt(2.0 * C_BAR))


@pytest.mark.parametrize("form", ["printed", "proof"])
def test_compensator_decays_then_freezes_when_delta_is_zero(form):
    """delta = 0: for |x| >= dr the numerator vanishes, x' = -c x + p sigma; with sigma = 0 that is
    x_k = x0 e^{-c k dt}, until |x| < dr, where the second case of eq. (15) freezes x exactly."""
    comp = SaturationCompensator(C_BAR, DELTA_R, form)
    comp.value = x0 = 0.8
    k, frozen_at = 0, None  # (the continuous form's gate slows this near delta_r: tested below)
    for _ in range(800):
        before = comp.value
        comp.advance(0.0, 0.0, DT)
        if abs(before) >= DELTA_R:
            k += 1
            assert comp.value == pytest.approx(x0 * math.exp(-C_BAR * k * DT), rel=1e-12)
        else:
            frozen_at = before if frozen_at is None else frozen_at
            assert comp.value == before == frozen_at  # frozen, bit for bit
    assert frozen_at is not None and 0.0 < abs(frozen_at) < DELTA_R
    # it froze on the first step below dr: x0 e^{-c k dt} < dr <= x0 e^{-c (k-1) dt}
    assert k == math.ceil(math.log(x0 / DELTA_R) / (C_BAR * DT))


@FAST
@given(
    seq=st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(1e-12, 4.0), st.sampled_from((-1.0, 0.0, 1.0))), min_size=1, max_size=300),
    form=st.sampled_from(SaturationCompensator.FORMS),
    x0=st.floats(-2.0, 2.0),
)
def test_compensator_bounded_under_random_delta(seq, form, x0):
    """Each step moves x towards b/a with a >= c (the ratio term is >= 0) and b = p sigma + delta, as a
    convex combination, so |x| <= max(|x0|, max(|p sigma| + |delta|)/c). For the printed form with
    delta != 0, |b/a| = |delta|(|p sigma| + |delta|)/((c+1/2)|delta| + |p sigma|) <= |delta| max(1, 1/(c+1/2)),
    and with delta = 0 |b/a| = |p sigma|/c: a tighter bound.
    delta = sats(U*) - U* of order-1 numbers is 0 or at least an ulp (~1e-16), hence |delta| >= 1e-12."""
    comp = SaturationCompensator(C_BAR, DELTA_R, form)
    comp.value = x0
    seq = [(p, m * sgn) for p, m, sgn in seq]
    loose = max(abs(x0), max(abs(p) + abs(d) for p, d in seq) / C_BAR)
    tight = max(abs(x0), max(abs(d) for _, d in seq) * max(1.0, 1.0 / (C_BAR + 0.5)), max(abs(p) for p, _ in seq) / C_BAR)
    for p_sigma, delta in seq:
        comp.advance(p_sigma, delta, DT)
        assert math.isfinite(comp.value)
        assert abs(comp.value) <= loose * (1 + 1e-12)
        if form == "printed":
            assert abs(comp.value) <= tight * (1 + 1e-12)


# --- command filter ---------------------------------------------------------------------------------
WN, ZETA = CommandFilterGains().natural_frequency, CommandFilterGains().damping


def test_command_filter_unit_dc_gain():
    f = CommandFilter(CommandFilterGains(), DT)
    f.output(0.0)
    f.advance(0.0)
    for _ in range(int(3.0 / DT)):  # transient (1 + wn t) e^{-wn t} at 3 s: 1e-50
        value, rate, acc = f.output(0.37)
        f.advance(0.37)
    check("filter DC gain", abs(value - 0.37), 1e-14)
    check("filter rate at DC", abs(rate), 1e-12)
    check("filter acceleration at DC", abs(acc), 1e-10)


def _ramp_response(dt: float, slope: float, seconds: float = 3.0) -> tuple[float, float, float]:
    f = CommandFilter(CommandFilterGains(), dt)
    n = int(round(seconds / dt))
    for k in range(n + 1):
        u = slope * k * dt  # the staircase the controller feeds it
        value, rate, acc = f.output(u)
        f.advance(u)
    return u - value, rate, acc


def test_command_filter_ramp_rate_lag_and_acceleration():
    """Staircase u_k = s t_k. It is the ramp s(t - dt/2) plus a zero-mean sawtooth
    sum_n s dt/(pi n) sin(2 pi n t/dt). The continuous filter lags a ramp by 2 zeta/wn, and the
    sawtooth's response sampled at t_k is sum_n s dt/(pi n) Im G(j 2 pi n/dt) ~ -s zeta wn^3 dt^4/360
    (Im G ~ -2 zeta wn^3/w^3, sum 1/n^4 = pi^4/90). So the value lags by
    s (2 zeta/wn + dt/2 + zeta wn^3 dt^4/360) up to O((wn dt)^2) relative on the last term.
    The rate and acceleration handed out are means over the hold interval: s and 0 exactly."""
    s = 0.6
    lags = {}
    for dt in (0.009, 0.0045):
        lag, rate, acc = _ramp_response(dt, s)
        lags[dt] = lag
        alias = s * ZETA * WN**3 * dt**4 / 360.0
        check(f"ramp lag vs s(2z/wn + dt/2), dt={dt}", abs(lag - s * (2 * ZETA / WN + dt / 2)), 1.05 * alias)
        check(f"ramp lag vs with aliasing term, dt={dt}", abs(lag - s * (2 * ZETA / WN + dt / 2) - alias), 0.02 * alias)
        check(f"ramp rate - s, dt={dt}", abs(rate - s), 1e-10)
        check(f"ramp acceleration, dt={dt}", abs(acc), 1e-9)
    # halving dt removes s dt/4 of lag: the staircase's half-step (aliasing terms ~1e-6 s apart)
    check("ramp lag difference = s (dt1 - dt2)/2", abs((lags[0.009] - lags[0.0045]) - s * 0.0045 / 2), 1.1 * s * ZETA * WN**3 * 0.009**4 / 360)


def test_command_filter_starts_at_rest_on_first_input():
    f = CommandFilter(CommandFilterGains(), DT)
    value, rate, acc = f.output(0.25)
    assert value == 0.25
    # at rest on u: the interval means cancel (a11 - 1 = -b1, a21 = -b2) up to roundoff ~ |u| ulp / dt
    assert abs(rate) <= 1e-12 and abs(acc) <= 1e-10


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("dt", [0.009, 0.3])
def test_zoh_discretize_against_scipy_expm(seed, dt):
    """Ad = expm(A dt) and Bd = A^-1 (Ad - I) B (A invertible): scipy, not the augmented trick.
    dt = 0.3 with |A| ~ 10-40 exercises the scaling-and-squaring path."""
    rng = np.random.default_rng(seed)
    a = rng.normal(scale=8.0, size=(3, 3)) - 6.0 * np.eye(3)
    b = rng.normal(size=(3, 2))
    ad, bd = zoh_discretize(a, b, dt)
    ad_ref = scipy.linalg.expm(a * dt)
    bd_ref = np.linalg.solve(a, (ad_ref - np.eye(3)) @ b)
    scale = max(1.0, np.abs(ad_ref).max())
    check(f"Ad vs expm (seed {seed}, dt {dt})", np.abs(ad - ad_ref).max() / scale, 1e-12)
    check(f"Bd vs A^-1(Ad-I)B (seed {seed}, dt {dt})", np.abs(bd - bd_ref).max() / max(1.0, np.abs(bd_ref).max()), 1e-11)


def test_zoh_of_the_filter_is_its_closed_form():
    """Critically damped pair, x(dt) from rest under a unit step: 1 - (1 + wn dt) e^{-wn dt}."""
    a = np.array([[0.0, 1.0], [-WN * WN, -2.0 * WN]])
    b = np.array([[0.0], [WN * WN]])
    _, bd = zoh_discretize(a, b, DT)
    x = WN * DT
    assert bd[0, 0] == pytest.approx(1.0 - (1.0 + x) * math.exp(-x), rel=1e-13)
    assert bd[1, 0] == pytest.approx(WN * x * math.exp(-x), rel=1e-13)  # rate = wn^2 t e^{-wn t}


# --- eqs. (7) and (8) ----------------------------------------------------------------------------------
box = dict(
    ux=st.floats(-2.0, 2.0),
    uy=st.floats(-2.0, 2.0),
    uz=st.floats(-7.0, 7.0),
    psi=st.floats(-math.pi + 1e-9, math.pi - 1e-9),
)


@settings(max_examples=200, deadline=None)
@given(**box)
def test_eq8_is_the_exact_inverse_of_eq7(ux, uy, uz, psi):
    phi, theta, u1 = attitude_from_virtual_inputs(ux, uy, uz, psi, MASS, G)
    w = uz + G
    # eq. (8) as printed, written out again
    theta_ref = math.atan((math.cos(psi) * ux + math.sin(psi) * uy) / w)
    phi_ref = math.atan(-(math.cos(psi) * uy - math.sin(psi) * ux) / w * math.cos(theta_ref))
    assert theta == pytest.approx(theta_ref, abs=1e-15) and phi == pytest.approx(phi_ref, abs=1e-15)
    assert u1 == pytest.approx(MASS * math.sqrt(w * w + ux * ux + uy * uy), rel=1e-15)
    back = virtual_inputs_from_attitude(phi, theta, psi, u1, MASS, G)
    err = max(abs(p - q) for p, q in zip(back, (ux, uy, uz)))
    assert err <= 1e-13  # |U| <= 17: a few ulps of the sums of products
    # eq. (76) box keeps eq. (8) regular and U1 under the 26.55 N thrust limit (Remark 2)
    assert w >= 2.8 - 1e-12 and u1 <= 25.56
    # the tilt acos(cos phi cos theta) = atan(|(U_x, U_y)| / (U_z + g)) <= atan(2 sqrt(2) / 2.8) = 0.790
    tilt = math.acos(math.cos(phi) * math.cos(theta))
    assert tilt == pytest.approx(math.atan(math.hypot(ux, uy) / w), abs=1e-7)  # acos near 1: ~sqrt(ulp)
    assert abs(phi) <= math.atan(2.0 * math.sqrt(2.0) / 2.8) + 1e-12 and abs(theta) <= math.atan(2.0 * math.sqrt(2.0) / 2.8) + 1e-12


@settings(max_examples=100, deadline=None)
@given(phi=st.floats(-1.2, 1.2), theta=st.floats(-1.2, 1.2), psi=st.floats(-3.1, 3.1), u1=st.floats(0.0, 26.55))
def test_eq7_is_the_thrust_column_of_the_zyx_rotation(phi, theta, psi, u1):
    """(U_x, U_y, U_z + g) = R_zyx(psi, theta, phi) e_z U1/m (the frame of eq. (6)); scipy's rotation."""
    col = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()[:, 2] * u1 / MASS
    got = virtual_inputs_from_attitude(phi, theta, psi, u1, MASS, G)
    assert np.allclose(got, (col[0], col[1], col[2] - G), rtol=0.0, atol=1e-13)


# --- the continuous form (docs/paper-notes.md #8) ----------------------------------------------------
# The state where the printed form branches: scenario 2 at 0.0009 s, x leaving saturation at
# 10.126 s with delta_hat_x = -0.226 and a ratio-term rate c + |p sigma|/|delta| + 1/2 = 3e5 1/s at
# |delta| = 1.5e-5, i.e. |p sigma| = 4.5 (p = 1 on the position axes).
ISSUE_DH, ISSUE_PS, ISSUE_DT, WIDTH = -0.226, 4.5, 0.0009, 0.1  # w = 0.05 of |U_x| <= 2


def _step(form, dh, p_sigma, delta, dt=ISSUE_DT, width=WIDTH):
    comp = SaturationCompensator(C_BAR, DELTA_R, form, width)
    comp.value = dh
    comp.advance(p_sigma, delta, dt)
    return comp.value


def test_continuous_compensator_is_continuous_in_delta_at_the_issue_state():
    """delta = +-1e-6 moves one step by O(1e-6) from delta = 0: the slope there is
    dt (1 + |p sigma| |delta_hat| / w^2) ~ 0.09 per unit delta. The printed form, from the same state,
    jumps by ~0.2 between delta = 0 and delta = -1.5e-5 (the branch of docs/paper-notes.md #8)."""
    at_zero = _step("continuous", ISSUE_DH, ISSUE_PS, 0.0)
    for delta in (1e-6, -1e-6):
        check(f"continuous step, delta = {delta:g} vs 0", abs(_step("continuous", ISSUE_DH, ISSUE_PS, delta) - at_zero), 1e-6)
    for sign in (1.0, -1.0):
        check(
            f"continuous, sigma sign {sign:g}",
            abs(_step("continuous", ISSUE_DH, sign * ISSUE_PS, 1e-6) - _step("continuous", ISSUE_DH, sign * ISSUE_PS, 0.0)),
            1e-6,
        )
    jump = abs(_step("printed", ISSUE_DH, ISSUE_PS, -1.5e-5) - _step("printed", ISSUE_DH, ISSUE_PS, 0.0))
    assert jump > 0.1, jump  # the test would see a discontinuity


def test_continuous_compensator_is_continuous_in_delta_hat_at_the_freeze():
    """delta = 0: frozen for |delta_hat| <= delta_r (eq. (15)'s second case, bit for bit), and just above
    the step moves delta_hat by gate * O(dt) with gate = (|delta_hat| - delta_r)/w -> 0: no jump."""
    for dh in (0.0, 0.5 * DELTA_R, -DELTA_R):
        assert _step("continuous", dh, 0.7, 0.0) == dh
    for eps in (1e-9, 1e-7):
        dh = DELTA_R + eps
        moved = abs(_step("continuous", dh, 0.7, 0.0) - dh)
        check(f"continuous, delta_hat = delta_r + {eps:g}", moved, ISSUE_DT * (0.7 + C_BAR * dh) * eps / WIDTH * (1 + 1e-9))
    assert _step("printed", DELTA_R + 1e-9, 0.7, 0.0) - (DELTA_R + 1e-9) > 6e-4  # the printed form jumps there: dt (p sigma - c delta_hat)


def test_continuous_compensator_is_eq15_away_from_the_singular_point():
    """Gate 1 (|delta| >= w or |delta_hat| >= delta_r + w): at delta = 0 the step equals the printed one
    exactly; for |delta| = 100 w the decay rates differ by the factor w^2/(delta^2 + w^2), so the steps
    agree to ~1e-4 relative; the step is the exact solution with decay g a and drive g b."""
    for dh in (0.3, -0.226, DELTA_R + WIDTH):
        assert _step("continuous", dh, -0.7, 0.0) == _step("printed", dh, -0.7, 0.0)
    for delta in (10.0, -10.0):
        a, b = _step("continuous", 0.3, -0.7, delta, dt=DT), _step("printed", 0.3, -0.7, delta, dt=DT)
        check(f"continuous vs printed at delta = {delta:g}", abs(a - b) / abs(b), 2e-4)
    dh, ps, delta = 0.03, 0.4, 0.02  # gate = 0.2 from delta, 0.29 from delta_hat
    gate = max(abs(delta), abs(dh) - DELTA_R) / WIDTH
    a = gate * (C_BAR + (abs(ps * delta) + 0.5 * delta**2) / (delta**2 + WIDTH**2))
    expected = dh * math.exp(-a * DT) + gate * (ps + delta) / a * (1.0 - math.exp(-a * DT))
    assert _step("continuous", dh, ps, delta, dt=DT) == pytest.approx(expected, rel=1e-14)


def test_continuous_compensator_under_steady_saturation_is_the_printed_fixed_point():
    """sigma = 0, constant |delta| >> w: delta_hat -> delta / (c + 1/2) as the printed form (within w^2/delta^2)."""
    comp = SaturationCompensator(C_BAR, DELTA_R, "continuous", WIDTH)
    for _ in range(3000):
        comp.advance(0.0, -3.0, DT)
    exact = -3.0 / (C_BAR + 0.5 * 9.0 / (9.0 + WIDTH**2))
    assert comp.value == pytest.approx(exact, rel=1e-10)
    check("continuous fixed point vs printed delta/(c+1/2)", abs(comp.value - (-3.0 / 2.5)) / 1.2, 0.5 * WIDTH**2 / 9.0 / 2.5)


def test_continuous_compensator_keeps_the_printed_capture_at_saturation_onset():
    """The onset of figure-eight-gusts' y saturation (docs/paper-notes.md #8), synthetic: delta ramps from 0
    to -2 m/s^2 at -0.03 per 0.009 s step (the flight's -3.3 m/s^3), p sigma from -0.1 to -0.5, held 2.7 s,
    then the saturation ends (delta = 0). The continuous form's gate and delta^2 + w^2 act only while
    |delta| < w, i.e. for the first 3 steps: delta_hat stays within 2e-3 (measured 1.45e-3, at the 2nd-3rd
    step) of the printed form's over the whole 3.6 s, while |delta_hat| grows to 0.9. The printed capture
    is kept; what the two forms do not share is only the exit through 0 < |delta| < w (replayed on the
    flight itself in tests/test_runner.py)."""
    dt = 0.009
    printed, continuous = SaturationCompensator(C_BAR, DELTA_R, "printed", WIDTH), SaturationCompensator(C_BAR, DELTA_R, "continuous", WIDTH)
    worst, peak = 0.0, 0.0
    for k in range(400):
        delta = -min(2.0, 0.03 * k) if k < 300 else 0.0
        p_sigma = -0.1 - 0.4 * min(1.0, k * dt / 1.5)
        printed.advance(p_sigma, delta, dt)
        continuous.advance(p_sigma, delta, dt)
        worst, peak = max(worst, abs(printed.value - continuous.value)), max(peak, abs(printed.value))
    assert peak > 0.85  # the compensator did capture a large saturation error
    check("onset capture: |continuous - printed| delta_hat", worst, 2e-3)
