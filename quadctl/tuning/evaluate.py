"""Judge gains on conditions: Monte Carlo means with confidence intervals, beside the training score.

:func:`evaluate` flies every (controller, gains) entry on every flight of its conditions in one
parallel batch and returns per-flight rows and a :class:`Summary` per entry: the weighted ESI and the
torque roughness of :mod:`quadctl.tuning.objective`, and ESI x, y, z, each as the mean over the
flights with a 95 % Student-t confidence interval (quadctl.student), and the count of failed flights.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from quadctl.tuning.conditions import Conditions
from quadctl.tuning.objective import Objective, roughness, weighted_esi

CONFIDENCE = 0.95


@dataclasses.dataclass(frozen=True)
class Entry:
    label: str
    controller: str
    gains: Any  # a gains dataclass, or None: the vehicle's defaults (quadctl fly's)
    conditions: Conditions


@dataclasses.dataclass(frozen=True)
class Interval:
    mean: float
    half_width: float  # of the CONFIDENCE interval of the mean (nan with one flight)
    n: int

    def __str__(self) -> str:
        if self.n == 0:
            return "n/a"
        return f"{self.mean:.3g}" + ("" if not math.isfinite(self.half_width) else f" ± {self.half_width:.2g}")


def interval(values: Sequence[float]) -> Interval:
    vals = [v for v in values if math.isfinite(v)]
    n = len(vals)
    if n == 0:
        return Interval(math.nan, math.nan, 0)
    mean = sum(vals) / n
    if n == 1:
        return Interval(mean, math.nan, 1)
    from quadctl.student import t_quantile

    sd = math.sqrt(sum((v - mean) ** 2 for v in vals) / (n - 1))
    return Interval(mean, t_quantile(0.5 + CONFIDENCE / 2.0, n - 1) * sd / math.sqrt(n), n)


@dataclasses.dataclass(frozen=True)
class Summary:
    label: str
    controller: str
    flights: int
    failed: int
    esi: Interval  # weighted ESI of the ok flights
    roughness: Interval
    esi_axes: dict[str, Interval]

    def to_dict(self) -> dict[str, Any]:
        def iv(i: Interval) -> dict[str, Any]:
            return {"mean": _num(i.mean), "half_width": _num(i.half_width), "n": i.n}

        return {"label": self.label, "controller": self.controller, "flights": self.flights, "failed": self.failed,
                "esi": iv(self.esi), "roughness": iv(self.roughness), "esi_axes": {k: iv(v) for k, v in self.esi_axes.items()}}  # fmt: skip


def _num(x: float) -> float | None:
    return x if math.isfinite(x) else None


def evaluate(entries: Sequence[Entry], pool, objective: Objective = Objective()) -> tuple[list[Summary], list[list[dict[str, Any]]]]:
    """(summaries, rows per entry) of every entry's flights, flown in one parallel batch."""
    from quadctl.runner import nominal_params

    jobs, spans = [], []
    for e in entries:
        flights = e.conditions.flights()
        spans.append((len(jobs), flights))
        jobs += e.conditions.jobs(e.controller, e.gains)
    rows = pool.rows(jobs)
    summaries, grouped = [], []
    for e, (at, flights) in zip(entries, spans):
        mine = rows[at : at + len(flights)]
        torque_max = nominal_params(e.conditions.vehicle).limits.torque_max
        ok = [(r, f.scenario.duration) for r, f in zip(mine, flights) if r["status"] == "ok"]
        summaries.append(Summary(
            label=e.label, controller=e.controller, flights=len(mine), failed=len(mine) - len(ok),
            esi=interval([weighted_esi(r, objective.weights) for r, _ in ok]),
            roughness=interval([roughness(r, torque_max, d) for r, d in ok]),
            esi_axes={a: interval([float(r[f"esi_{a}"]) for r, _ in ok]) for a in ("x", "y", "z")},
        ))  # fmt: skip
        grouped.append(mine)
    return summaries, grouped
