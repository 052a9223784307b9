"""One control step of the flight pipeline, written once, run compiled or in Python.

The step does, in this order: read the true state out of the plant into the step's record row;
check it against the divergence limits; copy it to the measurement and run the sensor stages on it;
run the controller; record its command and the kept signals; run the actuator stages on a copy of the
command; clamp it to the vehicle's limits (eq. (76)); hand it and the environment's disturbance to the
plant. :func:`loop_source` then runs the plant's physics step(s) and records the command they applied.
The row is the record's next row on the control steps the record keeps (every ``every``-th), a
scratch row on the others.

:func:`step_source` writes that order as the source of one function for a given combination of parts
(how many stages, which parts are compiled). Where every part is compiled, the function is compiled
with numba as one step specialised for that combination, built once per combination and cached on
disk when every kernel can be imported by name (:func:`compiled_step`); otherwise the *same source*
runs as Python, calling each compiled part's kernel and each Python part's method (:func:`python_step`).
Both paths execute the same statements on the same numbers, so they fly bit-identical flights.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
from dataclasses import dataclass
from typing import Any

from quadctl.flight.record import APPLIED_AT, COMMAND_AT, LIMITS, NAN_COMMAND, STATE_AT, divergence_code
from quadctl.plant.base import clamp_command

#: What the generated source takes from quadctl itself.
_SUPPORT = {"divergence_code": divergence_code, "clamp_command": clamp_command}
_PLANT_PARTS = ("measure", "actuate", "disturb", "applied")


@dataclass(frozen=True)
class StepShape:
    """What the source of a step depends on: the number of parts in each slot (:data:`SLOTS`) and of
    plant arrays, and whether the controller is compiled (a kernel on arrays) or a Python ``update``."""

    plant_arrays: int
    compiled_controller: bool
    sensors: int = 0  # the parts of each slot (SLOTS, by its field)
    actuators: int = 0
    events: int = 0  # environment stages that act in the step (pushes by event): they add to the row dz
    metrics: bool = False  # the record keeps fewer steps: the loop accumulates the metrics from every step (quadctl.flight.tap)
    samplers: tuple[int, ...] = ()  # the sensor stages (by index) that sample after every physics step (an IMU at its own rate)


@dataclass(frozen=True)
class Port:
    """A named array of the step that a slot's parts change in place: ``size``, the number of its
    values as the step's source writes it (a number, or an expression of the flight's arrays)."""

    name: str
    size: str
    meaning: str
    values: str = ""  # how many values, as said to a reader (default: size)

    @property
    def label(self) -> str:
        return f"{self.name}[{self.values or self.size}]"


@dataclass(frozen=True)
class Slot:
    """A place in the control step where a group of parts runs, declared as data: the template reads
    these declarations, so a new slot is a new entry (and its count in :class:`StepShape` and its parts
    in :class:`StepParts`, both named ``field``), not an edit of the step's source.

    The slot runs in ``phase`` ("measure": on the true state, after its check, before the controller;
    "command": on the controller's command, before the clamp; "disturb": on each physics step's
    disturbance row, before the plant takes it). With parts, it copies the value flowing through its
    phase into its :class:`Port` ``port``, calls each part i as
    ``{name}{i}({arrays}m{i}, {arrays}p{i}, {reads}, {port})`` (the part's own memory and parameters,
    then what it reads of the step), and hands the port on: to the next slot of the phase, then to the
    phase's consumer (the controller, the clamp, the plant). ``record``: the :data:`LIMITS` entry where
    the port is kept in the record's row, if it is."""

    kind: str  # the stage kind whose stages fill the slot (quadctl.stages.base.KINDS)
    field: str
    name: str
    arrays: str
    port: Port
    reads: str
    phase: str
    record: str | None = None


#: The step's slots, in the order their parts' arrays follow the step's own arguments.
SLOTS = (
    Slot("sensor", "sensors", "sensor", "s", Port("x", "12", "the measured state, what the controller reads"), "k, t", "measure", "measured_at"),
    Slot("actuator", "actuators", "actuator", "a", Port("ua", "4", "the command the plant is given, before the clamp"), "k, t", "command"),
    Slot("environment", "events", "event", "e", Port("dz", "dz.shape[0]", "the disturbance row the plant takes", "6 or 12"), "k, t, s", "disturb"),
)  # fmt: skip


