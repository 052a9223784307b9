"""One flight, described once: :class:`FlightSpec`.

A ``FlightSpec`` is a frozen, typed description of one flight: the controller (a registered name with
its gains and overrides, or an instance), the scenario, vehicle, plant, start and start offset, the
timing (physics step, control step, duration), the seed and variations, every stage (sensor,
actuator, environment, fault), the record options and the divergence limits. Its keyword fields are
named as :func:`quadctl.fly`'s parameters, so ``FlightSpec(controller="pid", scenario="2",
duration=5.0)`` reads as ``fly("pid", "2", duration=5.0)`` does.

It is validated once, in its constructor, against :mod:`quadctl.bounds`: a bad value is one
:class:`~quadctl.errors.ConfigError` line naming the parameter, the bound and the value. Every
consumer (``quadctl.fly``, ``quadctl.env.load``, the Gymnasium environment, every command through
:mod:`quadctl.commands.options`) takes a spec, so no consumer checks a bound of its own.

A spec round-trips through a plain dict (:meth:`FlightSpec.to_dict`, :meth:`FlightSpec.from_dict`)
and TOML (:meth:`FlightSpec.to_toml`, :meth:`FlightSpec.from_toml`); ``quadctl.fly`` stores the dict
in ``result.info["spec"]``, so any saved flight can be flown again from its file.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from quadctl.scenarios import Scenario
    from quadctl.stages.base import Stage
    from quadctl.stages.sensors import SensorNoise

from quadctl.bounds import MAX_FLIGHT_BYTES, check_control_dt, check_disturbance_scale, check_duration, check_flight_draws, check_physics_dt, check_seed
from quadctl.errors import ConfigError, UnknownNameError, require
from quadctl.paper_values import PAPER_TIMESTEP

# Nothing heavy at import: every command's parser reads the fields' metadata (quadctl.commands.options)
# before numba and MuJoCo start (quadctl.flight.jit; MUJOCO_GL for flights that render nothing), so the
# stages, scenarios and the record's layout are imported where a spec is checked or written.

STARTS = ("origin", "reference")


def least_flight_bytes(duration: float, control_dt: float, substeps: int, record_every: int = 1) -> tuple[int, int]:
    """(control steps, the fewest bytes the flight can hold): :func:`quadctl.flight.record.flight_bytes`
    with no signal and no sensor, so a bound checked on it before the controller exists never refuses a
    flight that fits; :func:`fly` checks the exact figure once it knows the controller's signals."""
    from quadctl.flight.record import flight_bytes

    steps = math.ceil(duration / control_dt - 1e-9)
    return steps, flight_bytes(steps, substeps, every=record_every, signals=0)


