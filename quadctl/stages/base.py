"""Stages: what sits between the vehicle and the controller, and between the controller and the rotors.

A flight is a pipeline in one fixed order (see :mod:`quadctl.flight`): read-out -> **sensor stages**
(they change the state the controller measures) -> controller -> **actuator stages** (they change the
command on its way to the vehicle) -> clamp to the vehicle's limits (eq. (76)) -> environment -> physics.

A stage works in place on a float64 vector ``x``: the measured :class:`~quadctl.state.State` (12) for a
sensor stage, the command (U1..U4) for an actuator stage. It is written either way:

* compiled: the class attribute ``kernel`` is an ``@njit`` function ``kernel(mem, par, k, t, x)``
  (``mem`` its state, ``par`` its constants, both 1-D float64 arrays that :meth:`Stage.prepare` builds;
  ``k`` the control step, ``t`` its time). Flights whose every part is compiled run it inside their
  compiled step, the others call the same kernel from Python.
* in Python: override :meth:`Stage.apply` (and leave ``kernel`` unset). Overriding ``apply`` of a
  compiled stage makes it a Python stage (:mod:`quadctl.kernels`): nothing is ever bypassed.

A sensor stage that samples faster than the control step (the ``imu`` at its own rate) also declares
``sample_kernel(mem, par, j)`` (or overrides :meth:`Stage.sample`) and says so through
:meth:`Stage.samples_physics_steps`: the flight loop calls it after every physics step ``j`` (0, 1, ...
over the flight), inside the same compiled loop, so it can read the plant's sensors at each one.

Stages are dataclasses whose fields are their parameters, checked in ``__post_init__``; the same
instance may fly many flights (``prepare`` runs before each). Register one by name with
:func:`register_stage` or the entry-point group ``quadctl.stages``, and the CLI flies it with
``--stage NAME:param=value,...``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from quadctl.errors import ConfigError
from quadctl.kernels import DeclaresKernels
from quadctl.registry import Registry

if TYPE_CHECKING:
    from quadctl.params import VehicleParams

KINDS = ("sensor", "actuator", "environment")


@dataclass(frozen=True)
class FlightContext:
    """What a stage may know about the flight before it starts."""

    steps: int  # control steps
    control_dt: float  # s
    physics_dt: float  # s
    seed: int  # the flight's seed: derive streams of your own, np.random.default_rng([seed, ...])
    vehicle: VehicleParams  # flown
    nominal: VehicleParams  # the controller's model
    plant: Any  # the Plant (Python stages that act on it, e.g. a rotor fault)
    position: int  # this stage's place among the flight's stages of its kind (0, 1, ...)


class Stage(DeclaresKernels):
    """One stage of the flight pipeline; see the module docstring."""

    kind: ClassVar[str]  # "sensor" or "actuator"
    kernel: ClassVar[Any] = None
    sample_kernel: ClassVar[Any] = None
    kernel_attributes = ("kernel", "sample_kernel")
    kernel_implements = ("apply", "sample")

    def prepare(self, flight: FlightContext) -> tuple[Any, Any]:
        """This flight's (mem, par): its state and constants (default: both empty). Runs before every flight."""
        return np.zeros(0), np.zeros(0)

    def apply(self, mem: Any, par: Any, k: int, t: float, x: np.ndarray) -> None:
        """Change ``x`` in place at control step ``k`` (time ``t``)."""
        type(self).kernel(mem, par, k, t, x)

    def samples_physics_steps(self) -> bool:
        """Whether the flight loop calls :meth:`sample` after every physics step (default: no)."""
        return False

    def sample(self, mem: Any, par: Any, j: int) -> None:
        """After physics step ``j``: take what the plant's sensors read now (module doc)."""
        type(self).sample_kernel(mem, par, j)

    def describe(self) -> str:
        """One line for the flight's record: the class and its parameters."""
        if dataclasses.is_dataclass(self):
            args = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in dataclasses.fields(self))
            return f"{type(self).__name__}({args})"
        return type(self).__name__

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "kind" in vars(cls) and cls.kind not in KINDS:
            raise ConfigError(f"stage {cls.__name__}: kind must be one of {', '.join(KINDS)}, got {cls.kind!r}")


