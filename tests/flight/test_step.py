"""The flight pipeline (quadctl.flight): one step, compiled or Python, the same flight bit for bit;
nothing a user overrides is ever bypassed; the record holds what the parts did."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadctl.controllers import BUILTIN_CONTROLLERS, Controller, make_controller
from quadctl.controllers.double_loop import SIGNALS_START
from quadctl.errors import ConfigError
from quadctl.flight.record import LIMITS, MEASURED_AT, RECORD, divergence_code
from quadctl.flight.step import StepShape, loop_source, step_source
from quadctl.layout import index_layout, names_of
from quadctl.plant import PLANTS, MujocoPlant, register_plant
from quadctl.runner import DivergenceLimits, SensorNoise, fly, nominal_params
from quadctl.scenarios import get_scenario
from quadctl.stages import Push
from quadctl.signals import Signal
from quadctl.njit import njit
from quadctl.stages import ActuatorStage, SensorBias, SensorDrift, SensorDropout, SensorLatency, SensorRate, StuckActuator, TorqueLimitFault
from quadctl.state import STATE_FIELDS

DT = 0.009
SHORT = dataclasses.replace(get_scenario("2"), duration=3.0, transient=0.5)
ARRAYS = ("states", "commands", "applied", "signals", "references", "disturbances", "time")


class PythonWrapper(Controller):
    """A built-in controller behind a plain Python Controller: its flights take the Python step."""

    def __init__(self, inner):
        self.inner, self.name, self.signal_spec = inner, inner.name, inner.signal_spec

    def reset(self):
        self.inner.reset()

    def update(self, t, s, r):
        return self.inner.update(t, s, r)

    def signals(self):
        return self.inner.signals()


def identical(a, b):
    assert (a.status, a.failure, a.signal_names) == (b.status, b.failure, b.signal_names)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    if a.measured is not None or b.measured is not None:
        np.testing.assert_array_equal(a.measured, b.measured, err_msg="measured")


def both_paths(controller="ndob-afntsm", **kwargs):
    compiled = fly(controller, SHORT, **kwargs)
    python = fly(controller, SHORT, python_loop=True, **kwargs)
    assert compiled.info["loop"]["compiled"] and not python.info["loop"]["compiled"]
    return compiled, python


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
def test_compiled_step_flies_bit_for_bit_what_the_python_step_flies(controller, plant):
    compiled, python = both_paths(controller, plant=plant)
    assert compiled.ok and len(compiled) == math.ceil(SHORT.duration / DT - 1e-9)
    identical(compiled, python)


def test_a_python_controller_flies_what_its_kernel_flies():
    ctrl = make_controller("pid", params=nominal_params(), dt=DT)
    wrapped = fly(PythonWrapper(ctrl), SHORT)
    assert wrapped.info["loop"]["python_parts"] == ["controller: PythonWrapper is a Python controller (no kernel)"]
    identical(fly("pid", SHORT), wrapped)


#: The stage combinations of the test matrix: each flies the same on both paths.
STAGE_MATRIX = {
    "noise": dict(sensor_noise=SensorNoise(position=0.01, attitude=0.002, velocity=0.01, rate=0.005)),
    "sensing faults": dict(stages=[SensorBias({"x": 0.05, "theta": 0.01}, 1.0, 2.0), SensorDropout(1.5, 1.6)]),
    "actuator faults": dict(stages=[StuckActuator("u2", 1.0, 1.2), TorqueLimitFault("u4", 0.05, 0.5)]),
    "delays": dict(stages=[SensorLatency(2), SensorRate(2 * DT), SensorDrift(attitude=0.002)]),
    "all": dict(
        sensor_noise=SensorNoise(position=0.01),
        stages=[
            SensorDropout(1.5, 1.6),
            SensorLatency(1),
            StuckActuator("u1", 2.0, 2.1),
            TorqueLimitFault("u3", 0.2, 1.0),
            Push(1.0, 0.2, force=(1.0, 0.0, 0.0)),
        ],
    ),  # fmt: skip
}


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
@pytest.mark.parametrize("combo", list(STAGE_MATRIX))
def test_every_stage_combination_flies_the_same_on_both_paths(combo, plant):
    compiled, python = both_paths("ndob-afntsm", plant=plant, **STAGE_MATRIX[combo])
    identical(compiled, python)
    assert compiled.measured is not None or combo == "actuator faults"
    clean = fly("ndob-afntsm", SHORT, plant=plant)
    assert not np.array_equal(compiled.states, clean.states)  # every combination changes the flight


def test_measured_state_is_the_true_state_plus_the_sensor_stages():
    r = fly("pid", SHORT, stages=[SensorBias({"x": 0.05, "theta": 0.01}, 1.0, 2.0)])
    offset = r.measured - r.states
    inside = (r.time >= 1.0) & (r.time < 2.0)
    x, theta = STATE_FIELDS.index("x"), STATE_FIELDS.index("theta")
    np.testing.assert_allclose(offset[inside, x], 0.05, rtol=0, atol=1e-12)
    np.testing.assert_allclose(offset[inside, theta], 0.01, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(offset[~inside], 0.0)
    assert np.abs(np.delete(offset, [x, theta], axis=1)).max() < 1e-12


def test_actuator_stage_acts_on_the_applied_command_not_on_what_the_controller_asked():
    r = fly("pid", SHORT, plant="analytic", stages=[TorqueLimitFault("u4", 0.001, 0.0)])
    assert np.abs(r.applied[:, 3]).max() <= 0.001 + 1e-15
    assert np.abs(r.commands[:, 3]).max() > 0.001  # the controller asked for more and was not told


def test_held_command_over_several_physics_steps_is_the_same_on_both_paths():
    for plant in ("mujoco", "analytic"):
        identical(*both_paths("ndob-afntsm", plant=plant, control_dt=3 * DT))


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_divergence_stops_both_paths_at_the_same_step_with_the_same_message(plant):
    compiled, python = both_paths("pid", plant=plant, disturbance_scale=40.0)
    assert compiled.status == "diverged" and compiled.failure["quantity"] in ("position", "attitude", "state")
    identical(compiled, python)
    tight = both_paths("pid", plant=plant, limits=DivergenceLimits(max_position_error=0.05))
    assert tight[0].failure["message"].endswith("position error exceeded 0.05 m")
    identical(*tight)


def test_mujoco_reset_is_caught_on_both_paths():
    compiled, python = both_paths("ndob-afntsm", plant="mujoco", stages=(Push(0.0, 1.0, force=(1e12, 0.0, 0.0)),))  # overflows MuJoCo's state
    assert compiled.status == "diverged" and "MuJoCo reset the simulation" in compiled.failure["message"]
    identical(compiled, python)


def test_divergence_code_reasons():
    s, r = np.zeros(12), np.zeros(12)
    assert divergence_code(s, r, 50.0, 1.5) == 0
    s[7] = math.inf
    assert divergence_code(s, r, 50.0, 1.5) == 1
    s[7], s[0], s[2] = 0.0, 30.0, -20.5
    assert divergence_code(s, r, 50.0, 1.5) == 2  # |30| + |-20.5| > 50
    s[0] = s[2] = 0.0
    s[4] = -1.6
    assert divergence_code(s, r, 50.0, 1.5) == 3


# --- nothing is bypassed ---------------------------------------------------------------------------
class LaggedMujocoPlant(MujocoPlant):
    """A user's plant: a first-order lag (time constant tau) on every input, in _write_command."""

    tau = 0.05

    def reset(self, **kwargs):
        super().reset(**kwargs)
        self.lagged = None

    def _write_command(self, u1, u2, u3, u4):
        u = np.array([u1, u2, u3, u4])
        a = self.dt / (self.tau + self.dt)
        self.lagged = u if self.lagged is None else self.lagged + a * (u - self.lagged)
        super()._write_command(*self.lagged.tolist())