def check_flight_memory(steps: int, need: int) -> None:
    """The one message of the :data:`MAX_FLIGHT_BYTES` bound, early (the least) or exact."""
    per_step = max(need // max(steps, 1), 1)
    require(need <= MAX_FLIGHT_BYTES, "flight memory (duration / control_dt steps x signals, + physics steps x disturbances)",
            f"<= {MAX_FLIGHT_BYTES / 2**30:g} GiB, i.e. at most about {MAX_FLIGHT_BYTES // per_step:,} control steps here (record_every and record_signals keep fewer)",
            f"{steps:,} steps of {per_step:,} B = {need / 2**30:.2f} GiB")  # fmt: skip


@dataclasses.dataclass(frozen=True)
class FlightTiming:
    """A flight's scenario (at the flown duration) and steps, every bound checked (:func:`flight_timing`)."""

    scenario: Scenario
    physics_dt: float
    control_dt: float
    substeps: int  # physics steps per control step
    steps: int  # control steps
    bytes: int  # the least memory the flight will hold (fly() checks the exact figure, flight_bytes)


def flight_timing(scenario: str | Scenario, *, physics_dt: float = PAPER_TIMESTEP, control_dt: float | None = None,
                  duration: float | None = None, record_every: int = 1) -> FlightTiming:  # fmt: skip
    """The checks of a flight's timing, in the one order fly() and the CLI's output checks share: the
    physics step, the control step (a whole multiple), the scenario and ``duration``, and the memory
    bound :data:`MAX_FLIGHT_BYTES` (steps x signals + physics steps x disturbances)."""
    from quadctl.scenarios import get_scenario

    physics_dt = check_physics_dt(physics_dt)
    control_dt = physics_dt if control_dt is None else control_dt
    substeps = check_control_dt(control_dt, physics_dt)
    scen = get_scenario(scenario)
    if duration is not None:
        scen = dataclasses.replace(scen, duration=check_duration(duration, above=scen.transient, above_name="the scenario's transient"))
    require(
        isinstance(record_every, numbers.Integral) and not isinstance(record_every, bool) and record_every >= 1,
        "record_every",
        "a whole number >= 1",
        record_every,
    )
    steps, need = least_flight_bytes(scen.duration, float(control_dt), substeps, int(record_every))
    check_flight_memory(steps, need)
    return FlightTiming(scen, physics_dt, float(control_dt), substeps, steps, need)


@dataclasses.dataclass(frozen=True)
class DivergenceLimits:
    """A flight beyond these is stopped and reported as diverged (the samples so far are kept)."""

    max_position_error: float = 50.0  # m, |x - x_d| + |y - y_d| + |z - z_d|
    max_tilt: float = 1.5  # rad (86 deg), |phi| or |theta|: beyond it eq. (2) and eq. (8) break down

    def __post_init__(self) -> None:
        for name in ("max_position_error", "max_tilt"):
            value = getattr(self, name)
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value) and value > 0.0
            require(ok, f"limits.{name}", "> 0 and finite", value)


def _cli(flag: str, help: str, **extra: Any) -> dict[str, Any]:
    """Field metadata: how the field appears on every command line (quadctl.commands.options)."""
    return {"cli": {"flag": flag, "help": help, **extra}}


