"""A scenario: reference trajectory, desired yaw, disturbances, duration and metric stages."""

from __future__ import annotations

import functools
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadctl.bounds import MAX_DISTURBANCE, check_duration
from quadctl.errors import ConfigError, require
from quadctl.state import Reference
from quadctl.trajectories.signals import PiecewiseSignal


def signal_is_finite(signal: PiecewiseSignal, duration: float) -> bool:
    """Whether ``signal`` and its first two derivatives are finite on a grid over [0, duration] (without
    numpy's overflow warnings: the answer is the message)."""
    probe = np.linspace(0.0, duration, 257)
    with np.errstate(all="ignore"):
        return all(bool(np.all(np.isfinite(signal.evaluate(probe, d)))) for d in (0, 1, 2))


def signal_peak(signal: PiecewiseSignal, duration: float) -> float:
    """An upper bound of |signal(t)| at every time a flight plays it (a time shift plays pieces past
    ``duration``): a PiecewiseSignal's largest |constant| + sum of |amplitude| over all its pieces;
    any other signal's largest |value| on the grid of :func:`signal_is_finite`."""
    if isinstance(signal, PiecewiseSignal):
        return max(abs(p.constant) + sum(abs(s.amplitude) for s in p.sinusoids) for p in signal.pieces)
    with np.errstate(all="ignore"):
        return float(np.max(np.abs(signal.evaluate(np.linspace(0.0, duration, 257), 0))))


@dataclass(frozen=True)
class Scenario:
    """Everything a flight is flown against, the same for every controller.

    ``world`` (wind, pushes, sensor and actuator stages of :mod:`quadctl.stages`) joins every flight of
    the scenario, before the flight's own stages. ``position`` is (x_d, y_d, z_d) in m, ``yaw`` psi_d in rad, ``disturbance`` (d_x, d_y, d_z) in m/s^2
    (world) and (d_phi, d_theta, d_psi) in rad/s^2 (body), as eq. (6). ``stages`` are the start times of
    the trajectory's pieces: Remark 6 excludes ``transient`` seconds after each from the ESI.
    """

    name: str
    description: str
    duration: float  # s
    position: tuple[PiecewiseSignal, PiecewiseSignal, PiecewiseSignal]
    yaw: PiecewiseSignal
    disturbance: tuple[PiecewiseSignal, ...]
    transient: float = 2.0  # s, Remark 6
    world: tuple[Any, ...] = ()  # the world it flies in: wind, pushes, sensor and actuator stages (quadctl.stages)

    def __post_init__(self) -> None:
        check_duration(self.duration)
        for label, group, size, names in (
            ("position", self.position, 3, "x_d, y_d, z_d"),
            ("disturbance", self.disturbance, 6, "d_x, d_y, d_z, d_phi, d_theta, d_psi"),
        ):
            require(isinstance(group, (tuple, list)), label, f"a tuple of {size} PiecewiseSignal ({names})", group)
            require(len(group) == size, label, f"{size} signals ({names})", len(group))
        for label, signal in self._signals():
            ok = callable(getattr(signal, "evaluate", None)) and hasattr(signal, "starts")
            require(ok, label, "a signal with evaluate(t, derivative) and starts (a PiecewiseSignal, PiecewiseSignal.constant(v), a trajectory's axis)", signal)
        require(0.0 <= self.transient < self.duration, "transient", f"in [0, duration = {self.duration:g} s)", self.transient)
        for label, signal in self._signals():
            if not signal_is_finite(signal, self.duration):
                raise ConfigError(f"scenario {self.name!r}: {label} is not finite on [0, {self.duration:g}] s (with its first two derivatives)")
        for label, signal in self._signals()[4:]:  # the disturbances: bounded as a scaled one is (check_disturbance_scale)
            peak = signal_peak(signal, self.duration)
            require(
                peak <= MAX_DISTURBANCE,
                f"scenario {self.name!r}: {label}",
                f"at most {MAX_DISTURBANCE:g} m/s^2 or rad/s^2 in magnitude (its pieces' |constant| + sum of |amplitude|)",
                peak,
            )

    @functools.cached_property
    def disturbance_peak(self) -> float:
        """The largest magnitude any of the six disturbances reaches (:func:`signal_peak`), m/s^2 or
        rad/s^2: what :func:`quadctl.bounds.check_disturbance_scale` bounds before a flight."""
        return max(signal_peak(sig, self.duration) for sig in self.disturbance)

    def _signals(self) -> list[tuple[str, PiecewiseSignal]]:
        labels = ("x_d", "y_d", "z_d", "psi_d", "d_x", "d_y", "d_z", "d_phi", "d_theta", "d_psi")
        return list(zip(labels, (*self.position, self.yaw, *self.disturbance)))

    @property
    def stages(self) -> tuple[float, ...]:
        """Start times of the trajectory's pieces (position and yaw), inside [0, duration)."""
        starts = {s for sig in (*self.position, self.yaw) for s in sig.starts if s < self.duration}
        return tuple(sorted(starts))

    def reference(self, t: np.ndarray) -> np.ndarray:
        """(N, 12) array in :class:`Reference` field order: position, velocity, acceleration, yaw x3."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.shape[0], 12))  # filled a column at a time: no second copy of the table
        for i, (sig, d) in enumerate([(sig, d) for d in (0, 1, 2) for sig in self.position] + [(self.yaw, d) for d in (0, 1, 2)]):
            out[:, i] = sig.evaluate(t, d)
        return out

    def reference_at(self, t: float) -> Reference:
        return Reference(*self.reference(np.array([t]))[0].tolist())

    def disturbances(self, t: np.ndarray) -> np.ndarray:
        """(N, 6) disturbance accelerations at times t."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.shape[0], 6))
        for i, sig in enumerate(self.disturbance):
            out[:, i] = sig.evaluate(t)
        return out

    def steady_windows(self) -> list[tuple[float, float]]:
        """The intervals the ESI integrates over: each stage minus its first ``transient`` seconds."""
        bounds = list(self.stages) + [self.duration]
        return [(a + self.transient, b) for a, b in zip(bounds, bounds[1:]) if a + self.transient < b]