@pytest.fixture
def lagged_plant():
    register_plant("lagged-mujoco", lambda params, timestep: LaggedMujocoPlant("body", params=params, timestep=timestep))
    yield "lagged-mujoco"
    PLANTS.unregister("lagged-mujoco")


def test_a_plant_override_is_never_bypassed(lagged_plant):
    assert LaggedMujocoPlant.python_only == "LaggedMujocoPlant overrides _write_command() without declaring its own kernel"
    plain = fly("pid", SHORT)
    lagged = fly("pid", SHORT, plant=lagged_plant)
    assert lagged.info["loop"] == {"compiled": False, "whole_flight": False, "python_parts": [f"plant: {LaggedMujocoPlant.python_only}"]}
    assert np.abs(lagged.states - plain.states).max() > 1e-3  # the lag changed the flight
    # what the actuators applied is the lagged command: a[k] = a[k-1] + alpha (u[k] - a[k-1])
    alpha = DT / (LaggedMujocoPlant.tau + DT)
    a, u = lagged.applied, lagged.commands
    np.testing.assert_allclose(a[1:], a[:-1] + alpha * (np.clip(u[1:], *_limits()) - a[:-1]), rtol=0, atol=1e-9)
    # and a Python controller on it sees the same lag: the same flight
    identical(lagged, fly(PythonWrapper(make_controller("pid", params=nominal_params(), dt=DT)), SHORT, plant=lagged_plant))