def _stage_args(shape: StepShape) -> list[str]:
    return [f"{slot.arrays}m{i}, {slot.arrays}p{i}" for slot in SLOTS for i in range(getattr(shape, slot.field))]


def _fills(shape: StepShape, phase: str) -> bool:
    """Some slot of ``phase`` has parts in ``shape``."""
    return any(getattr(shape, slot.field) for slot in SLOTS if slot.phase == phase)


def _phase_lines(shape: StepShape, phase: str, value: str, indent: str = "") -> tuple[list[str], str]:
    """(the lines of ``phase``'s slots on the step's ``value``, what flows out of them): each slot
    with parts copies what flows in into its port, runs its parts on it and passes it on (:class:`Slot`)."""
    lines: list[str] = []
    for slot in SLOTS:
        count = getattr(shape, slot.field)
        if slot.phase != phase or not count:
            continue
        port = slot.port
        lines += [f"for i in range({port.size}):", f"    {port.name}[i] = {value}[i]"]
        lines += [f"{slot.name}{i}({slot.arrays}m{i}, {slot.arrays}p{i}, {slot.reads}, {port.name})" for i in range(count)]
        if slot.record is not None:
            lines += [f"at = int(limits[{getattr(LIMITS, slot.record)}])", f"for i in range({port.size}):", f"    row[at + i] = {port.name}[i]"]
        value = port.name
    return [indent + line for line in lines], value


def _disturb_lines(shape: StepShape, row: str, indent: str) -> list[str]:
    """Hand the plant disturbance row ``row``, through the disturb phase's slots (the event stages add
    to a copy of it, reading the true state s)."""
    lines, value = _phase_lines(shape, "disturb", row, indent)
    return [*lines, f"{indent}disturb(pa, {value})"]


def step_source(shape: StepShape, *, decorate: str = "") -> str:
    """The Python source of ``control_step`` for ``shape`` (``decorate``: a line before the ``def``)."""
    pa = [f"pa{i}" for i in range(shape.plant_arrays)]
    lines = [
        *([decorate] if decorate else []),
        f"def control_step({', '.join(_step_args(shape))}):",
        f"    pa = ({', '.join(pa)}{',' if len(pa) == 1 else ''})",
        *_step_lines(shape, "    ", "return {}"),
        "    return 0",
    ]
    return "\n".join(lines) + "\n"


def _step_lines(shape: StepShape, indent: str, fail: str) -> list[str]:
    """The statements of one control step (module doc) on ``row``, each indented by ``indent``; a
    failing check runs ``fail`` with its code (``"return {}"`` in the step function; the compiled loop
    holds the same statements in its own body, where a failure ends the flight at step k)."""
    return [indent + line for line in (*_observe_lines(shape, fail), *_control_lines(shape), *_act_lines(shape, fail))]


def _observe_lines(shape: StepShape, fail: str) -> list[str]:
    """The step up to the controller's input: the true state read into the row, checked against the
    divergence limits, copied to the measurement and run through the sensor stages (``x``, or ``s``
    without sensors, is what the controller's slot reads)."""
    L = LIMITS
    lines = [
        f"t = k * limits[{L.control_dt}]",
        f"s = row[{STATE_AT}:{STATE_AT + 12}]",
        "measure(pa, s)",
        "r = refs[k]",
        f"code = divergence_code(s, r, limits[{L.max_position_error}], limits[{L.max_tilt}])",
        "if code != 0:",
        "    " + fail.format("code"),
    ]
    return lines + _phase_lines(shape, "measure", "s")[0]


