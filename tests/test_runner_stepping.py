"""A :class:`quadctl.runner.Flight` flown one command at a time (begin/step/result).

The stepping halves are the flight loop's own statements split at the controller's slot, so a
controller driven from outside, command by command, must fly the numbers the compiled loop flies with
it inside: bit for bit, with sensor, actuator and in-step environment stages, compiled or in Python.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadctl.errors import ConfigError
from quadctl.runner import Flight
from quadctl.spec import DivergenceLimits, FlightSpec
from quadctl.stages import EventPush, Imu, SensorLatency, SensorNoise, StuckActuator
from quadctl.state import Reference, State

pytestmark = pytest.mark.flight


def fly_from_outside(flight: Flight) -> tuple[int, np.ndarray | None]:
    """Fly ``flight`` command by command with its own controller as the caller's policy."""
    ctrl = flight.controller
    ctrl.reset()
    x = flight.begin()
    steps = 0
    while x is not None:
        k = flight.step_index
        u = ctrl.update(k * flight.timing.control_dt, State(*x.tolist()), Reference(*flight.references[k].tolist()))
        x = flight.step(u)
        steps += 1
    return steps, x


CASES = {
    "mujoco": dict(plant="mujoco"),
    "analytic": dict(plant="analytic"),
    "generalized": dict(plant="mujoco-generalized"),
    "held physics steps": dict(physics_dt=0.0045),
    "noisy sensor": dict(stages=(SensorNoise(position=0.01, rate=0.02),), seed=4),
    "latency and IMU": dict(stages=(SensorLatency(steps=2), Imu()), seed=5),
    "stuck actuator": dict(stages=(StuckActuator("u2", start=0.5),)),
    "push by event": dict(stages=(EventPush(near=(0.0, 0.0, 1.0), radius=10.0, duration=0.2, force=(2.0, 0.0, 0.0)),), physics_dt=0.0045),
    "rotors (Python plant)": dict(plant="rotors"),
    "Python loop": dict(python_loop=True),
}


@pytest.mark.parametrize("case", list(CASES))
def test_commands_given_from_outside_fly_the_loops_numbers_bit_for_bit(case):
    spec = FlightSpec(controller="pid", scenario="2", duration=2.5, **CASES[case])
    flown = Flight(spec).run()
    flight = Flight(spec)
    steps, last = fly_from_outside(flight)
    stepped = flight.result("pid")
    assert last is None and flight.done
    assert flight.failure == flown.failure and stepped.status == flown.status  # the same end, a divergence included
    assert steps == len(flown) == len(stepped) == flight.step_index
    assert np.array_equal(stepped.states, flown.states)
    assert np.array_equal(stepped.commands, flown.commands)
    assert np.array_equal(stepped.applied, flown.applied)
    if flown.measured is not None:
        assert np.array_equal(stepped.measured, flown.measured)
    assert stepped.info["loop"]["stepped"] is True
    assert stepped.info["loop"]["compiled"] == flown.info["loop"]["compiled"]


def test_begin_again_starts_the_same_flight_over():
    spec = FlightSpec(controller="pid", scenario="2", duration=2.5, stages=(SensorNoise(position=0.02),), seed=9)
    flight = Flight(spec)
    fly_from_outside(flight)
    first = flight.result("pid").states.copy()
    flight.begin()
    for _ in range(10):  # a second start part-way flown, then a third flown to the end
        flight.step([14.7, 0.0, 0.0, 0.0])
    fly_from_outside(flight)
    assert np.array_equal(flight.result("pid").states, first)


def test_a_diverging_flight_ends_with_the_loops_failure():
    spec = FlightSpec(controller="pid", scenario="2", duration=3.0, limits=DivergenceLimits(max_tilt=0.3))
    flight = Flight(spec)
    x, steps = flight.begin(), 0
    while x is not None:  # a full roll torque: the tilt limit ends the flight
        x = flight.step([14.7, 2.0, 0.0, 0.0])
        steps += 1
    assert flight.failure is not None and flight.failure["quantity"] == "attitude"
    assert 0 < flight.step_index < flight.steps
    result = flight.result()
    assert result.status == "diverged" and len(result) == flight.step_index
    assert abs(result.states[-1, 3]) <= 0.3 < math.inf  # the rows kept are those before the failure
    with pytest.raises(ConfigError, match="begin"):
        flight.step([14.7, 0.0, 0.0, 0.0])


def test_a_nan_command_ends_the_flight_naming_its_channel():
    flight = Flight(FlightSpec(controller="pid", scenario="2", duration=2.5))
    flight.begin()
    assert flight.step([14.7, 0.0, float("nan"), 0.0]) is None
    assert flight.failure["quantity"] == "U3"


def test_run_and_stepping_exclude_each_other_and_commands_are_four_values():
    spec = FlightSpec(controller="pid", scenario="2", duration=2.5)
    flight = Flight(spec)
    with pytest.raises(ConfigError, match="begin"):
        flight.step([0.0] * 4)
    flight.begin()
    with pytest.raises(ValueError):
        flight.step([1.0, 2.0])
    with pytest.raises(ConfigError, match="runs once"):
        flight.run()
    ran = Flight(spec)
    ran.run()
    with pytest.raises(ConfigError, match="run to the end"):
        ran.begin()
