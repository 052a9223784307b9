"""The one flight loop: a control step (:mod:`quadctl.flight.step`), then the plant's physics step(s).

:func:`run_pipeline` binds a flight's parts — plant, sensor stages, controller, actuator stages — to
the step's names: each part's declared kernel where it has one whose declaration holds
(:mod:`quadctl.kernels`), its Python methods otherwise. If every part is compiled the step is the
compiled one; if any is not, the same step runs as Python and ``info["loop"]`` names the parts that
made it so. Either way this loop drives it and the checks, the record and the failures are the same.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import threading
import time as wallclock
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadctl.controllers.base import CompiledController, Controller
from quadctl.errors import ConfigError, SimulationError
from quadctl.flight.record import LIMITS, MEASURED_AT, failure_dict, failure_of, record_rows, record_width
from quadctl.flight.step import (
    PHYSICS_FAILED,
    STOPPED,
    SLOTS,
    StepParts,
    added_ports,
    StepShape,
    compiled_step,
    compiled_steps,
    loop_source,
    python_loop,
    python_step,
    python_steps,
    step_source,
)
from quadctl.layout import pack
from quadctl.plant.base import Plant, point_torque
from quadctl.stages.base import Stage
from quadctl.state import COMMAND_FIELDS, Reference, State

_NEVER = np.zeros(1)  # the stop flag of flights flown outside any stopping() block: never set
_STOP = threading.local()


class FlightStopped(KeyboardInterrupt):
    """A flight ended by its stop flag (:func:`stopping`), from another thread: not a result."""


@contextlib.contextmanager
def stopping(flag: np.ndarray):
    """Flights this thread flies inside the block look at ``flag[0]`` every few hundred control steps
    and raise :class:`FlightStopped` once another thread sets it to 1 (a sweep's threads stopping on
    Ctrl-C: the compiled loop runs without the GIL, so nothing else could reach it)."""
    before = getattr(_STOP, "flag", _NEVER)
    _STOP.flag = flag
    try:
        yield flag
    finally:
        _STOP.flag = before


_new_tuple = tuple.__new__  # _new_tuple(State, values) builds the NamedTuple without its Python-level __new__
LOG = logging.getLogger("quadctl")


@dataclass
class LoopOutcome:
    record: np.ndarray  # the kept rows: control steps 0, every, 2 every, ...
    samples: int  # control steps flown (a diverged flight keeps the rows before its failure)
    failure: dict[str, Any] | None
    compiled: bool
    python_parts: list[str] = field(default_factory=list)  # why the step ran in Python
    compile_s: float = 0.0  # numba compiling the step and loop for this combination, or loading them from its cache
    loop_s: float = 0.0  # the loop without compile_s
    whole_flight: bool = False  # the whole flight, physics included, ran as one compiled loop
    every: int = 1  # the record keeps every ``every``-th control step
    metrics_acc: np.ndarray | None = None  # the metrics accumulated from every step (quadctl.flight.tap), when given a tap

    @property
    def rows(self) -> int:
        """Rows of ``record`` flown: the kept control steps before the failure (all, if none)."""
        return record_rows(self.samples, self.every)


def _plant_part(plant: Plant, why: list[str]) -> tuple[tuple[Any, ...], tuple[np.ndarray, ...], Any, Any]:
    """(measure, actuate, disturb, applied), arrays, physics kernel or None, its argument."""
    reason = type(plant).python_only
    kernels = plant.compiled_kernels() if reason is None else None
    if kernels is not None:
        return (kernels.measure, kernels.actuate, kernels.disturb, kernels.applied), tuple(kernels.arrays), kernels.physics, kernels.physics_arg
    why.append(f"plant: {reason or f'{type(plant).__name__} declares no compiled kernels for this variant'}")
    state, write, disturb, applied = plant.state, plant._write_command, plant.set_disturbance, plant.applied_command

    def measure_py(pa: Any, s: np.ndarray) -> None:
        s[:] = state()

    def actuate_py(pa: Any, u: np.ndarray) -> None:
        write(*u.tolist())

    def disturb_py(pa: Any, d: np.ndarray) -> None:
        if d.shape[0] > 6:  # a force at a body point: as the accelerations it gives at this attitude
            d = point_force_accelerations(d, plant)
        disturb(tuple(d[:3].tolist()), tuple(d[3:6].tolist()))

    def applied_py(pa: Any, out: np.ndarray) -> None:
        out[:] = applied()

    return (measure_py, actuate_py, disturb_py, applied_py), (np.zeros(1),), None, None


def point_force_accelerations(d: np.ndarray, plant: Plant) -> np.ndarray:
    """(d_p, d_a) of a disturbance row of 12: plus F / m and J^-1 (r x R^T F) for the world force F =
    d[6:9] at the body point r = d[9:12], at the plant's attitude now (Python plants' path)."""
    pose = np.array([0.0, 0.0, 0.0, *plant.quaternion()])
    out = np.array(d[:6], dtype=float)
    out[:3] += d[6:9] / plant.params.mass
    out[3:] += np.array(point_torque(d, pose)) / np.array(plant.params.inertia)
    return out


def _controller_part(ctrl: Controller, refs: np.ndarray, kept: np.ndarray, why: list[str]) -> tuple[Any, Any, np.ndarray, np.ndarray, int, bool]:
    """(controller, signals, mem, par, signal start, compiled); ``kept``: the indices of the signals recorded."""
    if isinstance(ctrl, CompiledController) and type(ctrl).python_only is None:
        return type(ctrl).kernel, None, ctrl.mem, ctrl.par, ctrl.signal_start, True
    why.append(f"controller: {type(ctrl).python_only or f'{type(ctrl).__name__} is a Python controller (no kernel)'}")
    references = [_new_tuple(Reference, row) for row in refs.tolist()]
    update, signals, count, picked = ctrl.update, ctrl.signals, len(ctrl.signal_spec), kept.tolist()
    every_signal = picked == list(range(count))

    def control_py(k: int, t: float, x: np.ndarray, u: np.ndarray) -> None:
        u[:] = update(t, _new_tuple(State, x.tolist()), references[k])

    def signals_py(out: np.ndarray) -> None:
        values = signals()
        if len(values) != count:
            raise ConfigError(f"controller {ctrl.name or type(ctrl).__name__}: signals() returned {len(values)} values for {count} declared signals")
        out[: len(picked)] = values if every_signal else [values[i] for i in picked]

    return control_py, signals_py, np.zeros(1), np.zeros(1), 0, False


def _stage_part(stage: Stage, why: list[str]) -> Any:
    reason = type(stage).python_only
    if reason is None and type(stage).kernel is not None:
        return type(stage).kernel
    if type(stage).apply is Stage.apply:
        raise ConfigError(f"stage {type(stage).__name__} has neither a kernel nor an apply() of its own")
    why.append(f"{stage.kind} stage: {reason or f'{type(stage).__name__} is a Python stage'}")
    return stage.apply


def _sampler_parts(sensors: Sequence[tuple[Stage, Any, Any]], why: list[str]) -> tuple[tuple[int, ...], tuple[Any, ...]]:
    """(indices, sample functions) of the sensor stages that sample after every physics step: the
    sample kernel where the stage declares one and is compiled, else its ``sample`` method (in Python)."""
    indices, fns = [], []
    for i, (stage, _, _) in enumerate(sensors):
        if not stage.samples_physics_steps():
            continue
        indices.append(i)
        if type(stage).python_only is None and type(stage).sample_kernel is not None:
            fns.append(type(stage).sample_kernel)
        else:
            why.append(f"sensor stage: {type(stage).python_only or f'{type(stage).__name__} samples the physics steps in Python (no sample_kernel)'}")
            fns.append(stage.sample)
    return tuple(indices), tuple(fns)


@dataclass
class BoundPipeline:
    """A flight's parts bound to the step's names (:class:`StepParts`) with the arrays the step reads
    and writes: what :func:`run_pipeline` flies to the end and :class:`PipelineStepper` one command at
    a time. ``why``: the reasons the step runs in Python (empty: compiled)."""

    parts: StepParts
    args: tuple  # the step's arguments after (k, row): refs, dist, limits, plant arrays, controller arrays, scratch, stage arrays
    record: np.ndarray
    scratch: np.ndarray
    physics_arg: Any
    why: list[str]
    errors: list[SimulationError]  # raised by a Python physics step
    physics_py: Any  # the plant's step() as the loop's physics
    acc: np.ndarray | None = None


def bind_pipeline(
    *,
    plant: Plant,
    controller: Controller | None,
    sensors: Sequence[tuple[Stage, Any, Any]],
    actuators: Sequence[tuple[Stage, Any, Any]],
    events: Sequence[tuple[Stage, Any, Any]] = (),
    refs: np.ndarray,
    dist: np.ndarray,
    steps: int,
    substeps: int,
    control_dt: float,
    max_position_error: float,
    max_tilt: float,
    python: bool = False,
    every: int = 1,
    kept_signals: np.ndarray | None = None,
    metrics_tap: np.ndarray | None = None,
) -> BoundPipeline:
    """The parts of a flight bound for its loop (:func:`run_pipeline` has the arguments). ``controller``
    None: the controller's slot is left to the caller, who writes each command into the row
    (:class:`PipelineStepper`); the record then keeps no signals."""
    why: list[str] = ["asked for the Python loop"] if python else []
    signal_spec = controller.signal_spec if controller is not None else ()
    kept = np.arange(len(signal_spec), dtype=np.int64) if kept_signals is None else np.asarray(kept_signals, dtype=np.int64)
    (measure, actuate, disturb, applied), arrays, physics, physics_arg = _plant_part(plant, why)
    if controller is not None:
        ctrl_fn, signals_fn, cm, cp, signal_start, ctrl_compiled = _controller_part(controller, refs, kept, why)
    else:
        ctrl_fn, signals_fn, cm, cp, signal_start, ctrl_compiled = None, None, np.zeros(1), np.zeros(1), 0, True
    groups = {"sensors": sensors, "actuators": actuators, "events": events}  # each slot's (stage, mem, par), by its field (SLOTS)
    fns = {slot.field: tuple(_stage_part(stage, why) for stage, _, _ in groups[slot.field]) for slot in SLOTS}
    samplers, sampler_fns = _sampler_parts(sensors, why)
    shape = StepShape(plant_arrays=len(arrays), compiled_controller=ctrl_compiled, metrics=metrics_tap is not None, samplers=samplers,
                      **{slot.field: len(groups[slot.field]) for slot in SLOTS})  # fmt: skip
    parts = StepParts(shape, measure, actuate, disturb, applied, ctrl_fn, signals_fn, physics=physics if not why else None, samplers=sampler_fns, **fns)

    signals_at = record_width(bool(sensors), 0)
    width = record_width(bool(sensors), len(kept))
    record, scratch = np.zeros((record_rows(steps, every), width)), np.zeros(width)
    values = {"max_position_error": max_position_error, "max_tilt": max_tilt, "substeps": substeps, "control_dt": control_dt,
              "measured_at": MEASURED_AT, "signals_at": signals_at, "signals_from": signal_start}  # fmt: skip
    for c, lo, hi in zip(COMMAND_FIELDS, plant.params.limits.lower(), plant.params.limits.upper()):
        values[f"lower_{c}"], values[f"upper_{c}"] = lo, hi
    limits = pack(LIMITS, values)
    args = (refs, dist, limits, *arrays, cm, cp, kept, np.zeros(12), np.zeros(4), np.zeros(4), np.zeros(dist.shape[1]))  # x, ua, uc, dz
    args += tuple(np.zeros(int(port.size)) for port in added_ports())
    args += tuple(a for slot in SLOTS for _, mem, par in groups[slot.field] for a in (mem, par))
    acc = None
    if metrics_tap is not None:
        from quadctl.flight.tap import new_accumulator

        acc = new_accumulator()
        args += (acc, np.ascontiguousarray(metrics_tap, dtype=np.float64))

    errors: list[SimulationError] = []

    def physics_py(pa: Any, arg: Any) -> int:
        try:
            plant.step()
        except SimulationError as exc:  # the plant's own check (MuJoCo reset itself)
            errors.append(exc)
            return 1
        return 0

    return BoundPipeline(parts, args, record, scratch, physics_arg, why, errors, physics_py, acc)


def run_pipeline(*, plant: Plant, controller: Controller, steps: int, substeps: int, control_dt: float, max_position_error: float, max_tilt: float,
                 every: int = 1, **parts: Any) -> LoopOutcome:  # fmt: skip
    """Fly ``steps`` control steps; ``sensors`` and ``actuators``: (stage, mem, par), prepared for this
    flight. ``python``: run the step as Python even where every part is compiled (same numbers, slower;
    for checking a kernel against its Python path). The record keeps control steps 0, ``every``,
    2 ``every``, ... and of the controller's signals those at ``kept_signals`` (default: all).
    ``metrics_tap`` (:func:`quadctl.flight.tap.metrics_tap`): the loop also accumulates the metrics from
    every control step into the outcome's ``metrics_acc``."""
    bound = bind_pipeline(plant=plant, controller=controller, steps=steps, substeps=substeps, control_dt=control_dt,
                          max_position_error=max_position_error, max_tilt=max_tilt, every=every, **parts)  # fmt: skip
    parts_, args, record, scratch, physics_arg, why = bound.parts, bound.args, bound.record, bound.scratch, bound.physics_arg, bound.why
    compile_s, python_parts = 0.0, list(why)
    if why:
        loop = python_loop(dataclasses.replace(parts_, physics=bound.physics_py), python_step(parts_))
    else:
        step, compiled_loop, new = compiled_step(parts_)
        if new:  # not in numba's disk cache yet: say so before the wait, once
            LOG.info("compiling the flight's step for this combination of parts once (numba, ~2-20 s; cached on disk afterwards)")
        if compiled_loop is None:
            python_parts.append(f"physics: {type(plant).__name__} declares no physics kernel (its step() runs in Python)")
            compile_s += _compile_now(step, (0, scratch, *args))
            loop = python_loop(dataclasses.replace(parts_, physics=bound.physics_py), step)
        else:  # the loop's machine code holds the step's: the step itself is never called from Python
            loop = compiled_loop
            compile_s += _compile_now(loop, (steps, substeps, every, physics_arg, _NEVER, record, scratch, *args))
    began = wallclock.perf_counter()
    samples, code = loop(steps, substeps, every, physics_arg, getattr(_STOP, "flag", _NEVER), record, scratch, *args)
    loop_s = wallclock.perf_counter() - began
    if code == STOPPED:
        raise FlightStopped(f"the flight was stopped at control step {samples} of {steps}")
    failure = failure_at(code, samples, bound, plant, control_dt, max_position_error, max_tilt)
    return LoopOutcome(
        record, samples, None if failure is None else failure_dict(failure), not why, python_parts, compile_s, loop_s, not python_parts, every, bound.acc
    )


