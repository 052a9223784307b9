"""Trajectory library (quadctl.trajectories): exact derivatives against finite differences, minimum-snap
joints, waypoints and its closed-form cost, circle/helix/figure-eight geometry, scenarios built from
trajectories (and from any object with position/velocity/acceleration/yaw), parameter errors."""

from __future__ import annotations

import math
import re
from fractions import Fraction

import numpy as np
import pytest
from scipy.linalg import null_space

from quadctl.errors import ConfigError
from quadctl.runner import fly
from quadctl.scenarios import Scenario, scenario_from
from quadctl.trajectories import Circle, FigureEight, Helix, Lissajous, MinimumSnap, SmoothStep, Trajectory, TrajectoryLike
from quadctl.trajectories.polynomial import _constraints, evaluate_pieces, septic_spline_coefficients, snap_gram

WAYPOINTS = [(0.0, 0.0, 1.0), (1.0, 0.5, 1.5), (2.0, -1.0, 1.0), (0.5, 2.0, 2.0), (0.0, 0.0, 1.2)]
TIMES = [0.0, 2.0, 3.5, 6.0, 10.0]

TRAJECTORIES = {
    "minimum-snap": MinimumSnap(WAYPOINTS, TIMES),
    "minimum-snap-late": MinimumSnap(WAYPOINTS[:3], [1.0, 4.0, 5.0]),
    "smooth-step": SmoothStep((0.0, 1.0, 2.0), (1.5, -1.0, 3.0), start=1.0, duration=3.0),
    "circle": Circle((1.0, 2.0, 3.0), radius=1.5, period=7.0, phase=0.3),
    "circle-cw-late": Circle((0.0, 0.0, 1.0), radius=0.5, period=3.0, clockwise=True, start=2.0),
    "helix": Helix((0.0, 0.0, 1.0), radius=1.0, period=6.0, climb_rate=0.2, start=1.0),
    "lissajous": Lissajous((0.0, 0.0, 2.0), (1.0, 0.7, 0.3), (0.9, 1.7, 0.4), (0.1, -0.5, 1.0)),
    "figure-eight": FigureEight((0.0, 0.0, 1.5), (1.2, 0.6), period=12.0, start=3.0),
}


def breaks(traj: Trajectory) -> np.ndarray:
    """Times where some derivative 0..4 may jump: hold boundaries, the smooth step's ends, the joints."""
    out = list(traj.starts)
    if isinstance(traj, MinimumSnap):
        out += list(traj.times)
    if isinstance(traj, SmoothStep):
        out += [traj.start, traj.start + traj.duration]
    return np.array(out)


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_derivatives_against_finite_differences(name):
    """d^k x/dt^k (k = 1..4) against central differences of d^(k-1) x/dt^(k-1) with h = 1e-4 s, on 400
    points of [0, 12] s at least 2h from any break: truncation h^2/6 max|x^(k+2)| < 1e-7 and rounding
    ~ 1e-16 max|x^(k-1)| / h ~ 1e-10 for these trajectories, so the tolerance is 1e-6 max|x^(k)|."""
    traj = TRAJECTORIES[name]
    h = 1e-4
    t = np.linspace(0.0, 12.0, 400)
    t = t[np.min(np.abs(t[:, None] - breaks(traj)[None, :]), axis=1) > 2 * h]
    for k in range(1, 5):
        exact = traj.evaluate(t, k)
        numeric = (traj.evaluate(t + h, k - 1) - traj.evaluate(t - h, k - 1)) / (2 * h)
        scale = max(1.0, float(np.abs(exact).max()))
        np.testing.assert_allclose(numeric, exact, rtol=0, atol=1e-6 * scale, err_msg=f"derivative {k}")
    assert traj.position(t).shape == (len(t), 3) and traj.evaluate(1.0).shape == (3,)