def _control_lines(shape: StepShape) -> list[str]:
    """The controller's slot: the measurement in, the command ``u`` (the row's) and the kept signals out."""
    L = LIMITS
    measured = _phase_lines(shape, "measure", "s")[1]
    lines = [f"u = row[{COMMAND_AT}:{COMMAND_AT + 4}]"]
    if shape.compiled_controller:
        lines += [
            f"controller(cm, cp, {measured}, r, u)",
            f"at, start = int(limits[{L.signals_at}]), int(limits[{L.signals_from}])",
            "for i in range(signal_index.shape[0]):  # the kept signals (all, unless the flight keeps fewer)",
            "    row[at + i] = cm[start + signal_index[i]]",
        ]
    else:
        lines += [f"controller(k, t, {measured}, u)", f"signals(row[int(limits[{L.signals_at}]):])"]
    return lines


def _act_lines(shape: StepShape, fail: str) -> list[str]:
    """The step after the controller's slot: the actuator stages on a copy of the command ``u``, the
    clamp to the vehicle's limits (eq. (76)), the command and the first disturbance row to the plant."""
    L = LIMITS
    lines, command = _phase_lines(shape, "command", "u")
    lines += [
        f"channel = clamp_command({command}, limits[{L.lower_u1}:{L.lower_u1 + 4}], limits[{L.upper_u1}:{L.upper_u1 + 4}], uc)",
        "if channel != 0:",
        "    " + fail.format(f"{NAN_COMMAND} + channel"),
        "actuate(pa, uc)",
        *_disturb_lines(shape, f"dist[k * int(limits[{L.substeps}])]", ""),
    ]
    return lines


def _physics_lines(shape: StepShape, indent: str, fail: str) -> list[str]:
    """The control step's physics steps: the first, then each held one with its own disturbance row,
    each followed by the sampling sensor stages; then the command they applied into the row. A
    failing physics step runs ``fail`` with the flight's code for it."""
    failed = fail.format(f"{PHYSICS_FAILED} + code")
    lines = [
        "code = physics(pa, physics_arg)",
        "if code != 0:",
        f"    {failed}",
        *_sample_lines(shape, "k * substeps", ""),
        "for j in range(k * substeps + 1, (k + 1) * substeps):  # empty unless control_dt > physics_dt",
        *([f"    s = row[{STATE_AT}:{STATE_AT + 12}]", f"    t = k * limits[{LIMITS.control_dt}]"] if _fills(shape, "disturb") else []),
        *_disturb_lines(shape, "dist[j]", "    "),
        "    code = physics(pa, physics_arg)",
        "    if code != 0:",
        f"        {failed}",
        *_sample_lines(shape, "j", "    "),
        f"applied(pa, row[{APPLIED_AT}:{APPLIED_AT + 4}])  # what the physics step(s) applied",
    ]
    return [indent + line for line in lines]


#: What :func:`steps_source`'s generator yields after the last control step's physics.
ENDED = -1


def steps_source(shape: StepShape, *, decorate: str = "") -> str:
    """The source of ``flight_steps``, the flight loop as a generator that yields at the controller's
    slot, for a flight flown one command at a time (:meth:`quadctl.runner.Flight.step`). Each
    control step k: the observation half (the true state read into ``record[k]`` and checked, the
    sensor stages), then ``yield 0``: the caller reads the measurement and writes its command into
    ``command``; on the next ``next()``, the command into the row and the action half (the actuator
    stages, the clamp, the plant and the step's physics steps). A failure yields its code and ends
    the generator (a check's code, 1 to 3, is then the next step's); after the last step it yields
    :data:`ENDED`. The statements are the flight loop's own (:func:`loop_source`), so commands given
    this way fly the loop's numbers; the arguments are taken once, so a step costs a ``next()``."""
    pa = [f"pa{i}" for i in range(shape.plant_arrays)]
    fail = "yield {}; return"
    lines = [
        *([decorate] if decorate else []),
        f"def flight_steps(n, substeps, physics_arg, command, record, {', '.join(_step_args(shape)[2:])}):",
        f"    pa = ({', '.join(pa)}{',' if len(pa) == 1 else ''})",
        "    for k in range(n):",
        "        row = record[k]",
        *["        " + line for line in _observe_lines(shape, fail)],
        "        yield 0  # the controller's slot: the caller's command, in command, for step k",
        f"        u = row[{COMMAND_AT}:{COMMAND_AT + 4}]",
        "        for i in range(4):",
        "            u[i] = command[i]",
        *["        " + line for line in _act_lines(shape, fail)],
        *_physics_lines(shape, "        ", fail),
        f"    yield {ENDED}",
    ]
    return "\n".join(lines) + "\n"