def _limits():
    lim = nominal_params().limits
    return np.array(lim.lower()), np.array(lim.upper())


def test_overriding_a_compiled_stage_or_controller_makes_it_python_not_bypassed():
    class HalfTorque(TorqueLimitFault):
        def apply(self, mem, par, k, t, x):
            x[3] *= 0.5

    class NoisyPid(type(make_controller("pid", params=nominal_params(), dt=DT))):
        def update(self, t, s, r):
            return super().update(t, s._replace(x=s.x + 0.01), r)

    assert "HalfTorque overrides apply()" in HalfTorque.python_only and "NoisyPid overrides update()" in NoisyPid.python_only
    r = fly("pid", SHORT, plant="analytic", stages=[HalfTorque("u4", 1.0, 0.0)])
    np.testing.assert_array_equal(r.applied[:, 3], 0.5 * r.commands[:, 3])
    noisy = fly(NoisyPid(params=nominal_params(), dt=DT, gains=None), SHORT, plant="analytic")
    assert not noisy.info["loop"]["compiled"] and "NoisyPid" in noisy.info["loop"]["python_parts"][0]
    assert np.abs(noisy.states[:, 0] - fly("pid", SHORT, plant="analytic").states[:, 0]).max() > 1e-3


def test_which_flights_take_the_compiled_step():
    for name in BUILTIN_CONTROLLERS:
        for plant in ("mujoco", "analytic"):
            assert fly(name, SHORT, plant=plant).info["loop"] == {"compiled": True, "whole_flight": True, "python_parts": []}
        for plant in ("rotors", "newton-euler"):
            loop = fly(name, SHORT, plant=plant).info["loop"]
            assert not loop["compiled"] and loop["python_parts"][0].startswith("plant:")


def test_the_step_source_is_one_order_of_operations():
    shape = StepShape(sensors=2, actuators=1, plant_arrays=3, compiled_controller=True)
    src = step_source(shape)
    order = ["measure(", "divergence_code(", "sensor0(", "sensor1(", "controller(", "actuator0(", "clamp_command(", "actuate(", "disturb("]
    positions = [src.index(call) for call in order]
    assert positions == sorted(positions)
    loop = loop_source(shape)  # then the physics step(s), then what they applied, into the same row
    assert loop.index("control_step(") < loop.index("physics(") < loop.index("applied(pa, row[")
    assert "applied(" not in src and "record" not in src  # the step sees its row only