def _real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclasses.dataclass(frozen=True)
class FlightSpec:
    """One flight. Every field is checked when the spec is built; see the module docstring."""

    controller: Any = dataclasses.field(default="ndob-afntsm", metadata=_cli("--controller", "a registered controller (quadctl list; default ndob-afntsm)"))
    scenario: Any = dataclasses.field(
        default="1", metadata=_cli("--scenario", "1, 2, a registered name, or a scenario .toml file (default: the vehicle's own paper scenario)")
    )
    plant: str = dataclasses.field(
        default="mujoco", metadata=_cli("--plant", "a registered plant: mujoco (default), rotors, analytic (eq. (6)), newton-euler, or a user's")
    )
    vehicle: str = dataclasses.field(default="paper", metadata=_cli("--vehicle", "a registered vehicle: paper (default, the 1.5 kg frame) or crazyflie"))
    start: str = dataclasses.field(
        default="origin", metadata=_cli("--start", "origin (default: at rest at 0) or reference (at rest on the first reference point)")
    )
    inertia_variation: float = dataclasses.field(
        default=0.3, metadata=_cli("--inertia-variation", "per-axis uniform inertia variation in [0, 1) (default 0.3, the paper's 30%%)", type=float)
    )
    mass_variation: float = dataclasses.field(default=0.0, metadata=_cli("--mass-variation", "uniform mass variation in [0, 1) (default 0)", type=float))
    seed: int = dataclasses.field(
        default=0, metadata=_cli("--seed", "seed of the vehicle draw and every seeded stage, in [0, 2**63 - 1] (default 0)", type=int)
    )
    physics_dt: float = dataclasses.field(
        default=PAPER_TIMESTEP, metadata=_cli("--physics-dt", "physics step, s, in [1e-06, 0.1] (default 0.009, the paper's)", type=float)
    )
    control_dt: float | None = dataclasses.field(
        default=None, metadata=_cli("--control-dt", "controller period, s, a whole multiple of --physics-dt (default: equal)", type=float)
    )
    duration: float | None = dataclasses.field(
        default=None, metadata=_cli("--duration", "fly this long instead of the scenario's duration, s", type=float, metavar="S")
    )
    gains: Any = None
    set_gains: Mapping[str, Any] | None = None
    disturbance_scale: float = dataclasses.field(
        default=1.0, metadata=_cli("--disturbance-scale", "multiply every disturbance by this (>= 0; default 1)", type=float)
    )
    disturbance_time_shift: float = 0.0
    start_offset: tuple[float, ...] = (0.0,) * 6
    sensor_noise: SensorNoise | None = None  # None: no noise (SensorNoise())
    faults: tuple[Stage, ...] = ()
    stages: tuple[Stage, ...] = ()
    limits: DivergenceLimits = DivergenceLimits()
    python_loop: bool = False
    record_every: int = dataclasses.field(
        default=1, metadata=_cli("--record-every", "keep every N-th control step in the result (the metrics use every step; default 1)", type=int, metavar="N")
    )
    record_signals: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        from quadctl.controllers import CONTROLLERS, Controller, make_gains
        from quadctl.plant import PLANTS
        from quadctl.stages.base import KINDS, Stage
        from quadctl.stages.sensors import SensorNoise
        from quadctl.vehicles import get_vehicle

        def put(name: str, value: Any) -> None:  # normalise a field in a frozen dataclass
            object.__setattr__(self, name, value)

        if isinstance(self.controller, str):
            CONTROLLERS.get(self.controller)  # an unknown name: one line naming the registered ones
        elif not isinstance(self.controller, Controller):
            raise ConfigError(f"controller must be a registered name or a quadctl Controller, got {type(self.controller).__name__}")
        if self.plant not in PLANTS:
            raise UnknownNameError("plant", self.plant, tuple(PLANTS))
        get_vehicle(self.vehicle)
        if self.start not in STARTS:
            raise UnknownNameError("start", self.start, STARTS)
        seed = check_seed(self.seed)
        drawn = check_flight_draws(inertia_variation=self.inertia_variation, mass_variation=self.mass_variation, disturbance_scale=self.disturbance_scale,
                                   disturbance_time_shift=self.disturbance_time_shift, start_offset=self.start_offset)  # fmt: skip
        for name, value in zip(("inertia_variation", "mass_variation", "disturbance_scale", "disturbance_time_shift", "start_offset"), drawn):
            put(name, value)
        put("seed", seed)
        if self.sensor_noise is None:
            put("sensor_noise", SensorNoise())
        if not isinstance(self.sensor_noise, SensorNoise):
            raise ConfigError(f"sensor_noise must be a quadctl.stages.SensorNoise, got {self.sensor_noise!r}")
        if not isinstance(self.limits, DivergenceLimits):
            raise ConfigError(f"limits must be a quadctl.DivergenceLimits, got {self.limits!r}")
        for name in ("faults", "stages"):
            value = getattr(self, name)
            items = tuple(value) if isinstance(value, Sequence) and not isinstance(value, str) else None
            if items is None or any(not isinstance(s, Stage) or getattr(s, "kind", None) not in KINDS for s in items):
                raise ConfigError(f"{name} must be a sequence of quadctl stages (SensorStage, ActuatorStage, EnvironmentStage), got {value!r}")
            put(name, items)
        require(isinstance(self.python_loop, bool), "python_loop", "True or False", self.python_loop)
        if self.record_signals is not None:
            if isinstance(self.record_signals, str) or not isinstance(self.record_signals, Sequence):
                raise ConfigError(f"record_signals must be a sequence of signal names, got {self.record_signals!r}")
            put("record_signals", tuple(str(n) for n in self.record_signals))
        if self.set_gains is not None and not isinstance(self.set_gains, Mapping):
            raise ConfigError(f"set_gains must be a mapping of gain names to values, got {self.set_gains!r}")
        put("set_gains", dict(self.set_gains) if self.set_gains else None)
        if isinstance(self.controller, str):
            make_gains(self.controller, self.gains, **(self.set_gains or {}))  # every gain checked now, not after a flight
        elif self.gains is not None or self.set_gains:
            raise ConfigError("gains and set_gains apply to a controller flown by name; this one was built already")
        put("_timing", _timing(self))
        check_disturbance_scale(self.disturbance_scale, self.timing.scenario.disturbance_peak)
        from quadctl.stages.bus import check_ports

        check_ports(self.pipeline)  # every stage's inputs produced upstream (an estimator after the sensors it fuses)
        from quadctl.stages.draws import draw_stages
        from quadctl.stages.onboard import sensor_parameters

        drawn, draws = draw_stages(self.pipeline, self.seed)  # a drawn parameter refused now, at its file and line, not in the flight
        put("_drawn", (tuple(drawn), draws, sensor_parameters(drawn)))

    # -- derived -------------------------------------------------------------------------------------
    @property
    def timing(self) -> FlightTiming:
        """The flight's scenario at the flown duration, its steps and least memory (checked at build)."""
        return self._timing  # type: ignore[attr-defined]

    @property
    def pipeline(self) -> tuple[Any, ...]:
        """Every stage of the flight in the order it acts: the scenario's world, the sensor noise (when
        it adds any), the faults, then the stages given."""
        noise = (self.sensor_noise,) if self.sensor_noise.any else ()
        return (*self.timing.scenario.world, *noise, *self.faults, *self.stages)

    @property
    def drawn_pipeline(self) -> tuple[tuple[Any, ...], dict[str, float], dict[str, float]]:
        """The :attr:`pipeline` as this flight flies it: each stage with drawn parameters (a scenario
        file's ``{ uniform = [lo, hi] }``) drawn from the flight's seed; the drawn values by
        ``stage.parameter``; and the parameters of the IMU and motion capture flown. Drawn (and so
        checked) when the spec is built."""
        return self._drawn  # type: ignore[attr-defined]

    @property
    def controller_name(self) -> str:
        return self.controller if isinstance(self.controller, str) else (self.controller.name or type(self.controller).__name__)

    def replace(self, **changes: Any) -> FlightSpec:
        """A new spec with ``changes``, checked again."""
        return dataclasses.replace(self, **changes)

    # -- plain data ----------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The spec as plain data (JSON and TOML types). A controller instance, an unregistered stage
        or a scenario object without a name to load it by cannot be written: one ConfigError line."""
        from quadctl.gains import gains_dict

        if not isinstance(self.controller, str):
            raise ConfigError(f"a spec flying the controller instance {self.controller_name!r} cannot be written; give the controller by name")
        out: dict[str, Any] = {"controller": self.controller, "scenario": _scenario_ref(self.scenario)}
        for f in dataclasses.fields(self):
            if f.name in ("controller", "scenario"):
                continue
            value = getattr(self, f.name)
            if f.name == "gains":
                value = None if value is None else gains_dict(value)
            elif f.name in ("faults", "stages"):
                value = [_stage_dict(s) for s in value]
            elif f.name == "sensor_noise":
                value = {k: getattr(value, k) for k in ("position", "attitude", "velocity", "rate")}
            elif f.name == "limits":
                value = dataclasses.asdict(value)
            elif isinstance(value, tuple):
                value = list(value)
            if value is not None:
                out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "flight") -> FlightSpec:
        """A spec from :meth:`to_dict`'s form (a TOML flight file's tables, a result's ``info["spec"]``)."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: a flight must be a table of fields, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ConfigError(f"{source}: unknown field(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}")
        from quadctl.stages.sensors import SensorNoise

        kwargs = dict(data)
        if kwargs.get("gains") is not None:  # a gains dict is overrides of the defaults, the most specific last
            kwargs["set_gains"] = {**_flatten(kwargs.pop("gains")), **dict(kwargs.get("set_gains") or {})}
        for name in ("faults", "stages"):
            if name in kwargs:
                kwargs[name] = tuple(_stage_from(item, f"{source}: {name}") for item in _sequence(kwargs[name], f"{source}: {name}"))
        if "sensor_noise" in kwargs:
            kwargs["sensor_noise"] = SensorNoise(**_table(kwargs["sensor_noise"], f"{source}: sensor_noise"))
        if "limits" in kwargs:
            kwargs["limits"] = DivergenceLimits(**_table(kwargs["limits"], f"{source}: limits"))
        for name in ("start_offset", "record_signals"):
            if name in kwargs:
                kwargs[name] = tuple(_sequence(kwargs[name], f"{source}: {name}"))
        try:
            return cls(**kwargs)
        except TypeError as exc:  # a table where a number belongs, and the like
            raise ConfigError(f"{source}: {exc}") from None

    def to_toml(self) -> str:
        """The spec as a TOML flight file (:meth:`from_toml` reads it back equal)."""
        from quadctl.settings import toml_key, toml_table, toml_value

        data = self.to_dict()
        lines, tables = [], []
        for key, value in data.items():
            if isinstance(value, Mapping):
                tables += ["", *toml_table(key, value)]
            elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
                for item in value:
                    tables += ["", *toml_table(key, item, array=True)]
            else:
                lines.append(f"{toml_key(key)} = {toml_value(value)}")
        return "\n".join(lines + tables) + "\n"

    @classmethod
    def from_toml(cls, path: str | Path) -> FlightSpec:
        """A spec from a TOML flight file: its keys are the spec's fields."""
        from quadctl.scenarios.files import read_text_file

        path = Path(path)
        text = read_text_file(path, "flight file")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            from quadctl.scenarios.toml_lines import syntax_error

            raise syntax_error(exc, text, str(path)) from None
        return cls.from_dict(data, source=str(path))