class SensorStage(Stage):
    """A stage on the measured state (12 values, :class:`~quadctl.state.State` order)."""

    kind = "sensor"


class ActuatorStage(Stage):
    """A stage on the command (U1..U4) between the controller and the clamp to the vehicle's limits."""

    kind = "actuator"


class EnvironmentStage(Stage):
    """A stage of the world around the vehicle (wind, pushes): external accelerations added to the
    scenario's disturbances (d_p world m/s^2, d_a body rad/s^2, eq. (6)) on the physics-step grid,
    before the flight, from the flight's seed. They reach MuJoCo like the scenario's (xfrc_applied).

    One that reacts to the flight (``in_step = True``, a push by event) also acts in every step:
    ``kernel(mem, par, k, t, s, d)`` (or ``apply``) adds to the disturbance row ``d`` the plant gets,
    given the true state ``s``."""

    kind = "environment"
    in_step: ClassVar[bool] = False

    def disturbance(self, flight: FlightContext, t: np.ndarray) -> np.ndarray:
        """(len(t), 6) accelerations (d_p, d_a) at the physics-step times ``t`` (12: and a world force
        at a body point in columns 6:12)."""
        return np.zeros((len(t), 6))

    def apply(self, mem: Any, par: Any, k: int, t: float, s: np.ndarray, d: np.ndarray) -> None:  # type: ignore[override]
        type(self).kernel(mem, par, k, t, s, d)


def _stage_type(name: str, loaded: Any) -> type:
    if not (isinstance(loaded, type) and issubclass(loaded, Stage) and getattr(loaded, "kind", None) in KINDS):
        raise ConfigError(f"entry point {name!r} must name a quadctl SensorStage, ActuatorStage or EnvironmentStage subclass, got {loaded!r}")
    return loaded


STAGES: Registry[type] = Registry("stage", adapt=_stage_type)


def register_stage(name: str, cls: type, *, replace: bool = False) -> type:
    """Make the stage class ``cls`` flyable as ``--stage name:param=value,...``."""
    return STAGES.register(name, _stage_type(name, cls), replace=replace)


def make_stage(name: str, params: dict[str, Any] | None = None) -> Stage:
    """A registered stage with ``params`` (its dataclass fields; each checked by the stage itself)."""
    cls = STAGES.get(name)
    params = dict(params or {})
    if dataclasses.is_dataclass(cls):
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(params) - set(valid))
        if unknown:
            raise ConfigError(f"unknown parameter(s) {', '.join(unknown)} for stage {name!r}; valid: {', '.join(valid) or '(none)'}")
    try:
        return cls(**params)
    except TypeError as exc:
        raise ConfigError(f"stage {name!r}: {exc}") from None


def parse_stage(text: str) -> Stage:
    """``"NAME"`` or ``"NAME:param=value,param=value"`` (values TOML: numbers, [arrays], "strings")."""
    from quadctl.settings import parse_settings

    name, _, rest = text.partition(":")
    settings = _split_top_level(rest) if rest.strip() else []
    form = f"NAME:param=value,... (e.g. {name.strip() or 'sensor-noise'}:position=0.01)"
    return make_stage(name.strip(), parse_settings(settings, option=f"--stage {name.strip()!r}", form=form) if settings else None)


def _split_top_level(text: str) -> list[str]:
    """Split on commas outside brackets and quotes: "a=1,b=[1, 2]" -> ["a=1", "b=[1, 2]"]."""
    parts, depth, quote, current = [], 0, "", ""
    for c in text:
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(current)
            current = ""
            continue
        current += c
    parts.append(current)
    return [p for p in (p.strip() for p in parts) if p]


__all__ = ["Stage", "SensorStage", "ActuatorStage", "EnvironmentStage", "FlightContext", "STAGES", "register_stage", "make_stage", "parse_stage", "KINDS"]