def python_steps(parts: StepParts) -> Any:
    """``flight_steps`` of :func:`steps_source` run as Python, its names bound to ``parts``."""
    ns = parts.namespace()
    exec(compile(steps_source(parts.shape), "<quadctl flight steps>", "exec"), ns)  # noqa: S102 - our own generated source
    return ns["flight_steps"]


def _cache_key(parts: StepParts, *, with_controller: bool) -> tuple:
    """What a compiled step or loop is built from, for the process's caches: the shape and every
    kernel (the controller's only where its slot is compiled in)."""
    controller = (parts.controller,) if with_controller else ()
    return (parts.shape, *(getattr(parts, n) for n in (*_PLANT_PARTS, "physics")), *controller, *(getattr(parts, slot.field) for slot in SLOTS),
            parts.samplers)  # fmt: skip


def _bindings(parts: StepParts) -> tuple[dict[str, Any], dict[str, tuple[str, str]] | None]:
    """The kernels the generated source names, and the import path of each; None for the paths when
    some kernel has none (a closure, a kernel made at run time): then no file can import the step,
    and it is compiled in memory, uncached."""
    bindings = {k: v for k, v in parts.namespace().items() if v is not None}
    imports = {name: _import_path(fn) for name, fn in bindings.items()}
    return bindings, (imports if all(path is not None for path in imports.values()) else None)  # type: ignore[return-value]


def compiled_steps(parts: StepParts) -> tuple[Any, bool]:
    """(flight_steps, new): :func:`steps_source` compiled with numba for this combination of kernels,
    as :func:`compiled_step` builds the loop (once per process; from the disk cache when every
    kernel is importable by name). ``parts.physics`` must be a kernel."""
    key = _cache_key(parts, with_controller=False)
    with _COMPILING:
        built = _STEPS.get(key)
        if built is not None:
            return built, False
        bindings, imports = _bindings(parts)
        cached = None
        if imports is not None:
            cached = _cached_source(steps_source(parts.shape, decorate="@njit(cache=True, nogil=True)"), bindings, imports)
        if cached is not None:
            module, new = cached
            steps = module.flight_steps
        else:
            from numba import njit

            ns = dict(bindings)
            exec(compile(steps_source(parts.shape), "<quadctl compiled flight steps>", "exec"), ns)  # noqa: S102
            steps, new = njit(ns["flight_steps"], nogil=True), True
        _STEPS[key] = steps
    return steps, new


#: The code a flight loop adds to a physics kernel's nonzero code.
PHYSICS_FAILED = 100
STOPPED = 1000  # the loop's code when its stop flag was set (quadctl.flight.loop.stopping)
STOP_EVERY = 512  # control steps between two looks at the stop flag (a power of two: a mask, not a division)


def _step_args(shape: StepShape) -> list[str]:
    pa = [f"pa{i}" for i in range(shape.plant_arrays)]
    metrics = ["acc", "tap"] if shape.metrics else []
    return ["k", "row", "refs", "dist", "limits", *pa, "cm", "cp", "signal_index", *_OWN_ARRAYS, *(p.name for p in added_ports()), *_stage_args(shape),
            *metrics]  # fmt: skip


#: The step's own arrays, bound by :func:`quadctl.flight.loop.bind_pipeline`: the built-in slots' ports
#: (x, ua, dz) and the clamped command (uc).
_OWN_ARRAYS = ("x", "ua", "uc", "dz")


def added_ports() -> list[Port]:
    """The ports of slots declared beyond the built-in ones: each is an argument of the step after its
    own arrays, an array of ``int(port.size)`` zeros that the binding makes."""
    return [slot.port for slot in SLOTS if slot.port.name not in _OWN_ARRAYS]


