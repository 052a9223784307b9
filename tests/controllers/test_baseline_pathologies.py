"""The baseline pathologies and the law changes that remove their causes
(docs/baselines.md): TSMC's cascade-sized guard and PID's braking loop (first round); TSMC's and
FGTSMC's feasible attitude reference, FGTSMC's cascade-sized guard and their braking surface (second
round). Unit tests check the closed forms; short flights per fix show the mechanism is the one named,
by flying the law with and without the change."""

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


def test_tsmc_excursion_at_the_stage_change_is_bounded_by_the_guard_and_removed_by_the_feasible_reference():
    """Scenario 1 from the reference: at 2 pi the x-velocity jump tilts the roll demand by 0.22 rad; with the
    linear filter and the 1 mm guard y left by 0.999 m, with the cascade-sized guard (lambda <= K_att / w)
    by 0.40 m; the feasible reference (the filter within the torque limit) keeps it at 0.011 m, with
    either guard (0.012 m with 1 mm): the clipped feed-forward was the larger cause."""
    short = dataclasses.replace(get_scenario("1"), duration=12.0)

    def excursion(**gains):
        return _window_max(fly("tsmc", short, start="reference", gains=make_gains("tsmc", **gains)), 1, 2 * math.pi, 12.0)

    assert excursion(e_min_position=1e-3, feasible_reference=False, braking_surface=False) > 0.9
    assert excursion(feasible_reference=False, braking_surface=False) < 0.45
    assert excursion() < 0.03
    assert excursion(e_min_position=1e-3) < 0.03


def _step_response(a_max: float, step: float, n: int = 200, dt: float = 0.009):
    from quadctl.controllers.filters import CommandFilter, CommandFilterGains

    f = CommandFilter(CommandFilterGains(), dt, acceleration_limit=a_max)
    f.output(0.0)
    f.advance(0.0)
    out = []
    for _ in range(n):
        out.append(f.output(step))
        f.advance(step)
    return np.array(out)  # (value, mean rate, mean acceleration) per step


def test_limited_command_filter_keeps_its_acceleration_and_does_not_overshoot():
    """The 0.33 rad phi_d step of figure-eight-gusts at 6 s: the linear filter asks 150 rad/s^2 over the
    first 9 ms step (528 rad/s^2 at its start); the limited one stays within a = 42.7 rad/s^2, reaches the
    step without overshoot, and its value integrates its own rate (the state the kernels keep)."""
    a = 42.7
    linear, limited = _step_response(math.inf, -0.33), _step_response(a, -0.33)
    assert np.abs(linear[:, 2]).max() > 140.0
    assert np.abs(limited[:, 2]).max() <= a * (1 + 1e-12)
    assert limited[:, 0].min() >= -0.33 * (1 + 2e-3)  # no overshoot beyond the braking's discretization (0.1 %)
    assert limited[-1, 0] == pytest.approx(-0.33, abs=1e-6)
    np.testing.assert_allclose(np.diff(limited[:, 0]), limited[:-1, 1] * 0.009, rtol=0, atol=1e-12)
    # the fastest a-limited move of 0.33 rad takes 2 sqrt(0.33 / a) = 0.176 s; the braking-capped rate adds little
    settle = 0.009 * np.argmax(np.abs(limited[:, 0] + 0.33) < 0.01 * 0.33)
    assert 0.17 < settle < 0.35


def test_limited_command_filter_is_the_linear_one_same_on_small_commands():
    """Within a / k^2 and a, the exact linear (ZOH) step is taken: a 0.02 rad step (wn^2 0.02 = 32 < 42.7)
    gives the linear filter's outputs to rounding (the limited state moves by its mean rate and acceleration)."""
    linear, limited = _step_response(math.inf, 0.02), _step_response(42.7, 0.02)
    np.testing.assert_allclose(limited, linear, rtol=0, atol=1e-13)
    assert not np.array_equal(_step_response(42.7, 0.2), _step_response(math.inf, 0.2))  # 0.2 rad: the limit acts


