"""Issue 15 item 4: the two baseline pathologies and the law changes that remove their causes
(docs/baselines.md). Unit tests check the closed forms; two short flights per fix show the mechanism
is the one named, by flying the law with and without the change."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadctl.controllers import make_gains
from quadctl.controllers.pid import PidGains, braking_error
from quadctl.controllers.tsmc import TsmcGains
from quadctl.errors import ConfigError
from quadctl.runner import fly
from quadctl.scenarios import get_scenario


def test_tsmc_guard_caps_the_position_surface_gain_at_the_attitude_reaching_rate():
    g = TsmcGains()
    r = g.q / g.p
    rate = min(g.k_attitude[:2]) / g.boundary_layer
    for beta, e_min in zip(g.beta_position, g.position_guard()):
        assert beta * r * e_min ** (r - 1.0) == pytest.approx(rate, rel=1e-12)  # lambda(e_min) = K_att / w
    assert 0.01 < g.position_guard()[0] < 0.05  # 2.6 cm with the tuned gains, not the old 1 mm
    assert TsmcGains(e_min_position=1e-3).position_guard() == (1e-3, 1e-3, 1e-3)  # a number overrides the rule
    with pytest.raises(ConfigError, match="e_min_position"):
        TsmcGains(e_min_position=-1.0)


def test_braking_error_is_linear_near_zero_and_a_c1_square_root_law_beyond():
    k, a = 1.7, 1.2
    d = a / k**2
    for e in (0.0, 0.3 * d, -0.99 * d, d):
        assert braking_error(e, k, a) == e
    h = 1e-7
    assert braking_error(d + h, k, a) == pytest.approx(d, abs=1e-6)  # value continuous at the joint
    assert (braking_error(d + h, k, a) - braking_error(d, k, a)) / h == pytest.approx(1.0, rel=1e-4)  # slope too
    # beyond the joint the velocity demand v = k e_b satisfies d(v^2/2)/d|e| = a: following it brakes at exactly a
    for e in (2 * d, 5.0, -3.0):
        v = k * braking_error(e, k, a)
        dv = k * (braking_error(e + 1e-6, k, a) - braking_error(e - 1e-6, k, a)) / 2e-6
        assert v * dv * math.copysign(1.0, e) == pytest.approx(a, rel=1e-6)
        assert abs(braking_error(e, k, a)) < abs(e)
    assert braking_error(-4.0, k, math.inf) == -4.0  # braking_limit = False: the linear PD


def test_pid_braking_reserve_is_checked_against_the_virtual_limits():
    with pytest.raises(ConfigError, match="braking_reserve"):
        PidGains(braking_reserve=2.0)  # |U_x| <= 2 m/s^2 would leave nothing to brake with


def _window_max(result, axis: int, start: float, end: float) -> float:
    e = np.abs(result.position[:, axis] - result.reference_position[:, axis])
    t = result.time
    return float(e[(t >= start) & (t < end)].max())


def test_pid_take_off_overshoot_is_bounded_by_the_braking_law():
    """Scenario 1 from the origin: the climb to (2, 2, 2) m overshot y by 0.85 m at 3 s with the linear PD
    (it brakes only when kd v > kp |e|, and d_y = 0.8 m/s^2 eats the 2 m/s^2 limit); the braking law
    plans the stop with 2 - 0.8 m/s^2 and overshoots 0.16 m."""
    short = dataclasses.replace(get_scenario("1"), duration=4.0)
    braking = _window_max(fly("pid", short), 1, 2.0, 4.0)
    linear = _window_max(fly("pid", short, gains=make_gains("pid", braking_limit=False)), 1, 2.0, 4.0)
    assert braking < 0.25
    assert linear > 0.7


def test_tsmc_excursion_at_the_stage_change_is_bounded_by_the_guard():
    """Scenario 1 from the reference: at 2 pi the x-velocity jump tilts the roll demand by 0.22 rad; with the
    1 mm guard the terminal term (gain 17 1/s) saturated U_y for 2 s and y left by 0.999 m; with the
    cascade-sized guard (lambda <= K_att / w) the excursion stays under 0.45 m (0.40 measured)."""
    short = dataclasses.replace(get_scenario("1"), duration=12.0)
    guarded = _window_max(fly("tsmc", short, start="reference"), 1, 2 * math.pi, 12.0)
    old = _window_max(fly("tsmc", short, start="reference", gains=make_gains("tsmc", e_min_position=1e-3)), 1, 2 * math.pi, 12.0)
    assert guarded < 0.45
    assert old > 0.9