def _sample_lines(shape: StepShape, physics_step: str, indent: str) -> list[str]:
    """After physics step ``physics_step``: each sampling sensor stage reads the plant's sensors."""
    return [f"{indent}sample{i}(sm{s}, sp{s}, {physics_step})" for i, s in enumerate(shape.samplers)]


def loop_source(shape: StepShape, *, decorate: str = "", inline_step: bool = False) -> str:
    """The source of ``flight_loop``: every control step (``control_step``) on its record row (the
    next row of ``record`` when k is a multiple of ``every``, else ``scratch``), then the physics
    step(s), each held step with its own disturbance row, then the command they applied into the row;
    returns (control steps flown, 0 or the stopping code). Every :data:`STOP_EVERY` steps it looks at
    ``stop[0]``: set (by another thread), the flight ends with :data:`STOPPED`. After every physics
    step j the sampling sensor stages (``shape.samplers``) take their sample: a sensor faster than the
    control step reads the plant at the physics steps between two control steps, in the same loop.

    ``inline_step`` (the compiled loop): the step's statements written into the loop's body instead of
    a call of ``control_step``: the same statements on the same numbers, so the same bits, but numba no
    longer takes and drops a reference to each of the step's ~20 arrays at every call, and LLVM sees the
    whole step at once. Where every part is one of quadctl's kernels (none allocates an array), the
    compiled loop is also built without numba's reference counting (``_nrt=False``, which the kernels
    it calls inherit): every array it touches is an argument, or a view of one, that its caller holds
    for the whole flight, so the counts guard nothing, and each would cost an atomic operation (some
    60 a step, the physics kernel's included). Together the two were about half of the compiled
    step's own cost. A user's kernel may allocate, which numba compiles only with the
    counts: a combination with one keeps them (:func:`_is_quadctl_kernel`)."""
    pa = [f"pa{i}" for i in range(shape.plant_arrays)]
    step_args = _step_args(shape)
    lines = [
        *([decorate] if decorate else []),
        f"def flight_loop(n, substeps, every, physics_arg, stop, record, scratch, {', '.join(step_args[2:])}):",
        f"    pa = ({', '.join(pa)}{',' if len(pa) == 1 else ''})",
        "    rows, left = 0, 0  # rows of record taken; control steps until the next kept one",
        "    for k in range(n):",
        f"        if (k & {STOP_EVERY - 1}) == 0 and stop[0] != 0.0:",
        f"            return k, {STOPPED}",
        "        row = scratch",
        "        if left == 0:",
        "            row, rows, left = record[rows], rows + 1, every",
        "        left -= 1",
        *(
            _step_lines(shape, "        ", "return k, {}")
            if inline_step
            else [f"        code = control_step({', '.join(step_args)})", "        if code != 0:", "            return k, code"]
        ),
        *_physics_lines(shape, "        ", "return k, {}"),
        *(["        accumulate_metrics(k, row, refs, acc, tap)  # every step's share of the metrics, kept or not"] if shape.metrics else []),
        "    return n, 0",
    ]
    return "\n".join(lines) + "\n"


# --- binding the parts ------------------------------------------------------------------------------
@dataclass(frozen=True)
class StepParts:
    """The callables a step's source names: kernels (compiled parts) or Python functions."""

    shape: StepShape
    measure: Any
    actuate: Any
    disturb: Any
    applied: Any
    controller: Any
    signals: Any  # Python controllers only
    physics: Any = None  # the plant's physics kernel, or its step() as Python (then the loop runs as Python)
    sensors: tuple[Any, ...] = ()  # the parts of each slot (SLOTS, by its field)
    actuators: tuple[Any, ...] = ()
    events: tuple[Any, ...] = ()
    samplers: tuple[Any, ...] = ()  # the sample kernels (or methods) of shape.samplers' stages

    def namespace(self) -> dict[str, Any]:
        ns: dict[str, Any] = {name: getattr(self, name) for name in (*_PLANT_PARTS, "physics")}
        if self.controller is not None:  # None: the slot is the caller's, who writes the command (steps_source)
            ns["controller"] = self.controller
        if self.signals is not None:
            ns["signals"] = self.signals
        for slot in SLOTS:
            ns.update({f"{slot.name}{i}": f for i, f in enumerate(getattr(self, slot.field))})
        ns.update({f"sample{i}": f for i, f in enumerate(self.samplers)})
        ns.update(_SUPPORT)
        if self.shape.metrics:
            from quadctl.flight.tap import accumulate_metrics

            ns["accumulate_metrics"] = accumulate_metrics
        return ns