def test_fgtsmc_guard_is_the_cascade_rule_at_its_gain_on_the_surface():
    from quadctl.controllers.fgtsmc import FgtsmcGains

    g = FgtsmcGains()
    r = g.q / g.p
    rate = g.k_min_fraction * min(g.k_max_attitude[:2]) / g.boundary_layer  # K_min / w, 4.1 1/s
    for beta, e_min in zip(g.beta_position, g.position_guard()):
        assert beta * r * e_min ** (r - 1.0) == pytest.approx(rate, rel=1e-12)
    assert 0.05 < g.position_guard()[0] < 0.08  # 6.3 cm with the tuned gains
    assert FgtsmcGains(e_min_position=1e-3).position_guard() == (1e-3,) * 3
    with pytest.raises(ConfigError, match="e_min_position"):
        FgtsmcGains(e_min_position=0.0)


def test_tsmc_feasible_reference_limit_is_the_torque_limit_less_the_switching_term():
    from quadctl.controllers.fgtsmc import FgtsmcGains
    from quadctl.controllers.tsmc import feasible_reference_limits
    from quadctl.runner import nominal_params

    p = nominal_params()
    g = TsmcGains()
    for a, tau, j, k in zip(g.reference_acceleration_limits(p), p.limits.torque_max, p.inertia, g.k_attitude):
        assert a == pytest.approx(tau / j - k, rel=1e-12)
        assert 40.0 < a < 45.0  # 1 N m / 0.0211 kg m^2 - 4.66 rad/s^2
    f = FgtsmcGains()
    assert feasible_reference_limits(f.loop, True, p, f.k_max_attitude)[0] == pytest.approx(1.0 / p.inertia[0] - f.k_max_attitude[0])
    assert TsmcGains(feasible_reference=False).reference_acceleration_limits(p) == (math.inf, math.inf)
    strong = TsmcGains(k_attitude=(60.0, 60.0, 60.0)).reference_acceleration_limits(p)  # K alone above tau/J
    assert strong[0] == pytest.approx(0.5 / p.inertia[0], rel=1e-12)  # the floor: half the authority
    with pytest.raises(ConfigError, match="acceleration_limit"):
        make_gains("tsmc", **{"loop": dataclasses.replace(g.loop, attitude_filter=dataclasses.replace(g.loop.attitude_filter, acceleration_limit=-1.0))})


def _world_y_error(controller: str, name: str, duration: float, start: float, feasible: bool) -> float:
    """max |y - y_d| after ``start`` s; ``feasible`` False: the law before the second round (the
    linear command filter and the textbook surface; FGTSMC also its 1 mm position guard)."""
    from quadctl.resources import scenario_file

    before = {"feasible_reference": False, "braking_surface": False} | ({"e_min_position": 1e-3} if controller == "fgtsmc" else {})
    r = fly(controller, str(scenario_file(f"{name}.toml")), duration=duration, set_gains={} if feasible else before)
    e = np.abs(r.position[:, 1] - r.reference_position[:, 1])
    return float(e[r.time >= start].max())


def test_tsmc_figure_eight_gusts_departure_removed_by_the_feasible_reference():
    """figure-eight-gusts cut at 8 s (the departure starts with the figure-eight at 6 s). Linear filter:
    max |y - y_d| after 6 s 6.97 m (9.71 m over the whole flight, ESI y 298); feasible reference:
    0.048 m (0.98 m over the whole flight, at the 16 s turbulence beyond eq. (76); ESI y 2.22)."""
    assert _world_y_error("tsmc", "figure-eight-gusts", 8.0, 6.0, True) < 0.1
    assert _world_y_error("tsmc", "figure-eight-gusts", 8.0, 6.0, False) > 3.0


def test_fgtsmc_waypoints_dryden_departure_removed_by_the_feasible_reference():
    """waypoints-dryden cut at 12 s (the departure starts at 9.3 s, ESI y 145 over the full flight).
    Linear filter and 1 mm guard: max |y - y_d| after 5 s 1.00 m; feasible reference and cascade-sized
    guard (and the braking surface): 0.074 m (ESI y 0.025 over the full flight)."""
    assert _world_y_error("fgtsmc", "waypoints-dryden", 12.0, 5.0, True) < 0.12
    assert _world_y_error("fgtsmc", "waypoints-dryden", 12.0, 5.0, False) > 0.6


