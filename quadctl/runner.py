"""Fly a controller through a scenario on a plant: the loop, a few plain calls per step."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import time as wallclock
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

import quadctl
from quadctl.controllers import Controller, make_controller, vehicle_gains
from quadctl.controllers.laws import flown_law
from quadctl.bounds import MAX_FLIGHT_BYTES
from quadctl.errors import ConfigError, require
from quadctl.flight.jit import start_numba
from quadctl.spec import DivergenceLimits, FlightSpec, FlightTiming, check_flight_memory, flight_timing, least_flight_bytes
from quadctl.flight.loop import Explanation, explain_parts, run_pipeline
from quadctl.flight.record import APPLIED_AT, COMMAND_AT, MEASURED_AT, STATE_AT, TILT, flight_bytes
from quadctl.gains import gains_dict
from quadctl.model import build_model, model_path, perturbed_params
from quadctl.params import PAPER_VEHICLE, VehicleParams
from quadctl.plant import make_plant
from quadctl.result import FlightResult
from quadctl.scenarios import Scenario
from quadctl.scenarios.scenario import flight_tables, tables_kept
from quadctl import vehicle_scenarios as _vehicle_scenarios  # noqa: F401  (registers crazyflie-1, crazyflie-2, ...)
from quadctl.stages.base import KINDS, FlightContext
from quadctl.stages.sensors import SensorNoise
from quadctl.state import Reference

_NOMINAL: dict[tuple[str, str, int], VehicleParams] = {}
_LAST_CHECK = TILT  # the divergence checks' codes are 1..TILT (quadctl.flight.record.divergence_code)


def nominal_params(vehicle: str = PAPER_VEHICLE) -> VehicleParams:
    """The nominal numbers of ``vehicle``'s MJCF (quadctl.vehicles), the controllers' model of the plant
    (read once per version of the file: VehicleParams is immutable)."""
    path = model_path("body", vehicle=vehicle)
    key = (vehicle, str(path), path.stat().st_mtime_ns)
    if key not in _NOMINAL:
        _NOMINAL[key] = build_model("body", vehicle=vehicle)[1]
    return _NOMINAL[key]


def kept_signals(spec: Sequence[Any], names: Sequence[str] | None) -> np.ndarray:
    """The indices into ``spec`` (a controller's signals) of ``names``, in the controller's order; all if None."""
    if names is None:
        return np.arange(len(spec), dtype=np.int64)
    if isinstance(names, str):
        raise ConfigError(f"record_signals must be a sequence of signal names, got the string {names!r}")
    known = [s.name for s in spec]
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ConfigError(f"record_signals: unknown signal {unknown[0]!r}; this controller's signals: {', '.join(known) or '(none)'}")
    return np.array([i for i, name in enumerate(known) if name in set(names)], dtype=np.int64)


def vehicle_for_flight(nominal: VehicleParams, *, inertia_variation: float, mass_variation: float, seed: int) -> VehicleParams:
    """The flown vehicle: nominal, or a random draw seeded by ``seed`` (see docs/paper-notes.md)."""
    if inertia_variation == 0.0 and mass_variation == 0.0:
        return nominal
    rng = np.random.default_rng(seed)
    return perturbed_params(nominal, rng, inertia_variation=inertia_variation, mass_variation=mass_variation)


def fly(controller: str | Controller | FlightSpec = "ndob-afntsm", scenario: str | Scenario = "1", **options: Any) -> FlightResult:
    """Fly once and return the :class:`FlightResult` (status "diverged" keeps the partial flight).

    ``fly(spec)`` flies a :class:`~quadctl.spec.FlightSpec`; ``fly(controller, scenario, **options)``
    builds the spec from the same names (``fly("pid", "2", duration=5.0)`` is
    ``fly(FlightSpec(controller="pid", scenario="2", duration=5.0))``, number for number). Every field is
    described on :class:`~quadctl.spec.FlightSpec` and checked when the spec is built, before any work.

    The loop runs compiled where every part declares a kernel, else in Python (``info["loop"]`` says
    which and why); ``python_loop`` asks for the Python loop anyway (the same numbers, for checking).
    The flight's memory (:func:`quadctl.flight.record.flight_bytes`, in ``info["memory_bytes"]``) is
    known before it starts; above :data:`MAX_FLIGHT_BYTES` it is refused. ``info["spec"]`` is the
    spec as plain data: ``fly(FlightSpec.from_dict(result.info["spec"]))`` flies the flight again.
    """
    if isinstance(controller, FlightSpec):
        if options or scenario != "1":
            raise ConfigError("fly(spec) takes the spec alone: change a field with spec.replace(...)")
        spec = controller
    else:
        spec = FlightSpec(controller=controller, scenario=scenario, **options)
    return Flight(spec).run()


class Flight:
    """One flight built from its :class:`~quadctl.spec.FlightSpec`: controller, plant and stages made and
    prepared, the tables laid out. :meth:`explain` says which parts run compiled; :meth:`run` flies it."""

    def __init__(self, spec: FlightSpec) -> None:
        timing = spec.timing
        scen, physics_dt, control_dt, substeps = timing.scenario, timing.physics_dt, timing.control_dt, timing.substeps
        controller, plant, vehicle, start, seed = spec.controller, spec.plant, spec.vehicle, spec.start, spec.seed
        gains, set_gains = spec.gains, spec.set_gains
        disturbance_scale, disturbance_time_shift, start_offset = spec.disturbance_scale, spec.disturbance_time_shift, spec.start_offset
        inertia_variation, mass_variation, record_every = spec.inertia_variation, spec.mass_variation, spec.record_every
        pipeline, draws, sensed_with = spec.drawn_pipeline  # drawn parameters from this flight's seed; ports checked by the spec
        start_numba()
        vehicle_name = vehicle
        nominal = nominal_params(vehicle_name)
        if isinstance(controller, Controller):
            ctrl, flown_gains = controller, getattr(controller, "gains", None)
        else:
            flown_gains = vehicle_gains(controller, vehicle_name, gains, set_gains)
            ctrl = make_controller(controller, params=nominal, dt=control_dt, gains=flown_gains)
        kept = kept_signals(ctrl.signal_spec, spec.record_signals)
        n = math.ceil(scen.duration / control_dt - 1e-9)  # samples on [0, T); 0.009 s does not divide 40 or 70 s
        sensed = any(stage.kind == "sensor" for stage in pipeline)
        world = any(stage.kind == "environment" for stage in pipeline)
        need = flight_bytes(n, substeps, every=record_every, sensors=sensed, signals=len(kept), disturbance_columns=12 if world else 6,
                            tables=not tables_kept(scen, n, control_dt, substeps, physics_dt, disturbance_time_shift),
                            own_disturbances=world or disturbance_scale != 1.0)  # fmt: skip
        check_flight_memory(n, need)
        vehicle = vehicle_for_flight(nominal, inertia_variation=inertia_variation, mass_variation=mass_variation, seed=seed)
        sim = make_plant(plant, params=vehicle, timestep=physics_dt)
        ctrl.reset()

        tables = flight_tables(scen, n, control_dt, substeps, physics_dt, disturbance_time_shift)  # shared, read-only
        t_ctrl, ref_array, t_phys, dist = tables.t_control, tables.reference, tables.t_physics, tables.disturbances
        if disturbance_scale != 1.0:  # bounded by the spec (check_disturbance_scale): the product is finite
            dist = dist * disturbance_scale

        r0 = Reference(*ref_array[0].tolist())
        pose = (0.0,) * 6 if start == "origin" else (r0.x, r0.y, r0.z, 0.0, 0.0, r0.psi)
        pose = tuple(a + b for a, b in zip(pose, start_offset))
        sim.reset(position=pose[:3], euler=pose[3:])
        self._pose = self.start_pose = pose  # (x, y, z, phi, theta, psi) the flight starts from
        self.spec, self.scenario, self.timing, self.nominal, self.vehicle = spec, scen, timing, nominal, vehicle
        self.controller, self.flown_gains, self.kept, self.plant, self.steps, self._pipeline = ctrl, flown_gains, kept, sim, n, pipeline
        dist = self._prepare_stages(dist, t_phys)
        del t_phys  # the physics times served the disturbances: not kept while the record is
        self.draws, self.sensor_parameters = draws, sensed_with
        self.t_control, self.references, self.disturbances, self.memory_bytes = t_ctrl, ref_array, dist, need
        self._flown = False
        self._stepping: Any = None  # the PipelineStepper of a flight flown one command at a time (begin)
        self._k, self._failure = 0, None

    def _prepare_stages(self, dist: np.ndarray | None = None, t_phys: np.ndarray | None = None) -> np.ndarray | None:
        """Prepare every stage, in the pipeline's order and from the flight's seed (at construction, and
        afresh for each :meth:`begin`). With the physics times ``t_phys`` (construction), the world's
        accelerations join the disturbance rows ``dist`` before the flight, and the rows are returned;
        a new start keeps them, since they depend on nothing a start changes."""
        timing, prepared = self.timing, {kind: [] for kind in KINDS}
        for stage in self._pipeline:
            group = prepared[stage.kind]
            context = FlightContext(self.steps, timing.control_dt, timing.physics_dt, self.spec.seed, self.vehicle, self.nominal, self.plant, len(group))
            with declared_at(stage):  # a stage of a scenario file: its errors name the file and line it was declared at
                if stage.kind == "environment" and t_phys is not None:
                    dist = add_disturbance(dist, stage_disturbance(stage, context, t_phys), t_phys)
                acts_in_step = stage.kind != "environment" or stage.in_step  # the others act through the disturbance rows only
                group.append((stage, *(stage.prepare(context) if acts_in_step else (None, None))))
        self.prepared, self.sensors, self.actuators = prepared, prepared["sensor"], prepared["actuator"]
        self.events = [entry for entry in prepared["environment"] if entry[0].in_step]  # they act in every step too
        return dist

    def explain(self) -> Explanation:
        """Which part of the flight runs compiled and which in Python, and why; the loop's source."""
        return explain_parts(plant=self.plant, controller=self.controller, sensors=self.sensors, actuators=self.actuators, events=self.events,
                             python=self.spec.python_loop)  # fmt: skip

    def run(self) -> FlightResult:
        """Fly to the end (once) and return the :class:`FlightResult`."""
        if self._flown or self._stepping is not None:
            raise ConfigError("a Flight runs once: build another from its spec (Flight(flight.spec))")
        self._flown = True
        spec, scen, timing, ctrl = self.spec, self.scenario, self.timing, self.controller
        sensors, kept, n = self.sensors, self.kept, self.steps
        control_dt, record_every, limits = timing.control_dt, spec.record_every, spec.limits
        tap = None
        if record_every > 1:  # the record keeps fewer steps than the metrics are of: the loop accumulates them from every step
            from quadctl.flight.tap import metrics_tap

            tap = metrics_tap(tuple(ctrl.signal_spec[i] for i in kept), MEASURED_AT + (12 if sensors else 0), control_dt, scen.steady_windows())
        began, cpu_began = wallclock.perf_counter(), wallclock.process_time()
        out = run_pipeline(plant=self.plant, controller=ctrl, sensors=sensors, actuators=self.actuators, events=self.events, refs=self.references,
                           dist=self.disturbances, steps=n, substeps=timing.substeps, control_dt=control_dt, max_position_error=limits.max_position_error,
                           max_tilt=limits.max_tilt, python=spec.python_loop, every=record_every, kept_signals=kept, metrics_tap=tap)  # fmt: skip
        wall = wallclock.perf_counter() - began - out.compile_s  # the loop and its result buffers, without compiling
        loop = {"compiled": out.compiled, "whole_flight": out.whole_flight, "python_parts": out.python_parts}
        extra = {} if tap is None else {"accumulated_metrics": _accumulated(out.metrics_acc, tap)}
        if len(kept) < len(ctrl.signal_spec):
            kept_set = set(kept.tolist())
            extra["signals_not_kept"] = [[s.name, s.role] for i, s in enumerate(ctrl.signal_spec) if i not in kept_set]
        return self._result(out.record[: out.rows], out.samples, out.failure, every=record_every, controller=ctrl.name or type(ctrl).__name__,
                            gains=self.flown_gains, signal_spec=tuple(ctrl.signal_spec[i] for i in kept), loop=loop, wall=wall, compile_s=out.compile_s,
                            cpu=wallclock.process_time() - cpu_began, extra=extra)  # fmt: skip

    # --- one command at a time ----------------------------------------------------------------------
    def begin(self) -> np.ndarray:
        """Start the flight flown one command at a time, or start it again: the plant back at its start
        pose and the stages prepared afresh (the same draws from the same seed), as at construction.
        Returns the measurement of control step 0, what the controller's slot reads (the sensed state,
        or the true state without sensor stages; a view, valid until the next step).

        The steps are the flight loop's own statements, split at the controller's slot
        (:func:`quadctl.flight.step.steps_source`), so the commands a controller would give fly the
        numbers :meth:`run` flies with it. The spec's controller is not flown: the caller's commands are."""
        from quadctl.flight.loop import PipelineStepper, bind_pipeline

        if self._flown:
            raise ConfigError("this Flight has run to the end: build another from its spec (Flight(flight.spec)) to fly it one command at a time")
        # The plant and the stages as construction left them, in its order (a stage may set up the plant),
        # whatever was done to them since (a viewer resetting the plant's data, an earlier start's steps).
        self.plant.reset(position=self._pose[:3], euler=self._pose[3:])
        self._prepare_stages()
        limits, timing = self.spec.limits, self.timing
        bound = bind_pipeline(plant=self.plant, controller=None, sensors=self.sensors, actuators=self.actuators, events=self.events, refs=self.references,
                              dist=self.disturbances, steps=self.steps, substeps=timing.substeps, control_dt=timing.control_dt,
                              max_position_error=limits.max_position_error, max_tilt=limits.max_tilt, python=self.spec.python_loop)  # fmt: skip
        self._stepping = PipelineStepper(bound, timing.substeps, self.steps)
        self._k, self._failure, self._error, self._step_began = 0, None, None, wallclock.perf_counter()
        self._end(self._stepping.start())
        return self._measured(0)

    def step(self, command: Any) -> np.ndarray | None:
        """Fly control step k with ``command`` (U1..U4) in the controller's slot: the actuator stages,
        the clamp to the vehicle's limits (eq. (76)), the plant and the step's physics steps, then the
        observation of step k + 1. Returns its measurement (a view, valid until the next step), or None
        when the flight has ended there: at the scenario's end, or a failure (:attr:`failure`)."""
        stepper = self._stepping
        k = self._k
        if stepper is None or k >= self.steps or self._failure is not None:
            raise ConfigError("step() needs a flight under way: call begin() first (and again after the flight has ended)")
        u = np.asarray(command, dtype=np.float64)
        if u.shape != (4,):
            raise ConfigError(f"a command is 4 values (U1, U2, U3, U4), got shape {u.shape}")
        code = self._advance(u)
        return None if code else self._measured(self._k)

    def _advance(self, u: np.ndarray) -> int:
        """Fly the step under way with ``u`` (4 float64): 0, ENDED after the last step, or the failing code."""
        code = self._stepping.advance(u)
        if code <= _LAST_CHECK:  # step k flown (0, ENDED, or the next step's check failed)
            self._k += 1
        if code > 0:
            self._end(code)
        return code

    @property
    def step_index(self) -> int:
        """k: the control step the next command flies (control steps flown so far)."""
        return self._k

    @property
    def done(self) -> bool:
        """The flight flown one command at a time has ended: at the scenario's end or by a failure."""
        return self._stepping is not None and (self._failure is not None or self._k >= self.steps)

    @property
    def failure(self) -> dict[str, Any] | None:
        """Why the flight flown one command at a time ended early (a :class:`FlightResult`'s failure), or None."""
        return self._failure

    def result(self, controller: str = "policy", gains: Any = None) -> FlightResult:
        """The :class:`FlightResult` of the control steps flown one command at a time so far, named
        ``controller`` (what gave the commands), with the ``gains`` it flew if any (they name its law);
        a failure keeps the steps before it, as a flight's does."""
        stepper = self._stepping
        if stepper is None:
            raise ConfigError("result() is of a flight flown one command at a time: call begin() and step() first (run() returns its own result)")
        m = self._k
        loop = {"compiled": stepper.compiled, "whole_flight": False, "python_parts": stepper.why, "stepped": True}
        return self._result(stepper.bound.record[:m], m, self._failure, every=1, controller=controller, gains=gains, signal_spec=(), loop=loop,
                            wall=wallclock.perf_counter() - self._step_began, compile_s=0.0, cpu=0.0, extra={})  # fmt: skip

    def _measured(self, k: int) -> np.ndarray:
        row = self._stepping.bound.record[k]
        at = MEASURED_AT if self.sensors else STATE_AT
        return row[at : at + 12]

    def _end(self, code: int) -> bool:
        """Record the failure of a stepping half's nonzero ``code``; True if it failed."""
        if not code:
            return False
        from quadctl.flight.loop import failure_at
        from quadctl.flight.record import failure_dict

        limits = self.spec.limits
        error = failure_at(code, self._k, self._stepping.bound, self.plant, self.timing.control_dt, limits.max_position_error, limits.max_tilt)
        self._failure, self._error = failure_dict(error), error
        return True

    def _result(self, record: np.ndarray, m: int, failure: dict[str, Any] | None, *, every: int, controller: str, gains: Any, signal_spec: tuple,
                loop: dict[str, Any], wall: float, compile_s: float, cpu: float, extra: dict[str, Any]) -> FlightResult:  # fmt: skip
        """The :class:`FlightResult` of ``m`` control steps flown into ``record`` (kept rows)."""
        spec, scen, timing, sensors, prepared = self.spec, self.scenario, self.timing, self.sensors, self.prepared
        substeps = timing.substeps
        ref_array, dist, t_ctrl, signal_count = self.references, self.disturbances, self.t_control, len(signal_spec)
        signals_at = MEASURED_AT + (12 if sensors else 0)
        estimation: dict[str, Any] = {}  # an estimator stage's own account of the flight (quadctl.estimation)
        for st, mem, par in sensors:
            if callable(getattr(st, "report", None)):
                estimation.update({"estimator": st.describe(), **st.report(mem, par, m, record[:, STATE_AT : STATE_AT + 12], every)})
        sensor_noise, faults, vehicle, nominal = spec.sensor_noise, spec.faults, self.vehicle, self.nominal
        # The result's arrays are views of the record and of the flight's inputs: one copy of each number.
        return FlightResult(
            controller=controller,
            scenario=scen.name,
            plant=spec.plant,
            dt=timing.control_dt * every,
            time=t_ctrl[:m:every],
            references=ref_array[:m:every],
            disturbances=dist[: m * substeps : substeps * every, :6],
            states=record[:, STATE_AT : STATE_AT + 12],
            commands=record[:, COMMAND_AT : COMMAND_AT + 4],
            applied=record[:, APPLIED_AT : APPLIED_AT + 4],
            signals=record[:, signals_at : signals_at + signal_count],
            measured=record[:, MEASURED_AT : MEASURED_AT + 12] if sensors else None,
            signal_spec=signal_spec,
            status="ok" if failure is None else "diverged",
            failure=failure,
            info={
                "seed": spec.seed,
                "start": spec.start,
                "inertia_variation": spec.inertia_variation,
                "mass_variation": spec.mass_variation,
                "disturbance_scale": spec.disturbance_scale,
                "disturbance_time_shift": spec.disturbance_time_shift,
                "start_offset": list(spec.start_offset),
                "sensor_noise": {k: getattr(sensor_noise, k) for k in ("position", "attitude", "velocity", "rate")},
                "faults": [f.describe() for f in faults],
                "stages": {kind: [st.describe() for st, _, _ in group] for kind, group in prepared.items()},
                **({"draws": dict(self.draws)} if self.draws else {}),
                **({"sensors": dict(self.sensor_parameters)} if self.sensor_parameters else {}),
                **({"estimation": estimation} if estimation else {}),
                "gains": gains_dict(gains),
                "law": flown_law(controller, gains),
                "loop": loop,
                "physics_dt": timing.physics_dt,
                "control_dt": timing.control_dt,
                "record_every": every,
                **extra,
                "memory_bytes": self.memory_bytes,
                "vehicle": _plain(dataclasses.asdict(vehicle)),
                "nominal": _plain(dataclasses.asdict(nominal)),
                "steady_windows": [list(w) for w in scen.steady_windows()],
                "duration": scen.duration,
                "wall_s": wall,
                "compile_s": compile_s,
                "cpu_s": cpu,
                "spec": _spec_record(spec),
                "versions": {"quadctl": quadctl.__version__, "mujoco": mujoco.__version__, "numpy": np.__version__},
            },
        )


@contextlib.contextmanager
def declared_at(stage: Any):
    """A ConfigError of ``stage``'s preparation (a sensor period that is no multiple of this flight's
    control step) prefixed with the ``file:line`` of the scenario file that declared it, if one did."""
    try:
        yield
    except ConfigError as exc:
        where = getattr(stage, "declared_at", None)
        if where is None or str(exc).startswith(f"{where}:"):
            raise
        raise ConfigError(f"{where}: {exc}") from None


def _accumulated(acc: np.ndarray, tap: np.ndarray) -> dict[str, Any]:
    """The metrics the loop accumulated from every control step (quadctl.flight.tap), as the result's info holds them."""
    from quadctl.flight.tap import metrics_from_accumulator

    return metrics_from_accumulator(acc, tap).to_dict()


def stage_disturbance(stage: Any, context: FlightContext, t: np.ndarray) -> np.ndarray:
    """An environment stage's accelerations on the physics times ``t``, checked finite before the
    flight (a push of 1e308 N m about an axis of 0.02 kg m^2 is inf), computed without numpy's
    overflow warnings: the answer is the message."""
    with np.errstate(all="ignore"):
        more = np.asarray(stage.disturbance(context, t))
    if more.dtype.kind == "f" and not np.isfinite(more).all():
        bad = np.argwhere(~np.isfinite(more))[0]
        require(False, f"{stage.describe()}'s disturbance at t = {t[bad[0]]:.3f} s", "finite (its accelerations: force / mass, torque / inertia)",
                float(more[tuple(bad)]))  # fmt: skip
    return more


def add_disturbance(dist: np.ndarray, more: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``dist`` + ``more``: rows of 6 (accelerations) or 12 (and a world force at a body point, 6:12);
    two point forces at one time cannot be summed into one and are refused."""
    more = np.asarray(more)
    if more.ndim != 2 or more.shape[0] != dist.shape[0] or more.shape[1] not in (6, 12):
        raise ConfigError(f"an environment stage's disturbance must be an array of shape ({dist.shape[0]}, 6) or ({dist.shape[0]}, 12) "
                          f"(one row per physics step), got shape {more.shape}")  # fmt: skip
    if more.shape[1] > dist.shape[1]:
        dist = np.hstack([dist, np.zeros((dist.shape[0], more.shape[1] - dist.shape[1]))])
    if more.shape[1] > 6:
        both = np.any(dist[:, 6:9] != 0.0, axis=1) & np.any(more[:, 6:9] != 0.0, axis=1)
        if both.any():
            raise ConfigError(f"two pushes at a point overlap at t = {t[np.argmax(both)]:.3f} s: give them at different times")
    out = dist.copy()
    out[:, : more.shape[1]] += more
    return out


def _spec_record(spec: FlightSpec) -> dict[str, Any] | None:
    """The spec as plain data for ``info["spec"]``; None where it flies an object that has no name to
    be written by (a controller instance, an unregistered stage or scenario object)."""
    try:
        return _plain(spec.to_dict())
    except ConfigError:
        return None


def _plain(obj: Any) -> Any:
    """``obj`` as FlightResult.save writes it (JSON: tuples become lists), so a loaded result's info
    compares equal to the flown one's."""
    return json.loads(json.dumps(obj))


__all__ = [
    "MAX_FLIGHT_BYTES",
    "FlightSpec",
    "FlightTiming",
    "flight_timing",
    "least_flight_bytes",
    "fly",
    "Flight",
    "DivergenceLimits",
    "SensorNoise",
    "nominal_params",
    "vehicle_for_flight",
    "ConfigError",
]