def python_loop(parts: StepParts, step: Any) -> Any:
    """The flight loop's source run as Python around ``step`` (the compiled step, or the Python one)."""
    ns = parts.namespace()
    ns["control_step"] = step
    exec(compile(loop_source(parts.shape), "<quadctl flight loop>", "exec"), ns)  # noqa: S102 - our own generated source
    return ns["flight_loop"]


def python_step(parts: StepParts) -> Any:
    """The step's source run as Python, its names bound to ``parts``."""
    ns = parts.namespace()
    exec(compile(step_source(parts.shape), "<quadctl control step>", "exec"), ns)  # noqa: S102 - our own generated source
    return ns["control_step"]


_COMPILED: dict[tuple[Any, ...], Any] = {}  # (control_step, flight_loop) of each combination
_STEPS: dict[tuple[Any, ...], Any] = {}  # flight_steps of each combination (a flight flown one command at a time)
_COMPILING = threading.RLock()  # one thread builds a combination's step (its module file, numba's compile)


def compiled_step(parts: StepParts) -> tuple[Any, Any | None, bool]:
    """(control_step, flight_loop, new) compiled with numba for this combination of kernels (once per
    process; from the disk cache when every kernel is importable by name). flight_loop is None when
    the plant has no physics kernel: then the loop runs as Python around the compiled step. ``new``:
    numba will compile them now (nothing on disk yet), not just load them."""
    key = _cache_key(parts, with_controller=True)
    built = _COMPILED.get(key)
    if built is not None:
        return (*built, False)
    with _COMPILING:
        built = _COMPILED.get(key)  # another thread may have built it while this one waited
        if built is not None:
            return (*built, False)
        step, loop, new = _build_compiled(parts)
        _COMPILED[key] = (step, loop)
    return step, loop, new


def _build_compiled(parts: StepParts) -> tuple[Any, Any | None, bool]:
    from numba import njit

    with_loop = parts.physics is not None
    bindings, imports = _bindings(parts)
    counted = not all(_is_quadctl_kernel(fn) for fn in bindings.values())
    if imports is not None:
        cached = _cached_module(parts.shape, bindings, imports, with_loop, counted)
        if cached is not None:
            module, new = cached
            return module.control_step, getattr(module, "flight_loop", None), new
    source = step_source(parts.shape) + ("\n\n" + loop_source(parts.shape) if with_loop else "")
    ns = dict(bindings)
    exec(compile(source, "<quadctl compiled control step>", "exec"), ns)  # noqa: S102
    step = njit(ns["control_step"])  # not cacheable: some kernel has no import path
    if not with_loop:
        return step, None, True
    ns["control_step"] = step
    ns2 = dict(ns)
    exec(compile(loop_source(parts.shape, inline_step=True), "<quadctl compiled flight loop>", "exec"), ns2)  # noqa: S102
    return step, njit(ns2["flight_loop"], nogil=True, **({} if counted else _UNCOUNTED)), True


#: numba's flag for a function compiled without reference counting (:func:`loop_source`).
_UNCOUNTED = {"_nrt": False}


def _is_quadctl_kernel(fn: Any) -> bool:
    """``fn`` is one of quadctl's own kernels, none of which allocates an array: the flight loop can
    then run without numba's reference counting (:func:`loop_source`). A user's kernel may allocate,
    which numba cannot compile without the counts, so a combination with one flies the counted loop."""
    module = getattr(getattr(fn, "py_func", fn), "__module__", None) or ""
    return _UNCOUNTED_KNOWN and (module == "quadctl" or module.startswith("quadctl."))