def test_minimum_snap_joints_are_c6():
    """At every interior waypoint the pieces agree in derivatives 0..6 to 1e-9 (relative to the largest
    value of that derivative along the trajectory): the QP asks for 0..3, the optimum gives 4..6 (its
    natural conditions); the 7th derivative jumps."""
    traj = TRAJECTORIES["minimum-snap"]
    t = np.linspace(0.0, 10.0, 2001)
    for d in range(8):
        left, right = traj.joint_values(d)
        scale = float(np.abs(evaluate_pieces(traj.coefficients, traj.knots, t, d)).max())
        jump = float(np.abs(left - right).max()) / scale
        if d <= 6:
            assert jump < 1e-9, (d, jump)
        else:
            assert jump > 1e-2, jump
    # the same coefficients solve the square system "derivatives 1..6 continuous"
    np.testing.assert_allclose(traj.coefficients, septic_spline_coefficients(traj.points, np.diff(traj.knots)), rtol=0, atol=1e-9)


def test_minimum_snap_passes_waypoints_at_rest_ends():
    traj = TRAJECTORIES["minimum-snap"]
    np.testing.assert_allclose(traj.position(np.array(TIMES)), WAYPOINTS, rtol=0, atol=1e-12)
    for d in (1, 2, 3):
        np.testing.assert_allclose(traj.evaluate(np.array([0.0, 10.0]), d), 0.0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(traj.position(np.array([-1.0, 11.0, 50.0])), [WAYPOINTS[0], WAYPOINTS[-1], WAYPOINTS[-1]])
    np.testing.assert_array_equal(traj.evaluate(np.array([11.0]), 2), 0.0)
    late = TRAJECTORIES["minimum-snap-late"]
    np.testing.assert_array_equal(late.position(np.array([0.0, 0.5])), [WAYPOINTS[0]] * 2)  # held before its first time
    assert traj.starts == (0.0,)  # smooth: no stage but the start


def test_minimum_snap_closed_form_cost():
    """Rest-to-rest over distance D in time T: the one piece is D (35 s^4 - 84 s^5 + 70 s^6 - 20 s^7) and
    its snap energy int (d^4x/dt^4)^2 dt = 100800 D^2 / T^7 (derivation in quadctl/trajectories/polynomial.py:
    d^4/ds^4 = 840 D (1 - 12 s + 30 s^2 - 20 s^3), whose square integrates to 840^2 D^2 / 7 over [0, 1])."""
    d, big_t = np.array([2.0, -0.5, 1.0]), 3.0
    traj = MinimumSnap([(0.0, 0.0, 0.0), tuple(d)], [1.0, 1.0 + big_t])
    np.testing.assert_allclose(traj.snap_energy(), 100800 * d**2 / big_t**7, rtol=1e-12)
    assert traj.cost() == pytest.approx(100800 * float(d @ d) / big_t**7, rel=1e-12)
    step = SmoothStep((0.0, 0.0, 0.0), tuple(d), start=1.0, duration=big_t)
    t = np.linspace(0.0, 5.0, 501)
    for k in range(5):
        np.testing.assert_allclose(step.evaluate(t, k), traj.evaluate(t, k), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(step.snap_energy(), traj.snap_energy(), rtol=1e-12)
    # the closed form, independently and exactly: polynomials in s with rational coefficients
    sigma = [Fraction(c) for c in (0, 0, 0, 0, 35, -84, 70, -20)]
    assert energy(sigma) == Fraction(100800)  # int_0^1 (d^4 sigma/ds^4)^2 ds; J* = 100800 D^2 / T^7
    # any admissible perturbation (x and its first three derivatives unchanged at both ends: s^4 (1 - s)^4
    # times any polynomial, degree 8 and up, outside the 7th-order family) raises the cost by exactly its
    # own energy: J(sigma + eps q) = J(sigma) + 2 eps <sigma, q> + eps^2 J(q), and <sigma, q> = 0 exactly
    bump = multiply([0, 0, 0, 0, 1], [1, -4, 6, -4, 1])
    for extra in ([1], [Fraction(3, 10), 1], [1, -2, Fraction(7, 10)]):
        q = multiply(bump, [Fraction(c) for c in extra])
        assert inner(sigma, q) == 0 and energy(q) > 0
        for eps in (Fraction(1, 1000), Fraction(1, 10), Fraction(-1)):
            assert energy(add(sigma, [eps * c for c in q])) - energy(sigma) == eps**2 * energy(q)


def multiply(p, q):
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] += a * b
    return out


def add(p, q):
    n = max(len(p), len(q))
    return [(p[k] if k < len(p) else 0) + (q[k] if k < len(q) else 0) for k in range(n)]


def inner(p, q):
    """int_0^1 (d^4p/ds^4)(d^4q/ds^4) ds, exactly."""
    d4 = [[Fraction(math.perm(k, 4)) * c for k, c in enumerate(poly)][4:] for poly in (p, q)]
    return sum((c / (k + 1) for k, c in enumerate(multiply(*d4))), Fraction(0))


def energy(p):
    return inner(p, p)


def test_minimum_snap_is_the_qp_optimum():
    """Every perturbation that keeps the QP's constraints (positions, rest ends, continuity of 1..3
    at the joints) raises sum T_i^-7 c_i^T Q c_i; the first-order change is 0 (to 1e-9 relative)."""
    traj = TRAJECTORIES["minimum-snap"]
    durations = np.diff(traj.knots)
    a, _ = _constraints(traj.points, durations, continuity=3)
    basis_null = null_space(a)  # (8M, 8M - rows): the admissible directions
    assert basis_null.shape[1] == 3 * (len(durations) - 1)
    q = snap_gram()
    h = np.zeros((a.shape[1], a.shape[1]))
    for i, t in enumerate(durations):
        h[8 * i : 8 * i + 8, 8 * i : 8 * i + 8] = q / t**7
    generator = np.random.default_rng(0)
    for axis in range(3):
        c = traj.coefficients[:, :, axis].ravel()
        base = c @ h @ c
        assert base == pytest.approx(traj.snap_energy()[axis], rel=1e-12)
        for _ in range(10):
            delta = basis_null @ generator.standard_normal(basis_null.shape[1])
            delta *= 1e-2 * np.linalg.norm(c) / np.linalg.norm(delta)
            assert np.abs(a @ delta).max() < 1e-12
            assert (c + delta) @ h @ (c + delta) > base
            assert abs(2 * c @ h @ delta) < 1e-9 * base


def test_circle_helix_geometry_exact():
    c = Circle((1.0, 2.0, 3.0), radius=1.5, period=7.0, phase=0.3)
    t = np.linspace(0.0, 30.0, 3001)
    p, v = c.position(t), c.velocity(t)
    np.testing.assert_allclose(np.hypot(p[:, 0] - 1.0, p[:, 1] - 2.0), 1.5, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(p[:, 2], 3.0)
    np.testing.assert_allclose(c.position(t + 7.0), p, rtol=0, atol=1e-12)  # the period
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 2 * math.pi * 1.5 / 7.0, rtol=1e-12)
    np.testing.assert_allclose(c.position(0.0), [1.0 + 1.5 * math.cos(0.3), 2.0 + 1.5 * math.sin(0.3), 3.0], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(c.acceleration(t), axis=1), 1.5 * (2 * math.pi / 7.0) ** 2, rtol=1e-12)
    spin = np.cross(p - [1.0, 2.0, 3.0], v)[:, 2]
    assert np.all(spin > 0)  # counterclockwise seen from above
    cw = Circle((0.0, 0.0, 0.0), radius=1.0, period=2.0, clockwise=True)
    assert np.all(np.cross(cw.position(t), cw.velocity(t))[:, 2] < 0)
    helix = Helix((1.0, 2.0, 3.0), radius=1.5, period=7.0, climb_rate=0.25, phase=0.3, start=2.0)
    after = t[t >= 2.0]
    hp = helix.position(after)
    np.testing.assert_allclose(hp[:, :2], c.position(after - 2.0)[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(hp[:, 2], 3.0 + 0.25 * (after - 2.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(helix.position(after + 7.0) - hp, np.tile([0.0, 0.0, 0.25 * 7.0], (len(after), 1)), atol=1e-12)
    np.testing.assert_array_equal(helix.velocity(np.array([0.0, 1.999])), 0.0)  # held at rest before start
    assert helix.starts == (0.0, 2.0) and c.starts == (0.0,)


def test_figure_eight_and_lissajous():
    fig = FigureEight((0.5, -0.5, 1.5), (1.2, 0.6), period=12.0)
    t = np.linspace(0.0, 24.0, 2401)
    p = fig.position(t)
    w = 2 * math.pi / 12.0
    np.testing.assert_allclose(p, np.column_stack([0.5 + 1.2 * np.sin(w * t), -0.5 + 0.6 * np.sin(2 * w * t), np.full_like(t, 1.5)]), atol=1e-12)
    np.testing.assert_allclose(fig.position(np.array([0.0, 6.0, 12.0])), [[0.5, -0.5, 1.5]] * 3, atol=1e-12)  # crosses its center
    assert np.abs(p[:, 0] - 0.5).max() == pytest.approx(1.2, abs=1e-6) and np.abs(p[:, 1] + 0.5).max() == pytest.approx(0.6, abs=1e-5)
    np.testing.assert_allclose(np.linalg.norm(fig.velocity(np.array([0.0])), axis=1), math.hypot(1.2, 2 * 0.6) * w, rtol=1e-12)
    liss = Lissajous((0.0, 0.0, 2.0), (1.0, 0.7, 0.3), (0.9, 1.7, 0.4), (0.1, -0.5, 1.0))
    np.testing.assert_allclose(liss.acceleration(t)[:, 1], -0.7 * 1.7**2 * np.sin(1.7 * t - 0.5), atol=1e-12)


def test_scenario_from_trajectory_validates_and_flies():
    """A gentle figure-eight (0.8 m x 0.4 m, 16 s period: at most 0.44 m/s, 0.25 m/s^2) as a Scenario with
    no change to Scenario; the PID flies it on the analytic plant."""
    fig = FigureEight((0.0, 0.0, 1.0), (0.8, 0.4), period=16.0, start=2.0)
    scenario = scenario_from(fig, 20.0, name="eight", yaw=math.radians(10.0))
    assert isinstance(scenario, Scenario) and scenario.stages == (0.0, 2.0)
    t = np.linspace(0.0, 20.0, 101)
    ref = scenario.reference(t)
    np.testing.assert_allclose(ref[:, 0:3], fig.position(t), atol=0)
    np.testing.assert_allclose(ref[:, 6:9], fig.acceleration(t), atol=0)
    np.testing.assert_allclose(ref[:, 9], math.radians(10.0))
    result = fly("pid", scenario, plant="analytic")
    assert result.status == "ok"
    assert result.metrics().max_position_error < 0.3


class UserTrajectory:
    """A user's trajectory: just position, velocity, acceleration, yaw (+ its rates)."""

    def position(self, t):
        return np.column_stack([np.sin(t), np.cos(t), 1.0 + 0.0 * t])

    def velocity(self, t):
        return np.column_stack([np.cos(t), -np.sin(t), 0.0 * t])

    def acceleration(self, t):
        return np.column_stack([-np.sin(t), -np.cos(t), 0.0 * t])

    def yaw(self, t):
        return 0.1 * t

    def yaw_rate(self, t):
        return 0.1 + 0.0 * t

    def yaw_acceleration(self, t):
        return 0.0 * t


def test_any_trajectory_like_object():
    user = UserTrajectory()
    assert isinstance(user, TrajectoryLike) and isinstance(TRAJECTORIES["circle"], TrajectoryLike)
    scenario = scenario_from(user, 10.0)
    t = np.linspace(0.0, 10.0, 11)
    ref = scenario.reference(t)
    np.testing.assert_allclose(ref[:, 3:6], user.velocity(t))
    np.testing.assert_allclose(ref[:, 9:12], np.column_stack([0.1 * t, np.full_like(t, 0.1), 0 * t]))
    with pytest.raises(ConfigError, match="gives derivatives 0..2 here, not 3"):
        scenario.position[0].evaluate(t, 3)

    class Turning:
        position, velocity, acceleration = UserTrajectory.position, UserTrajectory.velocity, UserTrajectory.acceleration

        def yaw(self, t):
            return 0.1 * t

    with pytest.raises(ConfigError, match="Turning.yaw varies: give yaw_rate"):
        scenario_from(Turning(), 10.0)

    class Steady(Turning):
        def yaw(self, t):
            return np.full(np.shape(t), 0.5)

    assert scenario_from(Steady(), 10.0).reference(t)[:, 10].tolist() == [0.0] * 11
    with pytest.raises(ConfigError, match="trajectory must have position"):
        scenario_from(object(), 10.0)


BAD = [
    (lambda: MinimumSnap([(0, 0, 0)], [0.0]), "waypoints must be at least 2 points, got 1"),
    (lambda: MinimumSnap([(0, 0, 0), (1, 1)], [0.0, 1.0]), "waypoints[1] must be 3 finite numbers (m)"),
    (lambda: MinimumSnap([(0, 0, 0), (1, 1, 1)], [0.0, 1.0, 2.0]), "times must be 2 times (one per waypoint), got 3"),
    (lambda: MinimumSnap([(0, 0, 0), (1, 1, 1), (2, 2, 2)], [0.0, 2.0, 2.0]), "times[2] must be > times[1] = 2 s"),
    (lambda: MinimumSnap([(0, 0, 0), (1, 1, 1)], [-1.0, 2.0]), "times[0] must be >= 0 s"),
    (lambda: MinimumSnap([(0, 0, 0), (1, math.nan, 1)], [0.0, 2.0]), "waypoints[1] must be 3 finite numbers"),
    (lambda: SmoothStep((0, 0, 0), (1, 1, 1), start=0.0, duration=0.0), "duration must be > 0 s"),
    (lambda: SmoothStep((0, 0), (1, 1, 1), start=0.0, duration=1.0), "initial must be 3 finite numbers (m)"),
    (lambda: Circle((0, 0, 1), radius=-1.0, period=5.0), "radius must be > 0 m"),
    (lambda: Circle((0, 0, 1), radius=1.0, period=math.inf), "period must be > 0 s and finite"),
    (lambda: Circle((0, 0, 1), radius=1.0, period=5.0, clockwise="yes"), "clockwise must be true or false"),
    (lambda: Circle((0, 0, 1), radius=1.0, period=5.0, start=-2.0), "start must be >= 0 s"),
    (lambda: Helix((0, 0, 1), radius=1.0, period=5.0, climb_rate=math.nan), "climb_rate must be finite (m/s)"),
    (lambda: Lissajous((0, 0, 1), (1, 1, 1), (1, 1)), "frequency must be 3 finite numbers (rad/s)"),
    (lambda: FigureEight((0, 0, 1), (1, 1, 1), period=10.0), "amplitude must be 2 finite numbers (m)"),
    (lambda: FigureEight((0, 0, 1), (1, 1), period=0.0), "period must be > 0 s"),
    (lambda: TRAJECTORIES["circle"].evaluate(np.zeros(2), 5), "derivative must be an integer in 0..4"),
]


@pytest.mark.parametrize("make, message", BAD, ids=[m.split(" must")[0] for _, m in BAD])
def test_parameter_errors(make, message):
    with pytest.raises(ConfigError, match=re.escape(message)) as info:
        make()
    assert "\n" not in str(info.value)
