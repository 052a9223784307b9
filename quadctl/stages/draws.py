"""Stage parameters drawn per flight: a sensor's noise, walk, latency from a stated distribution.

A stage of a scenario file (``[[stage]]``) may give any numeric parameter a distribution instead of a
value; each flight of the scenario draws it from its own seed, so a Monte Carlo sweep (whose samples
each fly with their own ``flight_seed``) flies every sample with its own sensors::

    [[stage]]
    type = "imu"
    accel_density = { uniform = [1.2e-3, 2.4e-3] }    # m/s^2/sqrt(Hz), U(lo, hi)
    gyro_walk = { loguniform = [1.0e-6, 1.0e-5] }     # rad/s^2/sqrt(Hz), log U(lo, hi): each decade alike
    [[stage]]
    type = "mocap"
    latency = { choice = [0.0, 0.009, 0.018] }        # s, one of them, each as likely

The ``j``-th drawn stage of a flight draws its parameters in their declared order from
``np.random.default_rng([seed, DRAW_STREAM, j])``: one seed, the same values, whether the flights of a
sweep fly serial, on threads or on processes, and whatever else the flight draws. The flight records
them in ``info["draws"]``; the stage is checked against every end of its distributions' support
before any flight, so a distribution that reaches a value the stage refuses (a negative density) is
refused where it is written.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadctl.errors import ConfigError

DRAW_STREAM = 13
#: The distributions a parameter may be drawn from, and what each takes.
DISTRIBUTIONS = {
    "uniform": "[lo, hi] with lo <= hi",
    "loguniform": "[lo, hi] with 0 < lo <= hi",
    "choice": "a non-empty array of values, each as likely",
}


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``kind`` one of :data:`DISTRIBUTIONS`, ``values`` its numbers."""

    kind: str
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise ConfigError(f"a distribution must be one of {', '.join(DISTRIBUTIONS)}, got {self.kind!r}")
        numbers = all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in self.values)
        values = tuple(float(v) for v in self.values) if numbers else ()
        ok = numbers and bool(values) and all(math.isfinite(v) for v in values)
        object.__setattr__(self, "values", values if ok else tuple(self.values))
        if self.kind != "choice":
            ok = ok and len(values) == 2 and values[0] <= values[1] and (self.kind == "uniform" or values[0] > 0.0)
        if not ok:
            raise ConfigError(f"{self.kind} must be {DISTRIBUTIONS[self.kind]} of finite numbers, got {list(self.values)}")

    def draw(self, rng: np.random.Generator) -> float:
        """One value (a zero-width range: its bound, one draw taken all the same)."""
        if self.kind == "uniform":
            return float(rng.uniform(*self.values))
        if self.kind == "loguniform":
            lo, hi = self.values
            return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        return self.values[int(rng.integers(len(self.values)))]

    def support(self) -> tuple[float, ...]:
        """The values that bound what it draws: a range's ends, or every choice."""
        return self.values

    def contains(self, value: float) -> bool:
        if self.kind == "choice":
            return value in self.values
        lo, hi = self.values
        return lo <= value <= hi

    def describe(self) -> str:
        return f"{self.kind}({', '.join(f'{v:g}' for v in self.values)})"


def distribution_of(value: Any) -> Distribution | None:
    """``{kind = values}`` (one key of :data:`DISTRIBUTIONS`) as a Distribution; None for a plain value."""
    if isinstance(value, Distribution):
        return value
    if isinstance(value, Mapping) and len(value) == 1 and next(iter(value)) in DISTRIBUTIONS:
        kind, values = next(iter(value.items()))
        if not isinstance(values, Sequence) or isinstance(values, str):
            raise ConfigError(f"{kind} must be {DISTRIBUTIONS[kind]}, got {values!r}")
        return Distribution(kind, tuple(values))
    return None