def test_the_kernels_one_pass_surfaces_are_the_value_and_drift_bit_for_bit():
    # The sliding kernel computes sigma and its drift (or equivalent) in one pass, beta |e|^r and
    # sqrt(2 a |e|) once: the same operations, so exactly the separate functions' numbers.
    from quadctl.controllers.surfaces import (
        braking_nonsingular_equivalent, braking_nonsingular_surface, braking_nonsingular_value,
        braking_terminal_drift, braking_terminal_surface, braking_terminal_value,
    )  # fmt: skip

    beta, r, e_min, ns_r = 1.807157, 0.6, 0.026, 5 / 3
    for a in (1.2, math.inf):
        for e in (0.0, 1e-4, -0.02, 0.2, -0.21, 0.65, -2.0, 7.5):
            for de in (0.0, 0.3, -1.1):
                value, drift = braking_terminal_surface(e, de, beta, r, beta * r, r - 1, e_min, a)
                assert value == braking_terminal_value(e, de, beta, r, a)
                assert drift == braking_terminal_drift(e, de, beta, r, beta * r, r - 1, e_min, a)
                value, equivalent = braking_nonsingular_surface(e, de, beta, ns_r, -beta / ns_r, 2 - ns_r, a)
                assert value == braking_nonsingular_value(e, de, beta, ns_r, a)
                assert equivalent == braking_nonsingular_equivalent(e, de, beta, ns_r, -beta / ns_r, 2 - ns_r, a)


def test_braking_terminal_surface_is_terminal_near_zero_and_brakes_at_a_beyond():
    from quadctl.controllers.surfaces import braking_terminal_drift, braking_terminal_value, terminal_drift, terminal_value

    beta, r, a, e_min = 1.807157, 0.6, 1.2, 0.026
    joint = (beta / math.sqrt(2 * a)) ** (1 / (0.5 - r))  # beta e^r = sqrt(2 a e): 0.21 m
    assert 0.15 < joint < 0.3
    for e in (0.0, 1e-3, -0.05, 0.9 * joint, -0.99 * joint):  # inside: the textbook surface, bit for bit
        assert braking_terminal_value(e, 0.3, beta, r, a) == terminal_value(e, 0.3, beta, r)
        assert braking_terminal_drift(e, 0.3, beta, r, beta * r, r - 1, e_min, a) == terminal_drift(e, 0.3, beta * r, r - 1, e_min)
    h = 1e-9
    assert braking_terminal_value(joint + h, 0.0, beta, r, a) == pytest.approx(terminal_value(joint, 0.0, beta, r), abs=1e-7)  # continuous
    for e in (2 * joint, 0.65, -2.0):  # on sigma = 0 beyond the joint: speed v = sqrt(2 a |e|), v dv/d|e| = a
        v = -braking_terminal_value(e, 0.0, beta, r, a)
        assert abs(v) == pytest.approx(math.sqrt(2 * a * abs(e)), rel=1e-12)
        assert abs(v) < beta * abs(e) ** r  # slower than the terminal approach
        dv_de = -braking_terminal_drift(e, 1.0, beta, r, beta * r, r - 1, e_min, a)  # d(speed term)/de
        assert abs(v) * abs(dv_de) == pytest.approx(a, rel=1e-12)
    assert braking_terminal_value(-3.0, 0.1, beta, r, math.inf) == terminal_value(-3.0, 0.1, beta, r)  # a = inf: off
    from quadctl.controllers.surfaces import TerminalSurface

    s = TerminalSurface(beta, r, e_min, a)  # the Python form is the same compiled pieces
    for e, de in ((0.05, 0.2), (-1.3, 0.4), (2.0, -0.7)):
        assert s.value(e, de) == braking_terminal_value(e, de, beta, r, a)
        assert s.equivalent(e, de) == -braking_terminal_drift(e, de, beta, r, beta * r, r - 1, e_min, a)
    with pytest.raises(ConfigError, match="braking_reserve"):
        TsmcGains(braking_reserve=2.0)
    assert TsmcGains().loop.virtual_limits.ux_max - 0.8 == pytest.approx(1.2)