def _numba_knows_uncounted() -> bool:
    """numba's CPU target takes the ``_nrt`` option (an internal one, there since long before 0.60;
    should a numba drop it, flights keep the counted loop instead of failing)."""
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:
        return False
    return hasattr(CPUTargetOptions, "_nrt")


_UNCOUNTED_KNOWN = _numba_knows_uncounted()
#: ``njit`` options of a loop over quadctl's kernels only: without reference counting where numba can
#: (quadctl.bench's replays, which must run as the flight loop does to split its time).
UNCOUNTED_OPTIONS: dict[str, bool] = dict(_UNCOUNTED) if _UNCOUNTED_KNOWN else {}


def _import_path(fn: Any) -> tuple[str, str] | None:
    """(module, qualified name) under which ``fn`` can be imported again, or None."""
    module, qualname = getattr(fn, "__module__", None), getattr(getattr(fn, "py_func", fn), "__qualname__", None)
    if not module or not qualname or "<" in qualname or module == "__main__":
        return None
    obj: Any = sys.modules.get(module)
    for part in qualname.split("."):
        obj = getattr(obj, part, None)
    return (module, qualname) if obj is fn else None


def _cached_module(shape: StepShape, bindings: dict[str, Any], imports: dict[str, tuple[str, str]], with_loop: bool, counted: bool = True) -> Any:
    """A module file in the user-wide cache folder holding the step (and the loop) with
    ``@njit(cache=True)``: see :func:`_cached_source`."""
    source = step_source(shape, decorate="@njit(cache=True)")
    if with_loop:
        # nogil: threads fly at once (montecarlo); _nrt=False: without numba's reference counting (loop_source)
        decorate = "@njit(cache=True, nogil=True)" if counted else "@njit(cache=True, nogil=True, _nrt=False)"
        source += "\n\n" + loop_source(shape, decorate=decorate, inline_step=True)
    return _cached_source(source, bindings, imports)


def _cached_source(body: str, bindings: dict[str, Any], imports: dict[str, tuple[str, str]]) -> Any:
    """A module file in the user-wide cache folder holding ``body`` (functions decorated with
    ``@njit(cache=True...)``) after the imports of the kernels it binds: numba caches its machine code
    beside it. The file's name hashes its source and the :func:`~quadctl.njit.content_key` of every
    kernel it binds, so an edited kernel, or an edited module one of them reaches, gets a new step
    (numba alone would not notice), and nothing else does. (module, new) or None without a cache."""
    from quadctl.njit import cache_root, content_key

    header = []
    for i, (name, (module, qualname)) in enumerate(sorted(imports.items())):  # type: ignore[misc]
        header += [f"import {module} as _m{i}", f"{name} = _m{i}.{qualname}"]
    source = "from numba import njit\n" + "\n".join(header) + "\n\n\n" + body
    digest = hashlib.sha256(source.encode())
    for name in sorted(bindings):
        digest.update(f"{name}\0{content_key(bindings[name])}\n".encode())
    root = cache_root()
    if root is None:
        return None
    folder = root / "steps"
    path = folder / f"step_{digest.hexdigest()[:24]}.py"
    new = not path.is_file()
    if new:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            folder.mkdir(exist_ok=True)
            tmp.write_text(source, encoding="utf-8")
            os.replace(tmp, path)
        except OSError:
            return None
    spec = importlib.util.spec_from_file_location(f"quadctl_step_{path.stem}", path)
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cache finds the module of a cached function by name
    spec.loader.exec_module(module)
    return module, new


__all__ = [
    "StepShape",
    "Slot",
    "Port",
    "SLOTS",
    "added_ports",
    "StepParts",
    "step_source",
    "loop_source",
    "steps_source",
    "python_step",
    "python_loop",
    "python_steps",
    "compiled_step",
    "compiled_steps",
    "ENDED",
    "PHYSICS_FAILED",
    "STOPPED",
]