def test_a_new_slot_is_a_declaration(monkeypatch):
    """An estimator between the sensors and the controller, declared as a slot (its port, phase and
    call) with its count and parts fields, and nothing else: the step's source runs it after the
    sensor stages on their measurement, the controller reads its port, and the record keeps the
    sensors' measurement (the slot keeps none)."""
    import dataclasses

    from quadctl.flight import step as flight_step

    slot = flight_step.Slot("estimator", "estimators", "estimator", "q", flight_step.Port("xe", "12", "the estimated state"), "k, t", "measure")
    monkeypatch.setattr(flight_step, "SLOTS", (*flight_step.SLOTS[:1], slot, *flight_step.SLOTS[1:]))

    @dataclasses.dataclass(frozen=True)
    class Shape(StepShape):
        estimators: int = 0

    @dataclasses.dataclass(frozen=True)
    class Parts(flight_step.StepParts):
        estimators: tuple = ()

    shape = Shape(plant_arrays=1, compiled_controller=False, sensors=1, estimators=1)
    src = step_source(shape)
    order = ["sensor0(sm0, sp0, k, t, x)", "row[at + i] = x[i]", "xe[i] = x[i]", "estimator0(qm0, qp0, k, t, xe)", "controller(k, t, xe, u)"]
    assert [src.index(line) for line in order] == sorted(src.index(line) for line in order)
    seen = {}

    def sensor(mem, par, k, t, x):
        x[0] += 1.0  # the measurement: true x + 1

    def estimator(mem, par, k, t, xe):
        xe[0] *= 10.0  # the estimate of it

    def controller(k, t, x, u):
        seen["x"] = float(x[0])
        u[:] = (15.0, 0.0, 0.0, 0.0)

    def measure(pa, s):
        s[:] = 0.5

    nothing = lambda *args: None  # noqa: E731
    parts = Parts(shape, measure, nothing, nothing, nothing, controller, nothing, sensors=(sensor,), estimators=(estimator,))
    step = flight_step.python_step(parts)
    limits = np.zeros(len(LIMITS))
    limits[[LIMITS.max_position_error, LIMITS.max_tilt, LIMITS.substeps]] = (10.0, 10.0, 1.0)
    limits[LIMITS.measured_at] = MEASURED_AT
    limits[LIMITS.signals_at] = MEASURED_AT + 12
    limits[LIMITS.upper_u1 : LIMITS.upper_u1 + 4] = 100.0
    limits[LIMITS.lower_u1 : LIMITS.lower_u1 + 4] = -100.0
    row = np.zeros(MEASURED_AT + 12)
    z4, z12 = np.zeros(4), np.zeros(12)
    refs, dist = np.full((1, 12), 0.5), np.zeros((1, 6))
    args = (0, row, refs, dist, limits, np.zeros(1), z4, z4, np.zeros(0, dtype=np.int64), z12, np.zeros(4), np.zeros(4), np.zeros(6), np.zeros(12))
    assert step(*args, None, None, None, None) == 0
    assert seen["x"] == (0.5 + 1.0) * 10.0  # the controller read the estimator's port, fed by the sensors'
    assert row[MEASURED_AT] == 1.5  # the record keeps the sensors' measurement


@njit(cache=True)
def _bias_through_a_new_array(mem, par, k, t, x):
    """SensorBias's kernel by way of an array it allocates (which needs numba's reference counting)."""
    offsets = np.empty(12)
    for i in range(12):
        offsets[i] = par[2 + i] if par[0] <= t < par[1] else 0.0
    for i in range(12):
        x[i] = x[i] + offsets[i]


@dataclasses.dataclass(frozen=True)
class AllocatingBias(SensorBias):
    kernel = _bias_through_a_new_array


def test_a_kernel_that_allocates_flies_the_counted_loop_bit_for_bit():
    # The compiled loop runs without numba's reference counting; a part that allocates cannot compile
    # so, and the flight takes the loop's counted twin: still compiled, the same numbers as the Python path.
    bias = {"x": 0.02, "phi": -0.01}
    allocating = fly("pid", SHORT, stages=[AllocatingBias(bias=bias, start=1.0)])
    assert allocating.info["loop"] == {"compiled": True, "whole_flight": True, "python_parts": []}
    identical(allocating, fly("pid", SHORT, stages=[SensorBias(bias=bias, start=1.0)]))
    identical(allocating, fly("pid", SHORT, stages=[AllocatingBias(bias=bias, start=1.0)], python_loop=True))
    assert np.abs(allocating.states[:, 0] - fly("pid", SHORT).states[:, 0]).max() > 1e-3  # the bias acted


def test_a_stage_without_kernel_or_apply_is_refused_clearly():
    class Nothing(ActuatorStage):
        pass

    with pytest.raises(ConfigError, match="Nothing has neither a kernel nor an apply"):
        fly("pid", SHORT, plant="analytic", stages=[Nothing()])


@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
def test_signals_are_the_named_memory_slots(controller):
    ctrl = make_controller(controller, params=nominal_params(), dt=DT)
    assert names_of(ctrl.memory)[SIGNALS_START : SIGNALS_START + len(ctrl.signal_names)] == ctrl.signal_names
    result = fly(ctrl, SHORT)
    assert result.signals.shape == (len(result), len(ctrl.signal_names))
    assert tuple(result.signals[-1]) == ctrl.signals()  # the record holds what signals() reads
    assert ctrl.signal(ctrl.signal_names[0]) == ctrl.signals()[0]
    assert names_of(RECORD)[:12] == STATE_FIELDS
    assert all(isinstance(s, Signal) for s in result.signal_spec)


def test_layout_names_are_unique():
    assert index_layout("T", ("a", "b")).b == 1
    with pytest.raises(ValueError, match="duplicate"):
        index_layout("T", ("a", "b", "a"))


