"""What a study searches: knobs on a controller's gains, derived from its gains dataclass or declared.

A :class:`Knob` is a log-uniform factor in [``low``, ``high``] on a gains field's centre value (a
number, or a tuple whose entries all scale together, keeping the default's per-axis ratios). The
centre is the dataclass default, times the flown vehicle's inertia over the paper's per axis where the
knob says ``per_inertia`` (gains in N m per unit: the PID attitude loop), so one space serves every
vehicle. :func:`space_for` takes, in order: the gains class's own ``tuning_space`` (a class attribute,
a tuple of Knobs: how a user's controller declares its ranges), a registered space (:data:`SPACES`,
the built-ins'), else :func:`derive_space`: every positive float field (or tuple of them) at the top
level of the dataclass, two decades around its default.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from quadctl.errors import ConfigError, require
from quadctl.registry import Registry

SIGNIFICANT_DIGITS = 7  # gains written to a file: 7 significant digits, read back exactly


@dataclasses.dataclass(frozen=True)
class Knob:
    path: str  # a gains field, dotted for nested dataclasses
    low: float = 0.1  # factor on the centre
    high: float = 10.0
    per_inertia: bool = False  # centre scaled by J_vehicle / J_paper per axis (a 3-tuple field in N m per unit)

    def __post_init__(self) -> None:
        require(0.0 < self.low < self.high and math.isfinite(self.high), f"knob {self.path!r} range", "0 < low < high, finite", (self.low, self.high))

    @property
    def name(self) -> str:  # the Optuna parameter: the factor on the centre
        return f"{self.path}:factor"


SearchSpace = tuple[Knob, ...]
SPACES: Registry[SearchSpace] = Registry("tuning space")


def register_space(controller: str, knobs: SearchSpace, *, replace: bool = True) -> SearchSpace:
    require(len(knobs) >= 1, f"tuning space of {controller!r}", "at least one knob", knobs)
    return SPACES.register(controller, tuple(knobs), replace=replace)


def derive_space(gains_type: type) -> SearchSpace:
    """Every top-level field whose default is a positive float or a tuple of positive floats, factor
    in [0.1, 10] (integers, strings, booleans, zeros and nested groups are left as they are)."""
    defaults = gains_type()
    knobs = []
    for f in dataclasses.fields(defaults):
        v = getattr(defaults, f.name)
        values = v if isinstance(v, tuple) else (v,)
        if values and all(isinstance(x, float) and not isinstance(x, bool) and x > 0.0 and math.isfinite(x) for x in values):
            knobs.append(Knob(f.name))
    if not knobs:
        raise ConfigError(f"{gains_type.__name__} has no positive float gains to tune; declare a tuning_space (quadctl.tuning.space)")
    return tuple(knobs)


def space_for(controller: str) -> SearchSpace:
    """The search space of a registered controller (see the module docstring for the order)."""
    from quadctl.controllers import controller_entry

    return space_of(controller, controller_entry(controller).gains_type)


def space_of(controller: str, gains_type: type) -> SearchSpace:
    """The space of ``controller`` whose gains are ``gains_type``: declared, registered, or derived."""
    declared = getattr(gains_type, "tuning_space", None)
    if declared is not None:
        return tuple(declared)
    if controller in SPACES:
        return SPACES.get(controller)
    return derive_space(gains_type)


def round_significant(x: float, digits: int = SIGNIFICANT_DIGITS) -> float:
    return float(f"{x:.{digits - 1}e}")


def overrides_from_factors(controller: str, knobs: SearchSpace, factors: Mapping[str, float], vehicle: str) -> dict[str, Any]:
    """The dotted gain overrides of one point of the space (``factors`` by knob name) for ``vehicle``."""
    from quadctl.controllers import controller_entry

    defaults = controller_entry(controller).gains_type()
    ratio = _inertia_ratio(vehicle) if any(k.per_inertia for k in knobs) else (1.0, 1.0, 1.0)
    out: dict[str, Any] = {}
    for knob in knobs:
        centre = _field(defaults, knob.path)
        f = float(factors[knob.name])
        if isinstance(centre, tuple):
            scale = ratio if knob.per_inertia else (1.0,) * len(centre)
            require(len(scale) == len(centre), f"knob {knob.path!r}", "per_inertia on a 3-tuple", centre)
            out[knob.path] = tuple(round_significant(c * s * f) for c, s in zip(centre, scale))
        else:
            require(not knob.per_inertia, f"knob {knob.path!r}", "per_inertia on a 3-tuple", centre)
            out[knob.path] = round_significant(float(centre) * f)
    return out


def _field(obj: Any, path: str) -> Any:
    for part in path.split("."):
        if not hasattr(obj, part):
            raise ConfigError(f"knob {path!r}: no gains field {part!r} in {type(obj).__name__}")
        obj = getattr(obj, part)
    return obj


def _inertia_ratio(vehicle: str) -> tuple[float, float, float]:
    from quadctl.runner import nominal_params

    ours, paper = nominal_params(vehicle).inertia, nominal_params("paper").inertia
    return tuple(a / b for a, b in zip(ours, paper))


# The built-ins: the gains that set each law's bandwidth and robustness, 5 to 7 per controller, two
# decades around the default (PID's attitude gains in N m per unit scale with the vehicle's inertia).
# Every sliding-mode law's switching is tanh(sigma / boundary_layer), and the layer's width decides how
# much it chatters, which the guard judges: it is searched for all four, the same knob for each
# (docs/tuning.md: without it NDOB-AFNTSM found 5 feasible candidates of 96 on the Crazyflie, the best
# at ESI 46.5). NDOB-AFNTSM's observer bandwidth (epsilon of eq. (24)) is its disturbance estimate's.
register_space("pid", (Knob("kp_position"), Knob("ki_position", 0.01, 10.0), Knob("kd_position"),
                       Knob("kp_attitude", per_inertia=True), Knob("ki_attitude", 0.01, 10.0, per_inertia=True), Knob("kd_attitude", per_inertia=True)))  # fmt: skip
for _name, _k in (("ntsmc", "k"), ("tsmc", "k"), ("fgtsmc", "k_max")):
    register_space(_name, (Knob("beta_position"), Knob("beta_attitude"), Knob(f"{_k}_position"), Knob(f"{_k}_attitude"), Knob("boundary_layer")))
register_space("ndob-afntsm", (Knob("alpha_position"), Knob("eta_position"), Knob("alpha_attitude"), Knob("varphi"), Knob("eta_attitude"),
                               Knob("boundary_layer"), Knob("observer_bandwidth", 0.2, 10.0)))  # fmt: skip
