"""Who is drawn how: the caller's results as entries with a label, a colour and a drawing order."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, Union, runtime_checkable

import numpy as np

from quadctl.errors import ConfigError
from quadctl.plots.style import FALLBACK_COLORS, PROPOSED, STYLES


@runtime_checkable
class Flight(Protocol):
    """What the figures read of a flight: :class:`quadctl.result.FlightResult` is one (the figures
    depend on this, not on the result module, which draws itself through them: ``result.plot()``).
    Arrays are sampled at the control step, one row per sample."""

    controller: str
    scenario: str
    dt: float
    time: np.ndarray
    applied: np.ndarray
    commands: np.ndarray
    disturbances: np.ndarray
    failure: dict[str, Any] | None
    info: dict[str, Any]

    def __len__(self) -> int: ...

    @property
    def ok(self) -> bool: ...

    @property
    def position(self) -> np.ndarray: ...

    @property
    def euler(self) -> np.ndarray: ...

    @property
    def reference_position(self) -> np.ndarray: ...

    def reference(self, name: str) -> np.ndarray: ...

    def has_role(self, role: str) -> bool: ...

    def signal_for(self, role: str, axis: str, index: int | None = None) -> np.ndarray | None: ...

    def actuator_limits(self) -> Any: ...


Results = Union[Flight, Mapping[str, Flight], Iterable[Flight]]


@dataclass
class Entry:
    key: str  # the caller's label (dict key) or the controller name
    result: Flight
    color: str
    proposed: bool
    order: int  # position in the caller's collection

    @property
    def name(self) -> str:
        style = STYLES.get(self.key.lower())
        return style["label"] if style else self.key

    @property
    def label(self) -> str:
        r = self.result
        if r.ok:
            return self.name
        t = (r.failure or {}).get("time")
        if t is None:
            t = float(r.time[-1]) if len(r) else 0.0
        return f"{self.name} (diverged at {t:.1f} s)"

    def line_kw(self, **extra: Any) -> dict[str, Any]:
        kw: dict[str, Any] = {
            "color": self.color,
            "linewidth": 1.8 if self.proposed else 1.1,
            "alpha": 1.0 if self.proposed else 0.85,
            "zorder": 10 if self.proposed else 3 + 0.01 * self.order,
            "label": self.label,
        }
        kw.update(extra)
        return kw


def to_entries(results: Results) -> list[Entry]:
    """Normalise the argument into entries in drawing order: the baselines first, the proposed last."""
    if isinstance(results, Flight):
        pairs = [(results.controller, results)]
    elif isinstance(results, Mapping):
        pairs = [(str(k), v) for k, v in results.items()]
    else:
        try:
            items = list(results)
        except TypeError:
            raise ConfigError(f"expected a flight (a FlightResult), a dict of them or a list of them, got {type(results).__name__}") from None
        pairs, seen = [], {}
        for r in items:
            n = seen[r.controller] = seen.get(r.controller, 0) + 1
            pairs.append((r.controller if n == 1 else f"{r.controller} #{n}", r))
    if not pairs:
        raise ConfigError("no flight results to plot")
    for key, r in pairs:
        if not isinstance(r, Flight):
            raise ConfigError(f"{key!r} is a {type(r).__name__}, not a flight (a FlightResult)")

    used: set[str] = set()
    fallback = iter(FALLBACK_COLORS * 4)
    entries = []
    for i, (key, r) in enumerate(pairs):
        style = STYLES.get(key.lower()) or STYLES.get(r.controller.lower())
        color = style["color"] if style else None
        if color is None or color in used:
            color = next(c for c in fallback if c not in used)
        used.add(color)
        proposed = color == STYLES[PROPOSED]["color"]
        entries.append(Entry(key, r, color, proposed, i))
    entries.sort(key=lambda e: (e.proposed, e.order))
    return entries


def proposed_first(entries: Iterable[Entry]) -> list[Entry]:
    """The order titles and legends name the flights in: the proposed method, then the caller's order."""
    return sorted(entries, key=lambda e: (not e.proposed, e.order))


def pick_entry(results: Results, needs: tuple[str, ...] = ()) -> Entry:
    """The entry a single-result figure is about: the proposed method, else the first with signals of
    the roles ``needs`` (quadctl.signals.ROLES)."""
    entries = proposed_first(to_entries(results))
    for e in entries:
        if not needs or any(e.result.has_role(n) for n in needs):
            return e
    return entries[0]


def longest(entries: list[Entry]) -> Entry:
    """The entry whose samples reach furthest: the reference is drawn from it (diverged ones stop early)."""
    return max(entries, key=lambda e: (len(e.result), e.proposed))


def optional_signal(r: Flight, role: str, axis: str, index: int | None = None) -> np.ndarray | None:
    """The controller's signal of that role and axis, or None for a controller that declares none (a PID
    has no disturbance estimate)."""
    return r.signal_for(role, axis, index)
