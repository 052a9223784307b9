"""The controller interface, the compiled-controller contract, and the registry every controller joins.

Two ways to write a controller, one interface:

* :class:`Controller` in Python: ``reset()``, ``update(t, state, ref) -> Command``, ``signals()``.
* :class:`CompiledController`: an ``@njit`` ``kernel(mem, par, s, r, u)`` on float64 arrays (``mem``
  its internal state, ``par`` its folded gains, ``s`` the measured :class:`State`, ``r`` the
  :class:`Reference`, ``u`` the command written in place). The flight loop runs the kernel inside its
  compiled step; ``update`` calls the same kernel, so both paths do the same arithmetic.

Either declares what it records as a typed :data:`signal_spec` (:class:`quadctl.signals.Signal`, with
roles the metrics read). Controllers are registered by name with :func:`register` (a class decorator)
or through the entry-point group ``quadctl.controllers`` of an installed package, whose target is a
:class:`Controller` subclass with ``gains_type`` (and optionally ``summary``) class attributes.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from quadctl.errors import ConfigError
from quadctl.kernels import DeclaresKernels
from quadctl.params import VehicleParams
from quadctl.registry import Registry
from quadctl.signals import Signal, check_spec
from quadctl.state import Command, Reference, State


class Controller(DeclaresKernels, ABC):
    """Maps (time, measured state, reference) to the command (U1..U4) once per control step.

    ``signal_spec`` lists the internal signals a researcher wants to see (surfaces, observer and
    adaptive estimates, compensator states, unsaturated commands) with their roles; ``signals()``
    returns their values at the last update, in that order, for the flight record.
    """

    name: ClassVar[str] = ""
    signal_spec: tuple[Signal, ...] = ()

    @property
    def signal_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.signal_spec)

    @abstractmethod
    def reset(self) -> None:
        """Forget every internal state (observers, adaptive gains, filters, integrators)."""

    @abstractmethod
    def update(self, t: float, state: State, ref: Reference) -> Command:
        """The command to hold until the next update, inside the actuator limits of eq. (76)."""

    def signals(self) -> tuple[float, ...]:
        return ()


class CompiledController(Controller):
    """A controller whose update is one ``@njit`` kernel ``kernel(mem, par, s, r, u)``.

    Subclasses set the class attribute ``kernel`` and call ``__init__`` with their folded gains ``par``,
    the size of ``mem`` and where in ``mem`` the recorded signals start (``signal_spec`` names those
    slots, in order). ``reset`` zeroes ``mem`` (override it to start elsewhere: it runs before every
    flight on both paths). Overriding ``update`` or ``signals`` makes the class fly in Python
    (:mod:`quadctl.kernels`).
    """

    kernel: ClassVar[Any] = None
    kernel_attributes = ("kernel",)
    kernel_implements = ("update", "signals")

    def __init__(self, *, par: np.ndarray, memory_size: int, signal_start: int, signal_spec: tuple[Signal, ...], dt: float) -> None:
        if type(self).kernel is None:
            raise ConfigError(f"{type(self).__name__} is a CompiledController without a kernel (set the class attribute 'kernel')")
        self.dt = float(dt)
        self.par = np.ascontiguousarray(par, dtype=float)
        self.mem = np.zeros(int(memory_size))
        self.signal_spec = tuple(signal_spec)
        check_spec(self.signal_spec, type(self).__name__)
        if not 0 <= signal_start <= memory_size - len(self.signal_spec):
            raise ConfigError(
                f"{type(self).__name__}: signals at mem[{signal_start}:{signal_start + len(self.signal_spec)}] do not fit memory_size {memory_size}"
            )
        self.signal_start = int(signal_start)
        self._s, self._r, self._u = np.zeros(12), np.zeros(12), np.zeros(4)

    def reset(self) -> None:
        self.mem[:] = 0.0

    def update(self, t: float, s: State, r: Reference) -> Command:
        self._s[:] = s
        self._r[:] = r
        type(self).kernel(self.mem, self.par, self._s, self._r, self._u)
        return Command(*self._u.tolist())

    def signals(self) -> tuple[float, ...]:
        return tuple(self.mem[self.signal_start : self.signal_start + len(self.signal_spec)].tolist())


@dataclass(frozen=True)
class ControllerEntry:
    name: str
    factory: Callable[..., Controller]  # factory(params=, dt=, gains=)
    gains_type: type
    summary: str


def _entry_of(name: str, loaded: Any) -> ControllerEntry:
    """What an entry point of ``quadctl.controllers`` names: a Controller subclass with ``gains_type``."""
    if not (isinstance(loaded, type) and issubclass(loaded, Controller) and dataclasses.is_dataclass(getattr(loaded, "gains_type", None))):
        raise ConfigError(f"entry point {name!r} must name a quadctl Controller subclass with a dataclass 'gains_type', got {loaded!r}")
    summary = getattr(loaded, "summary", "") or (loaded.__doc__ or "").strip().split("\n")[0]
    loaded.name = name
    return ControllerEntry(name, loaded, loaded.gains_type, summary)


CONTROLLERS: Registry[ControllerEntry] = Registry("controller", adapt=_entry_of)


def register(name: str, gains_type: type, summary: str) -> Callable[[type], type]:
    """Class decorator: make a controller constructible by name (``make_controller``)."""
    if not dataclasses.is_dataclass(gains_type):
        raise ConfigError(f"controller {name!r}: gains_type must be a dataclass, got {gains_type!r}")

    def decorate(cls: type) -> type:
        cls.name = name
        cls.gains_type = gains_type
        cls.summary = summary
        CONTROLLERS.register(name, ControllerEntry(name, cls, gains_type, summary), replace=True)
        return cls

    return decorate


def controller_entry(name: str) -> ControllerEntry:
    return CONTROLLERS.get(name)


def make_gains(name: str, gains: Any = None, **overrides: Any) -> Any:
    """The gains of controller ``name``: ``gains`` (or the defaults) with ``overrides`` replaced.

    Overrides are by field name, dotted for nested dataclasses (``loop.virtual_limits.ux_max``), and
    pass the gains' own checks; unknown names are refused with the list of valid ones. ``law``
    ("shipped" or "textbook", :mod:`quadctl.controllers.laws`) sets the law's switches first, the
    other overrides after it.
    """
    from quadctl.gains import with_overrides

    entry = controller_entry(name)
    base = gains if gains is not None else entry.gains_type()
    if not isinstance(base, entry.gains_type):
        raise ConfigError(f"gains for {name!r} must be {entry.gains_type.__name__}, got {type(base).__name__}")
    if "law" in overrides and not any(f.name == "law" for f in dataclasses.fields(entry.gains_type)):
        from quadctl.controllers.law_table import law_settings

        overrides = {**law_settings(name, overrides.pop("law")), **overrides}
    return with_overrides(base, overrides, owner=f"controller {name!r}") if overrides else base


def vehicle_gains(name: str, vehicle: str = "paper", gains: Any = None, set_gains: Any = None) -> Any:
    """The gains controller ``name`` flies on ``vehicle``: ``gains`` if given, else the defaults under the
    vehicle's shipped gains file (:mod:`quadctl.vehicles`); ``set_gains`` (dotted overrides) last."""
    overrides = dict(set_gains or {})
    if gains is None:
        overrides = {**shipped_gain_overrides(vehicle, name), **overrides}
    return make_gains(name, gains, **overrides)