def failure_at(
    code: int, step: int, bound: BoundPipeline, plant: Plant, control_dt: float, max_position_error: float, max_tilt: float
) -> SimulationError | None:
    """The flight's error for a step's ``code`` at control step ``step`` (None for 0): a physics
    step's (the plant's own words), or a check's (:func:`failure_of`)."""
    if code >= PHYSICS_FAILED:
        return bound.errors[-1] if bound.errors else plant.physics_error(code - PHYSICS_FAILED)
    if code:
        return failure_of(code, step * control_dt, plant.time(), max_position_error, max_tilt)
    return None


class PipelineStepper:
    """A bound flight flown one command at a time: the flight loop as a generator that yields at the
    controller's slot (:func:`quadctl.flight.step.steps_source`), compiled where every part is, else
    Python. :meth:`start` runs the observation half of step 0; :meth:`advance` takes the command of
    step k, runs its action half and physics steps, then the observation half of step k + 1."""

    def __init__(self, bound: BoundPipeline, substeps: int, steps: int) -> None:
        self.bound, self.substeps, self.steps = bound, substeps, steps
        self.compiled = not bound.why
        self.why = list(bound.why)
        if self.compiled:
            self._steps, new = compiled_steps(bound.parts)
            if new:
                LOG.info("compiling the flight's steps for this combination of parts once (numba, ~2-20 s; cached on disk afterwards)")
        else:
            self._steps = python_steps(dataclasses.replace(bound.parts, physics=bound.physics_py))
        self.command = np.zeros(4)  # the command of the step under way: the generator reads it on its next step

    def start(self) -> int:
        """The flight from step 0 (a new generator): 0 once step 0 is observed, or the check's failing code."""
        b = self.bound
        self._next = self._steps(self.steps, self.substeps, b.physics_arg, self.command, b.record, *b.args).__next__
        return self._next()

    def advance(self, command: np.ndarray) -> int:
        """``command`` flies the step under way: 0 once the next step is observed, ENDED after the last
        step, or the failing code (a check's, 1 to 3, is the next step's)."""
        self.command[:] = command
        return self._next()