def test_parallel_flights_come_back_identical_through_shared_memory():
    from pathlib import Path

    from quadctl.batch import fly_many

    jobs = [dict(controller=name, scenario=SHORT, seed=i) for i, name in enumerate(BUILTIN_CONTROLLERS)]
    before = set(Path("/dev/shm").glob("psm_*")) if Path("/dev/shm").is_dir() else set()
    serial, parallel = fly_many(jobs, processes=1), fly_many(jobs, processes=2)
    for a, b in zip(serial, parallel):
        identical(a, b)
        assert a.info["seed"] == b.info["seed"] and b.states.flags.writeable
    if Path("/dev/shm").is_dir():
        assert set(Path("/dev/shm").glob("psm_*")) <= before  # every block freed


class CountingMujocoPlant(MujocoPlant):
    """A user's plant that does something every physics step: the whole compiled loop must not skip it."""

    def reset(self, **kwargs):
        super().reset(**kwargs)
        self.calls = 0

    def step(self):
        self.calls += 1
        super().step()


def test_a_step_override_is_called_every_physics_step():
    plant = {}
    register_plant("counting", lambda params, timestep: plant.setdefault("p", CountingMujocoPlant("body", params=params, timestep=timestep)))
    try:
        r = fly("pid", SHORT, plant="counting", control_dt=2 * DT)
        assert plant["p"].calls == 2 * len(r) and not r.info["loop"]["whole_flight"]
        assert "CountingMujocoPlant overrides step()" in r.info["loop"]["python_parts"][0]
        identical(r, fly("pid", SHORT, control_dt=2 * DT))  # the same physics, through the method
    finally:
        PLANTS.unregister("counting")


def test_the_whole_flight_runs_as_one_compiled_loop_where_every_part_has_kernels():
    for plant in ("mujoco", "mujoco-generalized", "analytic"):
        loop = fly("ndob-afntsm", SHORT, plant=plant, stages=[SensorLatency(1), TorqueLimitFault("u4", 0.5, 0.0)]).info["loop"]
        assert loop == {"compiled": True, "whole_flight": True, "python_parts": []}


def test_a_flight_from_the_command_line_imports_neither_scipy_linalg_nor_glfw():
    """Cold start: numba starts without its BLAS check importing scipy.linalg (quadctl.flight.jit), and a
    fly that renders nothing skips MuJoCo's GLFW probe; a flight's kernels still load and fly."""
    import os
    import subprocess
    import sys

    code = (
        "import sys, io, contextlib\n"
        "from quadctl.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['fly', '--scenario', '1', '--duration', '3', '--json']) == 0\n"
        "print(sorted(m for m in ('scipy.linalg', 'glfw', 'numba.np.arraymath') if m in sys.modules))\n"
        "import numpy as np\n"
        "from numba import njit\n"
        "print(float(njit(lambda a, b: np.dot(a, b))(np.ones(3), np.ones(3))))\n"  # BLAS still compiles, on demand
    )
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout.split()
    assert out[-2:] == ["['numba.np.arraymath']", "3.0"]


def test_a_stop_flag_set_from_another_thread_ends_a_flight_within_its_check_interval():
    """quadctl.flight.loop.stopping: a sweep's threads stop their flights in progress on Ctrl-C."""
    import threading

    import numpy as np

    from quadctl.flight.loop import FlightStopped, stopping
    from quadctl.flight.step import STOP_EVERY

    with stopping(np.ones(1)), pytest.raises(FlightStopped, match="stopped at control step 0 of"):
        fly("pid", "1", plant="analytic")
    flag, outcome = np.zeros(1), {}

    def long_flight():
        with stopping(flag):
            try:
                outcome["result"] = fly("pid", "1", plant="analytic", duration=20_000.0)  # 2.2 million steps
            except FlightStopped as exc:
                outcome["stopped"] = str(exc)

    flying = threading.Thread(target=long_flight)
    flying.start()
    flying.join(2.0)  # the set-up of 2.2 million steps takes about a second; then the loop flies for seconds
    flag[0] = 1.0
    flying.join(30.0)
    assert not flying.is_alive() and "result" not in outcome, outcome
    step = int(outcome["stopped"].split("control step ")[1].split()[0])
    assert step % STOP_EVERY == 0 and step < 2_222_223, outcome  # stopped at a check, before the end
    assert fly("pid", "1", plant="analytic").ok  # outside the block the flag is not looked at