def shipped_gain_overrides(vehicle: str, name: str) -> dict[str, Any]:
    """The dotted gain overrides of ``vehicle``'s shipped gains file for controller ``name`` ({} if none).
    Read once per version of the file (every flight of the vehicle asks: parsing is ~1 ms)."""
    from quadctl.vehicles import get_vehicle

    path = get_vehicle(vehicle).gains_file(name)
    if path is None:
        return {}
    return copy.deepcopy(_shipped_gains(str(path), os.stat(path).st_mtime_ns, name))


@functools.lru_cache(maxsize=64)
def _shipped_gains(path: str, mtime_ns: int, name: str) -> dict[str, Any]:
    from quadctl.gains import load_gains_file

    return load_gains_file(path, name, controller_entry(name).gains_type())


def make_controller(name: str, *, params: VehicleParams, dt: float, gains: Any = None, **overrides: Any) -> Controller:
    """Build a registered controller for a vehicle with nominal ``params`` at control period ``dt``."""
    entry = controller_entry(name)
    ctrl = entry.factory(params=params, dt=dt, gains=make_gains(name, gains, **overrides))
    if not isinstance(ctrl, Controller):
        raise ConfigError(f"controller {name!r}: its factory returned {type(ctrl).__name__}, not a quadctl Controller")
    return ctrl


def controller_names() -> list[str]:
    """The built-ins in their fixed order, then user controllers as registered, then installed entry points."""
    return CONTROLLERS.names()


__all__ = [
    "Controller",
    "CompiledController",
    "ControllerEntry",
    "CONTROLLERS",
    "register",
    "make_controller",
    "make_gains",
    "controller_names",
    "controller_entry",
]