@dataclass(frozen=True)
class FlightTables:
    """A scenario on a flight's time grids: control times, the reference there (:meth:`Scenario.reference`),
    physics times and the disturbances there (:meth:`Scenario.disturbances`). Read-only: flights share
    them (:func:`flight_tables`), and a result's references and disturbances are views of them."""

    t_control: np.ndarray
    reference: np.ndarray
    t_physics: np.ndarray
    disturbances: np.ndarray


_TABLES: OrderedDict[tuple, tuple[Scenario, FlightTables]] = OrderedDict()
_TABLES_KEPT = 4  # a session flies few scenarios on few grids (controllers compared, a sweep's samples)
_TABLES_MAX_ROWS = 200_000  # longer flights are evaluated each time (a kept table would pin tens of MB)
_TABLES_LOCK = threading.Lock()


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _tables_key(scenario: Scenario, steps: int, control_dt: float, substeps: int, physics_dt: float, time_shift: float) -> tuple:
    return (id(scenario), steps, float(control_dt), substeps, float(physics_dt), float(time_shift))


def tables_kept(scenario: Scenario, steps: int, control_dt: float, substeps: int, physics_dt: float, time_shift: float = 0.0) -> bool:
    """Whether :func:`flight_tables` holds these tables already (a flight then allocates none of them)."""
    with _TABLES_LOCK:
        kept = _TABLES.get(_tables_key(scenario, steps, control_dt, substeps, physics_dt, time_shift))
    return kept is not None and kept[0] is scenario


def flight_tables(scenario: Scenario, steps: int, control_dt: float, substeps: int, physics_dt: float, time_shift: float = 0.0) -> FlightTables:
    """The scenario's tables for ``steps`` control steps of ``control_dt`` (``substeps`` physics steps of
    ``physics_dt`` each), the disturbances played as d(t + ``time_shift``). The last few are kept (keyed
    on the scenario object, which is immutable): every flight of a comparison or of a sweep's samples
    evaluates the same signals on the same grid, a millisecond or two of libm a flight."""
    key = _tables_key(scenario, steps, control_dt, substeps, physics_dt, time_shift)
    with _TABLES_LOCK:
        kept = _TABLES.get(key)
        if kept is not None and kept[0] is scenario:
            _TABLES.move_to_end(key)
            return kept[1]
    t_control = np.arange(steps) * control_dt
    t_physics = t_control if substeps == 1 and control_dt == physics_dt else np.arange(steps * substeps) * physics_dt
    tables = FlightTables(
        _read_only(t_control),
        _read_only(scenario.reference(t_control)),
        t_physics if t_physics is t_control else _read_only(t_physics),
        _read_only(scenario.disturbances(t_physics + time_shift if time_shift else t_physics)),
    )
    if steps * substeps <= _TABLES_MAX_ROWS:
        with _TABLES_LOCK:
            _TABLES[key] = (scenario, tables)  # the scenario kept with its tables: its id is not reused meanwhile
            while len(_TABLES) > _TABLES_KEPT:
                _TABLES.popitem(last=False)
    return tables


def scenario_from(
    trajectory: Any,
    duration: float,
    *,
    name: str = "trajectory",
    description: str = "",
    yaw: float | Any = None,
    disturbance: Sequence[Any] | None = None,
    transient: float = 2.0,
) -> Scenario:
    """A :class:`Scenario` flying ``trajectory`` (a :class:`~quadctl.trajectories.Trajectory` or any
    :class:`~quadctl.trajectories.TrajectoryLike`).

    ``yaw``: None takes the trajectory's own yaw (0 for the built-in trajectories), a number is a constant
    desired yaw (rad), a signal object is used as it is. ``disturbance``: six signals (d_x .. d_psi,
    as Scenario), default zero.
    """
    from quadctl.trajectories.base import signals_of

    x, y, z, psi = signals_of(trajectory, duration)
    if yaw is not None:
        psi = yaw if hasattr(yaw, "evaluate") else PiecewiseSignal.constant(float(yaw))
    if disturbance is None:
        disturbance = tuple(PiecewiseSignal.constant(0.0) for _ in range(6))
    return Scenario(name, description, duration, (x, y, z), psi, tuple(disturbance), transient)  # type: ignore[arg-type]