def test_braking_surface_bounds_the_x_step_and_take_off_overshoots():
    """Scenario 2 cut at 14 s (the 2 m x step at 10 s with d_x = +0.77 m/s^2 along the move) and scenario 1
    cut at 4 s (the take-off, d_y along the climb), feasible reference on. Textbook surface: x overshoot
    0.573 m (TSMC) / 0.923 m (FGTSMC), take-off y overshoot 0.391 / 0.525 m; braking surface: 0.223 / 0.340
    and 0.137 / 0.152 m."""
    s2 = dataclasses.replace(get_scenario("2"), duration=14.0)
    s1 = dataclasses.replace(get_scenario("1"), duration=4.0)
    for controller, textbook_x, textbook_y in (("tsmc", 0.5, 0.35), ("fgtsmc", 0.8, 0.45)):

        def overshoots(braking: bool) -> tuple[float, float]:
            gains = make_gains(controller, braking_surface=braking)
            r2, r1 = fly(controller, s2, gains=gains), fly(controller, s1, gains=gains)
            x_over = float((r2.position[:, 0] - r2.reference_position[:, 0])[r2.time >= 10.0].max())
            return x_over, _window_max(r1, 1, 2.0, 4.0)

        x_b, y_b = overshoots(True)
        x_t, y_t = overshoots(False)
        assert x_b < 0.4 and y_b < 0.2, controller
        assert x_t > textbook_x and y_t > textbook_y, controller


def test_braking_nonsingular_surface_brakes_at_a_beyond_its_joint():
    """NTSMC: sigma = g(e) + (1/beta) sig(de)^r, r = p/q; on sigma = 0 the speed is (beta |g|)^(1/r), and the
    braking g = sign(e) (2 a |e|)^(r/2) / beta makes it sqrt(2 a |e|) beyond the joint where that g is below
    |e| (0.14 m with the tuned beta and a = 1.2 m/s^2)."""
    from quadctl.controllers.surfaces import (
        braking_nonsingular_equivalent,
        braking_nonsingular_value,
        nonsingular_terminal_equivalent,
        nonsingular_terminal_value,
    )

    beta, r, a = 2.876204, 5 / 3, 1.2
    gain, eq_power = -beta / r, 2 - r
    joint = ((2 * a) ** (r / 2) / beta) ** (1 / (1 - r / 2))  # |e| = (2 a |e|)^(r/2) / beta: 0.14 m
    assert 0.1 < joint < 0.2
    for e in (0.0, 0.01, -0.9 * joint):  # inside: the textbook surface, bit for bit
        assert braking_nonsingular_value(e, 0.3, beta, r, a) == nonsingular_terminal_value(e, 0.3, beta, r)
        assert braking_nonsingular_equivalent(e, 0.3, beta, r, gain, eq_power, a) == nonsingular_terminal_equivalent(0.3, gain, eq_power)
    assert braking_nonsingular_value(joint * (1 + 1e-9), 0.0, beta, r, a) == pytest.approx(joint, rel=1e-7)  # continuous
    for e in (0.65, -2.0):
        speed = (2 * a * abs(e)) ** 0.5
        de = -math.copysign(speed, e)
        assert braking_nonsingular_value(e, de, beta, r, a) == pytest.approx(0.0, abs=1e-12)  # sqrt(2 a |e|) is on sigma = 0
        assert speed < (beta * abs(e)) ** (1 / r)  # slower than the textbook approach
        # the error acceleration that holds sigma = 0 there has magnitude a: the approach brakes at a
        assert abs(braking_nonsingular_equivalent(e, de, beta, r, gain, eq_power, a)) == pytest.approx(a, rel=1e-9)
    assert braking_nonsingular_value(-3.0, 0.1, beta, r, math.inf) == nonsingular_terminal_value(-3.0, 0.1, beta, r)


def test_ntsmc_braking_surface_bounds_the_x_step_overshoot():
    """Scenario 2 cut at 14 s: NTSMC's x overshoot after the 10 s step is 0.643 m with the textbook surface
    and 0.180 m with the braking one (scenario 2 ESI x 0.55 -> 0.175)."""
    s2 = dataclasses.replace(get_scenario("2"), duration=14.0)

    def overshoot(braking: bool) -> float:
        r = fly("ntsmc", s2, gains=make_gains("ntsmc", braking_surface=braking))
        return float((r.position[:, 0] - r.reference_position[:, 0])[r.time >= 10.0].max())

    assert overshoot(True) < 0.25
    assert overshoot(False) > 0.55
