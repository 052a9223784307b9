"""Command levels, quadctl's inner loops and the cascade controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadctl.controllers import make_controller
from quadctl.controllers.base import Controller
from quadctl.controllers.inner import INNER, InnerLoopGains, LevelController, attitude_error, command_level, complete_rates, inner_parameters, require_level
from quadctl.errors import ConfigError
from quadctl.plant import make_plant
from quadctl.runner import fly, nominal_params
from quadctl.state import Command

DT = 0.009


def test_attitude_error_is_the_rotation_vector_to_the_set_point():
    """A pure roll offset d: the error quaternion is a rotation of d about body x, 2 vec = 2 sin(d/2) x;
    with yaw 1 rad too, still about body x (the error lives in the body frame)."""
    for d in (0.05, 0.3, -0.7):
        for psi in (0.0, 1.0):
            s = np.array([0, 0, 0, 0.0, 0.0, psi, 0, 0, 0, 0, 0, 0], dtype=float)
            e = attitude_error(s, d, 0.0, psi)
            assert np.allclose(e, (2.0 * math.sin(d / 2.0), 0.0, 0.0), atol=1e-15)


def test_rate_loop_first_step_is_inertia_times_kp_times_error_and_winds_up_no_further_when_saturated():
    params = nominal_params()
    gains = InnerLoopGains()
    par = inner_parameters(params, DT, gains)
    mem = np.zeros(len(INNER))
    s = np.zeros(12)
    u = np.array([15.0, 0.2, -0.1, 0.05])
    complete_rates(mem, 0, par, 0, s, u)
    expected = [params.inertia[i] * gains.rate_p[i] * e for i, e in enumerate((0.2, -0.1, 0.05))]
    assert np.allclose(u[1:], expected, rtol=1e-15)
    assert u[0] == 15.0
    # a huge error saturates the torque: the integral stops where the first saturated step found it
    mem[:] = 0.0
    held = []
    for _ in range(50):
        u = np.array([15.0, 100.0, 0.0, 0.0])
        complete_rates(mem, 0, par, 0, s, u)
        assert u[1] == params.limits.torque_max[0]
        held.append(mem[INNER.integral_p])
    assert held[0] == 0.0 and max(held) == 0.0


class _RateCommand(Controller):
    """A rates-level controller: hover thrust and a fixed body-rate set point."""

    command_level = "rates"

    def __init__(self, thrust: float, rates: tuple[float, float, float]) -> None:
        self.thrust, self.rates = thrust, rates

    def reset(self) -> None:
        pass

    def update(self, t, state, ref):
        return Command(self.thrust, *self.rates)


class _AttitudeCommand(_RateCommand):
    command_level = "attitude"


def _hold(level_controller, plant, seconds):
    from quadctl.state import Reference

    ref = Reference(*([0.0] * 12))
    out = []
    for _ in range(round(seconds / DT)):
        s = plant.state()
        plant.apply_command(*level_controller.update(0.0, s, ref))
        plant.step()
        out.append((plant.euler(), plant.body_rates()))
    return out


def test_rates_level_command_is_tracked_by_the_inner_rate_loop():
    """p_d = 0.5 rad/s: after 1 s the roll rate is 0.5 to 1 % and the other axes still (the loop's time
    constant is about 1 / kp = 25 ms; its integral takes out the drag's share and settles)."""
    params = nominal_params()
    plant = make_plant("mujoco")
    plant.reset(position=(0.0, 0.0, 5.0))
    ctrl = LevelController(_RateCommand(params.mass * params.gravity, (0.5, 0.0, 0.0)), params=params, dt=DT)
    ctrl.reset()
    trace = _hold(ctrl, plant, 1.0)
    p, q, r = trace[-1][1]
    assert abs(p - 0.5) < 0.005 and abs(q) < 1e-3 and abs(r) < 1e-3


def test_attitude_level_command_is_reached_by_the_inner_loops():
    """phi_d = 0.2 rad, yaw 0.5 rad: within 10 mrad after 0.9 s, within 1 mrad after 3 s (the tail is
    the rate integral unwinding what it gathered on the way)."""
    params = nominal_params()
    plant = make_plant("mujoco")
    plant.reset(position=(0.0, 0.0, 5.0))
    ctrl = LevelController(_AttitudeCommand(params.mass * params.gravity, (0.2, 0.0, 0.5)), params=params, dt=DT)
    ctrl.reset()
    trace = _hold(ctrl, plant, 3.0)
    assert np.allclose(trace[99][0], (0.2, 0.0, 0.5), atol=1e-2), trace[99][0]
    assert np.allclose(trace[-1][0], (0.2, 0.0, 0.5), atol=1e-3), trace[-1][0]


def test_a_command_level_the_controller_does_not_produce_is_refused():
    params = nominal_params()
    pid = make_controller("pid", params=params, dt=DT)
    cascade = make_controller("cascade", params=params, dt=DT)
    assert command_level(pid) == "wrench" and command_level(cascade) == "attitude"
    require_level(cascade, "attitude")
    with pytest.raises(ConfigError, match="command level must be what controller 'pid' produces \\('wrench'\\), got 'rates'"):
        require_level(pid, "rates")
    with pytest.raises(ConfigError, match="unknown command level"):
        require_level(pid, "thrust")
    with pytest.raises(ConfigError, match="commands the wrench already"):
        LevelController(pid, params=params, dt=DT)


def test_cascade_flies_ok_and_compiled_across_seeds():
    """Scenario 2, seeds 0..3: every flight ok and compiled, and the steady windows' largest position
    error stays under 0.5 m in each (the flights spread: the vehicle draw differs per seed)."""
    errors = []
    for seed in range(4):
        r = fly("cascade", "2", seed=seed)
        assert r.ok and r.info["loop"]["compiled"] and r.info["loop"]["whole_flight"]
        errors.append(r.metrics().max_position_error)
    assert max(errors) < 0.5, errors


def test_cascade_on_the_crazyflie_scales_with_its_nominal_model():
    r = fly("cascade", "crazyflie-2", vehicle="crazyflie")
    assert r.ok, r.failure
    assert r.metrics().max_position_error < 0.5
