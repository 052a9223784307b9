"""The four baselines' pieces against closed forms (docs/baselines.md).

Terminal surfaces: their equivalent accelerations hold the surface still, and on the surface the
error reaches 0 in the closed-form finite time; the TSMC singularity guard bounds the drift; the
fuzzy scheduler is a partition of unity whose output is the bilinear interpolation of its rule
table; PID's conditional integration; the sliding attitude law inverts eq. (6).
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadctl.controllers import BUILTIN_CONTROLLERS, make_gains
from quadctl.controllers.fgtsmc import FuzzyScheduledGain
from quadctl.controllers.functions import Switching, sig
from quadctl.controllers.fuzzy import INPUT_SETS, FuzzyScheduler, FuzzySystem, Triangle, infer
from quadctl.controllers.pid import _PidAxis
from quadctl.controllers.surfaces import NonsingularTerminalSurface, TerminalSurface
from quadctl.controllers.double_loop import AttitudeReference
from quadctl.controllers.tsmc import ConstantGain, SlidingAttitudeLaw, SlidingAxis
from quadctl.errors import ConfigError
from quadctl.params import VehicleParams
from quadctl.plant.analytic import eq6_rhs
from quadctl.state import State

FAST = settings(max_examples=60, deadline=None)
unit = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)
wide = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)


@FAST
@given(e=st.floats(-2.0, 2.0), de=st.floats(-3.0, 3.0).filter(lambda v: abs(v) > 1e-3), beta=st.floats(0.2, 10.0))
def test_nonsingular_equivalent_holds_the_surface_still(e, de, beta):
    """d sigma/dt = de + (r/beta)|de|^(r-1) dde = 0 at dde = equivalent (Feng et al. 2002)."""
    s = NonsingularTerminalSurface(beta, 5 / 3)
    dde = s.equivalent(e, de)
    dsigma = de + s.power / beta * abs(de) ** (s.power - 1.0) * dde
    assert abs(dsigma) <= 1e-12 * max(1.0, abs(de))


def test_nonsingular_equivalent_is_finite_at_zero_rate():
    """The power 2 - r > 0: dde_eq -> 0 as de -> 0 (no singularity), bounded by beta/r |de|^(2-r)."""
    s = NonsingularTerminalSurface(2.0, 5 / 3)
    for de in (1e-2, 1e-6, 1e-12, 0.0):
        assert abs(s.equivalent(0.3, de)) <= 2.0 / s.power * abs(de) ** (2.0 - s.power) + 1e-300


def _reach_time(rate, e0: float, dt: float) -> float:
    """Integrate de/dt = rate(e) by RK4 from e0 until e changes sign or |e| < 1e-9."""
    e, t = e0, 0.0
    while abs(e) > 1e-9 and t < 100.0:
        k1 = rate(e)
        k2 = rate(e + dt / 2 * k1)
        k3 = rate(e + dt / 2 * k2)
        k4 = rate(e + dt * k3)
        new = e + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if new * e <= 0.0:
            return t + dt * abs(e) / (abs(e) + abs(new))
        e, t = new, t + dt
    return t


@pytest.mark.parametrize("e0, beta", [(0.5, 1.0), (2.0, 0.5), (0.05, 4.0)])
def test_on_the_terminal_surface_the_error_vanishes_in_closed_form_time(e0, beta):
    """sigma = 0: de = -beta sig(e)^r, so t_reach = |e0|^(1-r) / (beta (1 - r)), r = q/p = 3/5."""
    r = 3 / 5
    s = TerminalSurface(beta, r, 1e-3)
    t = _reach_time(lambda e: s.value(e, 0.0) * -1.0, e0, 1e-4)  # value(e, 0) = beta sig(e)^r
    exact = abs(e0) ** (1 - r) / (beta * (1 - r))
    assert t == pytest.approx(exact, rel=2e-3)


@pytest.mark.parametrize("e0, beta", [(0.5, 1.0), (2.0, 0.5), (0.05, 4.0)])
def test_on_the_nonsingular_surface_the_error_vanishes_in_closed_form_time(e0, beta):
    """sigma = 0: de = -sign(e)|beta e|^(1/r), t_reach = |e0|^(1-1/r) / (beta^(1/r) (1 - 1/r)), r = 5/3."""
    r = 5 / 3
    s = NonsingularTerminalSurface(beta, r)
    rate = lambda e: -math.copysign(abs(beta * e) ** (1 / r), e)  # noqa: E731
    assert s.value(e0, rate(e0)) == pytest.approx(0.0, abs=1e-12)  # that rate is on the surface
    t = _reach_time(rate, e0, 1e-4)
    assert t == pytest.approx(abs(e0) ** (1 - 1 / r) / (beta ** (1 / r) * (1 - 1 / r)), rel=2e-3)


@FAST
@given(e=st.floats(0.01, 2.0), de=st.floats(-3.0, 3.0), dde=st.floats(-5.0, 5.0), beta=st.floats(0.2, 10.0))
def test_terminal_drift_is_the_time_derivative_away_from_the_guard(e, de, dde, beta):
    """d/dt (de + beta sig(e)^r) = dde + drift(e, de), by central difference along (e, de)."""
    s = TerminalSurface(beta, 0.6, 1e-3)
    h = 1e-6
    numeric = (s.value(e + h * de, de + h * dde) - s.value(e - h * de, de - h * dde)) / (2 * h)
    assert numeric == pytest.approx(dde + s.drift(e, de), rel=1e-5, abs=1e-6)
    assert s.equivalent(e, de) == -s.drift(e, de)


def test_terminal_guard_caps_the_singular_term():
    """Below e_min the drift is beta r e_min^(r-1) de: finite at e = 0, where the textbook law is infinite."""
    beta, r, e_min, de = 2.0, 0.6, 1e-3, 0.7
    s = TerminalSurface(beta, r, e_min)
    cap = beta * r * e_min ** (r - 1.0) * de
    for e in (0.0, 1e-9, -5e-4, e_min):
        assert s.drift(e, de) == pytest.approx(cap, rel=1e-12)
    assert abs(s.drift(2 * e_min, de)) < abs(cap)


@FAST
@given(x=unit)
def test_fuzzy_sets_are_a_partition_of_unity(x):
    degrees = [m.degree(x) for m in INPUT_SETS]
    assert sum(degrees) == pytest.approx(1.0, abs=1e-12)
    assert sum(d > 0.0 for d in degrees) <= 2


@FAST
@given(sigma=wide, dsigma=wide)
def test_fuzzy_scheduler_equals_the_reference_inference_and_is_even(sigma, dsigma):
    system = FuzzySystem()
    fast = FuzzyScheduler(system).level(sigma, dsigma)
    assert fast == pytest.approx(infer(system, sigma, dsigma).output, abs=1e-12)
    assert fast == pytest.approx(FuzzyScheduler(system).level(-sigma, -dsigma), abs=1e-12)
    assert 0.0 <= fast <= 1.0


def test_fuzzy_level_with_three_firing_sets_equals_the_reference_inference():
    # The hot-loop level finds the firing dsigma sets once when at most two fire (INPUT_SETS); wider,
    # overlapping sets (more fire at 0.1) take its general path: both equal infer().
    wide_sets = tuple(Triangle(t.label, t.left - 0.4, t.peak, t.right + 0.4) for t in INPUT_SETS)
    for system in (FuzzySystem(), FuzzySystem(sets=wide_sets)):
        sched = FuzzyScheduler(system)
        for sigma in (-1.3, -0.6, -0.25, 0.0, 0.1, 0.37, 0.5, 0.95):
            for dsigma in (-0.8, -0.1, 0.0, 0.1, 0.6, 1.4):
                assert sched.level(sigma, dsigma) == pytest.approx(infer(system, sigma, dsigma).output, abs=1e-12)
    assert sum(t.degree(0.1) > 0.0 for t in wide_sets) > 2  # the general path was taken


def test_fuzzy_output_is_the_rule_table_at_the_peaks_and_bilinear_between():
    system = FuzzySystem()
    table = system.consequents()
    peaks = [m.peak for m in INPUT_SETS]
    sched = FuzzyScheduler(system)
    for i, a in enumerate(peaks):
        for j, b in enumerate(peaks):
            assert sched.level(a, b) == pytest.approx(table[i][j], abs=1e-12)
    # midway between four peaks: the mean of the four table entries
    assert sched.level(0.25, 0.75) == pytest.approx((table[2][3] + table[2][4] + table[3][3] + table[3][4]) / 4, abs=1e-12)
    assert sched.level(0.0, 0.0) == 0.0  # ZO x ZO: K = K_min on the surface at rest


def test_fuzzy_rule_table_is_validated():
    with pytest.raises(ConfigError, match="rule output 'HUGE'"):
        FuzzySystem(rules=tuple(tuple("HUGE" for _ in range(5)) for _ in range(5)))
    with pytest.raises(ConfigError, match="rules"):
        FuzzySystem(rules=(("ZO",) * 5,) * 4)


def test_fuzzy_gain_stays_between_k_min_and_k_max_and_uses_the_backward_difference():
    g = FuzzyScheduledGain(FuzzyScheduler(FuzzySystem()), 2.0, 10.0, 1.0, 5.0, 0.01)
    assert g.value(0.0) == 2.0 and g.rate(0.3) == 0.0  # first step: no rate yet
    g.advance(0.0)
    assert g.rate(0.05) == pytest.approx(5.0)  # (0.05 - 0) / 0.01
    # sigma = 0.05: ZO 0.9, PS 0.1; dsigma/dt normalized = 1: PB. Rules ZO x PB = M (0.5), PS x PB = VB (1)
    assert g.value(0.05) == pytest.approx(2.0 + 8.0 * (0.9 * 0.5 + 0.1 * 1.0))
    for s in (-5.0, -0.2, 0.0, 0.4, 9.0):
        assert 2.0 <= g.value(s) <= 10.0


def test_pid_integrates_only_when_it_does_not_deepen_saturation():
    axis = _PidAxis(kp=4.0, ki=1.0, kd=2.0, c=1.0, f=1.0)
    assert axis.control(0.5, 0.1, 0.3, 2.0) == pytest.approx(2.0 - 4.0 * 0.5 - 0.0 - 2.0 * (0.1 - 0.3))
    axis.after_step(delta=0.0, dt=0.01)  # unsaturated: integrate
    assert axis.integral == pytest.approx(0.005)
    axis.after_step(delta=0.2, dt=0.01)  # delta e > 0: saturated the way e pushes: freeze
    assert axis.integral == pytest.approx(0.005)
    axis.after_step(delta=-0.2, dt=0.01)  # saturated, but e pulls it back out: integrate
    assert axis.integral == pytest.approx(0.010)


def test_sliding_attitude_law_inverts_eq6():
    """Fed through eq. (6) with no disturbance, the torques give exactly ref'' + dde_eq - K switch(sigma)."""
    p = VehicleParams()
    switch = Switching("tanh", 1.0)

    def axis():
        return SlidingAxis(TerminalSurface(2.0, 0.6, 1e-3), ConstantGain(3.0), switch)

    law = SlidingAttitudeLaw((axis(), axis(), axis()), p)
    s = State(0.1, -0.2, 1.0, 0.05, -0.08, 0.3, 0.2, 0.1, -0.3, 0.4, -0.6, 0.9)
    a = AttitudeReference(0.02, -0.01, 0.25, 0.1, 0.2, -0.1, 1.5, -2.0, 0.7)
    u2, u3, u4 = law.torques(s, a)
    rhs = eq6_rhs(list(s), (15.0, u2, u3, u4), (0.0,) * 6, p)
    errors = ((s.phi - a.phi, s.dphi - a.dphi, a.ddphi), (s.theta - a.theta, s.dtheta - a.dtheta, a.ddtheta), (s.psi - a.psi, s.dpsi - a.dpsi, a.ddpsi))
    for (e, de, ref_acc), acc in zip(errors, rhs[9:12]):
        surface = TerminalSurface(2.0, 0.6, 1e-3)
        wanted = ref_acc + surface.equivalent(e, de) - 3.0 * switch(surface.value(e, de))
        assert acc == pytest.approx(wanted, rel=1e-12, abs=1e-12)


def test_sig_is_what_the_surfaces_use():
    assert NonsingularTerminalSurface(2.0, 5 / 3).value(0.1, -0.4) == pytest.approx(0.1 + sig(-0.4, 5 / 3) / 2.0)
    assert TerminalSurface(2.0, 0.6, 1e-3).value(-0.1, 0.4) == pytest.approx(0.4 + 2.0 * sig(-0.1, 0.6))


BASELINES = [name for name in BUILTIN_CONTROLLERS if name != "ndob-afntsm"]


def test_every_baseline_is_registered():
    assert set(BASELINES) == {"pid", "ntsmc", "tsmc", "fgtsmc"}


@pytest.mark.parametrize("name", BASELINES)
def test_baseline_gains_reject_a_negative_gain(name):
    gains = make_gains(name)
    field = next(f for f in ("kp_position", "beta_position") if hasattr(gains, f))
    bad = {field: (-1.0, 1.0, 1.0)}
    with pytest.raises(ConfigError, match=rf"{field}\[x\]"):
        make_gains(name, **bad)


def test_controller_names_order_does_not_depend_on_import_order():
    """Importing fgtsmc and pid before anything else (a fresh interpreter) leaves the order fixed."""
    import subprocess
    import sys

    code = "import quadctl.controllers.fgtsmc, quadctl.controllers.pid; from quadctl.controllers import controller_names; print(controller_names()[:5])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == str(["ndob-afntsm", "pid", "ntsmc", "tsmc", "fgtsmc"])  # installed packages' controllers follow