@dataclass(frozen=True)
class DrawnStage:
    """A registered stage (``name``) whose parameters ``drawn`` are drawn per flight, the others fixed.

    It stands in a flight's pipeline until the flight draws it (:func:`draw_stages`); until then it
    answers what the pipeline asks of a stage before a flight (its kind, its ports, a description)."""

    name: str
    fixed: tuple[tuple[str, Any], ...]
    drawn: tuple[tuple[str, Distribution], ...]

    def __post_init__(self) -> None:
        from quadctl.stages.base import STAGES

        cls = STAGES.get(self.name)
        valid = [f.name for f in dataclasses.fields(cls)] if dataclasses.is_dataclass(cls) else []
        for parameter, distribution in self.drawn:
            if parameter not in valid:
                raise ConfigError(f"unknown parameter {parameter} for stage {self.name!r}; valid: {', '.join(valid) or '(none)'}")
            for value in distribution.support():  # every end of the support: the stage's own checks, in one line
                try:
                    self.make({parameter: value})
                except ConfigError as exc:
                    raise ConfigError(f"{self.name}.{parameter} = {distribution.describe()} reaches {value:g}: {exc}") from None
        object.__setattr__(self, "kind", cls.kind)
        object.__setattr__(self, "provides", tuple(getattr(cls, "provides", ())))
        object.__setattr__(self, "needs", tuple(getattr(cls, "needs", ())))
        object.__setattr__(self, "registered_name", self.name)

    def make(self, values: Mapping[str, float]) -> Any:
        """The stage with ``values`` for the drawn parameters (the others: each distribution's first bound)."""
        from quadctl.stages.base import make_stage

        firsts = {p: d.support()[0] for p, d in self.drawn}
        return make_stage(self.name, {**dict(self.fixed), **firsts, **dict(values)})

    def draw(self, rng: np.random.Generator) -> tuple[Any, dict[str, float]]:
        """(the stage with its drawn parameters, {parameter: value}), the parameters in declared order."""
        values = {parameter: distribution.draw(rng) for parameter, distribution in self.drawn}
        return self.make(values), values

    def describe(self) -> str:
        parts = [f"{k}={v!r}" for k, v in self.fixed] + [f"{k}~{d.describe()}" for k, d in self.drawn]
        return f"{self.name}({', '.join(parts)})"


def drawn_stage(name: str, params: Mapping[str, Any]) -> Any:
    """The stage ``name`` with ``params``: a :class:`DrawnStage` if any of them is a distribution
    (``{uniform = [lo, hi]}``, ...), else the stage itself."""
    from quadctl.stages.base import make_stage

    drawn = {k: d for k, d in ((k, distribution_of(v)) for k, v in params.items()) if d is not None}
    if not drawn:
        return make_stage(name, dict(params))
    fixed = tuple((k, v) for k, v in params.items() if k not in drawn)
    return DrawnStage(name, fixed, tuple(drawn.items()))


def draw_stages(pipeline: Sequence[Any], seed: int) -> tuple[list[Any], dict[str, float]]:
    """The pipeline with each :class:`DrawnStage` drawn for the flight of ``seed`` (module doc), and the
    drawn values by ``stage.parameter`` (a second stage of one name: ``stage[2].parameter``)."""
    out, draws, seen = [], {}, {}
    drawn = 0
    for stage in pipeline:
        if not isinstance(stage, DrawnStage):
            out.append(stage)
            continue
        made, values = stage.draw(np.random.default_rng([int(seed), DRAW_STREAM, drawn]))
        drawn += 1
        where = getattr(stage, "declared_at", None)
        if where is not None:
            object.__setattr__(made, "declared_at", where)
        seen[stage.name] = seen.get(stage.name, 0) + 1
        label = stage.name if seen[stage.name] == 1 else f"{stage.name}[{seen[stage.name]}]"
        draws.update({f"{label}.{parameter}": value for parameter, value in values.items()})
        out.append(made)
    return out, draws


__all__ = ["Distribution", "DrawnStage", "DISTRIBUTIONS", "DRAW_STREAM", "distribution_of", "drawn_stage", "draw_stages"]