_READY: set[tuple[int, tuple[bytes, ...]]] = set()  # (dispatcher, argument fingerprints) compiled or loaded in this process


def _compile_now(dispatcher: Any, args: tuple) -> float:
    """Compile (or load from numba's cache) ``dispatcher`` for ``args`` now, so a flight's time does not
    include it: the seconds it took (0 if it was ready). The argument types are told apart by numba's
    own fingerprints (what its dispatcher matches calls by; microseconds, where typing every argument
    takes a millisecond a flight)."""
    from numba._dispatcher import compute_fingerprint

    key = (id(dispatcher), tuple(compute_fingerprint(a) for a in args))
    if key in _READY:
        return 0.0
    import numba

    signature = tuple(numba.typeof(a) for a in args)
    began = wallclock.perf_counter()
    if not (signature in dispatcher.overloads or any(tuple(s) == signature for s in dispatcher.signatures)):
        dispatcher.compile(signature)
    _READY.add(key)
    return wallclock.perf_counter() - began


@dataclass(frozen=True)
class Explanation:
    """What a flight's loop is made of: each part, compiled or Python and why, and the emitted source."""

    parts: tuple[tuple[str, str, bool, str], ...]  # (slot, part, compiled, why)
    compiled: bool  # the control step is compiled
    whole_flight: bool  # the physics too: the whole flight is one compiled call
    source: str  # the generated step (and loop) as numba compiles it
    slots: tuple[tuple[str, str, str, str, int], ...] = ()  # (slot, phase, port, its meaning, parts in it): quadctl.flight.step.SLOTS

    def text(self) -> str:
        width = max(len(slot) for slot, *_ in self.parts)
        lines = [f"  {slot:<{width}}  {'compiled' if ok else 'Python  '}  {part}" + (f"  ({why})" if why else "") for slot, part, ok, why in self.parts]
        slots = [f"  {kind:<12} {phase:<8} {port:<16} {count} part{'' if count == 1 else 's'}  ({meaning})" for kind, phase, port, meaning, count in self.slots]
        loop = "one compiled call (physics included)" if self.whole_flight else ("a compiled step in a Python loop" if self.compiled else "Python")
        return "\n".join(["parts:", *lines, f"loop: {loop}", "", "slots (their ports, the parts that fill them):", *slots, "", "emitted source:", self.source])


