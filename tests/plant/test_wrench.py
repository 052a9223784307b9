"""Disturbances reach MuJoCo through xfrc_applied (the design card's path) or as generalized forces on
the free joint (the exact reference): the two agree to what the torque's change of direction within
one step allows, |omega| dt."""

from __future__ import annotations

import numpy as np
import pytest

from quadctl.plant import MujocoPlant
from quadctl.runner import fly

DT = 0.009


def one_step(wrench, euler, rates, d):
    plant = MujocoPlant("body", timestep=DT, wrench=wrench)
    plant.reset(position=(0.0, 0.0, 1.0), euler=euler, body_rates=rates)
    plant.apply_command(plant.params.hover_thrust, 0.0, 0.0, 0.0)
    plant.set_disturbance(tuple(d[:3]), tuple(d[3:]))
    plant.step()
    return np.array(plant.body_rates()), np.array(plant.velocity()), plant


def test_forces_are_the_same_on_both_paths():
    d = np.array([0.3, -0.2, 0.1, 0.0, 0.0, 0.0])
    (wx, vx, _), (wg, vg, _) = one_step("xfrc", (0.2, -0.1, 0.7), (1.0, -2.0, 0.5), d), one_step("generalized", (0.2, -0.1, 0.7), (1.0, -2.0, 0.5), d)
    # a world force at the centre of mass is the translational generalized force: no frame to go stale
    np.testing.assert_allclose(wx, wg, rtol=0, atol=1e-13)
    np.testing.assert_allclose(vx, vg, rtol=0, atol=1e-13)


@pytest.mark.parametrize("seed", range(20))
def test_one_step_difference_is_the_rotation_within_the_step(seed):
    """The world torque R0 J d_a is held over the step while the body turns at omega: in the body frame
    it is tau(t) = R(t)^T R0 tau ~ tau - t omega x tau, so after one step the body rates differ by
    -(dt^2 / 2) (omega x tau) / J (first order in omega dt) and by at most |omega| dt |tau| dt / J_min.
    Checked on random attitudes, rates (to 3 rad/s) and d_a: the first-order prediction to 15 %."""
    rng = np.random.default_rng(seed)
    euler = tuple(rng.uniform(-0.5, 0.5, 3))
    rates = tuple(rng.uniform(-3.0, 3.0, 3))  # rad/s, beyond what the paper's flights reach
    d = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)])
    (wx, _, plant), (wg, _, _) = one_step("xfrc", euler, rates, d), one_step("generalized", euler, rates, d)
    j = np.array(plant.params.inertia)
    torque = np.linalg.norm(j * d[3:])
    bound = np.linalg.norm(rates) * DT * torque * DT / j.min()
    diff = wx - wg
    assert 0.0 < np.abs(diff).max() <= bound, (diff, bound)
    predicted = -(DT**2 / 2) * np.cross(np.array(rates), j * d[3:]) / j
    assert np.linalg.norm(diff - predicted) <= 0.15 * np.linalg.norm(predicted), (diff, predicted)


@pytest.mark.parametrize("scenario", ["1", "2"])
@pytest.mark.parametrize("controller", ["pid", "tsmc", "fgtsmc"])
def test_whole_paper_flights_differ_by_less_than_a_millimetre(controller, scenario):
    """Over both paper scenarios (zoh timing, 0.009 s) with the smooth baselines: max position
    difference 3.6e-5 to 9.1e-4 m, attitude 2.4e-4 to 1.8e-3 rad (measured); bounds 2e-3 m and 5e-3 rad.
    (NDOB-AFNTSM and NTSMC differ by up to 0.1 m on scenario 2: their printed compensator and switching
    laws branch on differences of this size, docs/paper-notes.md #3 and #8.)"""
    a, b = fly(controller, scenario, plant="mujoco"), fly(controller, scenario, plant="mujoco-generalized")
    assert a.ok and b.ok
    assert np.abs(a.position - b.position).max() < 2e-3
    assert np.abs(a.euler - b.euler).max() < 5e-3
    assert not np.array_equal(a.states, b.states)  # the two paths are different paths


def test_fast_timing_makes_the_paths_agree_for_the_paper_controller():
    """At 0.0009 s the within-step rotation is ten times smaller: NDOB-AFNTSM on scenario 1 agrees to
    the fourth digit of every ESI."""
    kw = dict(physics_dt=0.0009, control_dt=0.0009)
    a, b = fly("ndob-afntsm", "1", plant="mujoco", **kw).metrics().esi, fly("ndob-afntsm", "1", plant="mujoco-generalized", **kw).metrics().esi
    for axis in ("x", "y", "z", "phi", "theta"):
        assert abs(a[axis] - b[axis]) <= 1e-3 * b[axis] + 1e-7, axis