def _timing(spec: FlightSpec) -> FlightTiming:
    return flight_timing(spec.scenario, physics_dt=spec.physics_dt, control_dt=spec.control_dt, duration=spec.duration, record_every=spec.record_every)


def _scenario_ref(scenario: Any) -> str:
    if isinstance(scenario, (str, Path)):
        return str(scenario)
    source = getattr(scenario, "source", None)
    if source:
        return str(source)
    from quadctl.scenarios import SCENARIOS

    name = getattr(scenario, "name", None)
    if name in SCENARIOS:
        return str(name)
    raise ConfigError(f"a spec flying the scenario object {name!r} cannot be written: register it or give it as a .toml file")


def _stage_dict(stage: Stage) -> dict[str, Any]:
    from quadctl.stages.base import STAGES

    names = [name for name, cls in STAGES.items() if cls is type(stage)]
    if not names:
        raise ConfigError(f"a spec with the unregistered stage {stage.describe()} cannot be written: register it (quadctl.stages.register_stage)")
    fields = dataclasses.fields(stage) if dataclasses.is_dataclass(stage) else ()
    # a parameter left at a default of None (e.g. an IMU at the control rate) is written by leaving it out: TOML has no null
    params = {f.name: getattr(stage, f.name) for f in fields if not (getattr(stage, f.name) is None and f.default is None)}
    return {"stage": names[0], **{k: (list(v) if isinstance(v, tuple) else v) for k, v in params.items()}}


def _stage_from(item: Any, where: str) -> Stage:
    from quadctl.stages.base import Stage, make_stage

    if isinstance(item, Stage):
        return item
    if isinstance(item, str):
        from quadctl.stages import parse_stage

        return parse_stage(item)
    table = dict(_table(item, where))
    name = table.pop("stage", None)
    if not isinstance(name, str):
        raise ConfigError(f'{where}: each stage needs stage = "NAME" (quadctl list), got {item!r}')
    return make_stage(name, {k: (tuple(v) if isinstance(v, list) else v) for k, v in table.items()} or None)


def _table(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where} must be a table, got {value!r}")
    return value


def _sequence(value: Any, where: str) -> list[Any]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{where} must be an array, got {value!r}")
    return list(value)


def _flatten(gains: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested gains tables as the dotted overrides ``set_gains`` takes (``loop.virtual_limits.ux_max``)."""
    out: dict[str, Any] = {}
    for key, value in gains.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


__all__ = ["FlightSpec", "DivergenceLimits", "FlightTiming", "STARTS", "flight_timing", "least_flight_bytes", "check_flight_memory"]