def explain_parts(*, plant: Plant, controller: Controller, sensors: Sequence[tuple[Stage, Any, Any]], actuators: Sequence[tuple[Stage, Any, Any]],
                  events: Sequence[tuple[Stage, Any, Any]] = (), python: bool = False) -> Explanation:  # fmt: skip
    """The parts :func:`run_pipeline` binds for these arguments, each with why it runs where it does."""
    rows: list[tuple[str, str, bool, str]] = []
    why_all: list[str] = ["asked for the Python loop"] if python else []

    def add(slot: str, name: str, reasons: list[str]) -> None:
        rows.append((slot, name, not reasons, "; ".join(r.split(": ", 1)[-1] for r in reasons)))
        why_all.extend(reasons)

    why: list[str] = []
    _, arrays, physics, _ = _plant_part(plant, why)
    add("plant", type(plant).__name__, why)
    why = []
    _, _, _, _, _, ctrl_compiled = _controller_part(controller, np.zeros((1, 8)), np.arange(len(controller.signal_spec), dtype=np.int64), why)
    add("controller", controller.name or type(controller).__name__, why)
    groups = {"sensors": sensors, "actuators": actuators, "events": events}
    for slot in SLOTS:
        for stage, _, _ in groups[slot.field]:
            why = []
            _stage_part(stage, why)
            add(f"{slot.kind} stage", stage.describe(), why)
    shape = StepShape(plant_arrays=len(arrays), compiled_controller=ctrl_compiled, samplers=_sampler_parts(sensors, why_all)[0],
                      **{slot.field: len(groups[slot.field]) for slot in SLOTS})  # fmt: skip
    compiled, whole = not why_all, not why_all and physics is not None
    source = step_source(shape) + ("\n\n" + loop_source(shape, inline_step=True) if whole else "")
    slots = tuple((slot.kind, slot.phase, slot.port.label, slot.port.meaning, len(groups[slot.field])) for slot in SLOTS)
    return Explanation(tuple(rows), compiled, whole, source, slots)


__all__ = [
    "run_pipeline",
    "bind_pipeline",
    "BoundPipeline",
    "PipelineStepper",
    "failure_at",
    "explain_parts",
    "Explanation",
    "LoopOutcome",
    "FlightStopped",
    "stopping",
]
