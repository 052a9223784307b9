"""What a controller exposes, by role: the typed spec metrics, figures and recordings read.

A controller declares its recorded signals as :class:`Signal` entries: a name (its column in the
flight record), and optionally a *role* from :data:`ROLES` with the axis it belongs to. Readers ask
for a role and an axis (``FlightResult.signal_for("desired_attitude", "phi")``), never for a name, so
a controller that calls its desired roll ``roll_cmd`` is read like one that calls it ``phi_d``, and a
quantity a controller does not provide is reported as not available (NaN in metrics, a panel left
out of a figure) — never a crash, never computed against zeros.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from quadctl.errors import ConfigError

POSITION_AXES = ("x", "y", "z")
ATTITUDE_AXES = ("phi", "theta", "psi")
INPUT_AXES = ("u1", "u2", "u3", "u4")

#: role -> (axes it may carry, what it is). Readers in quadctl use exactly these.
ROLES: dict[str, tuple[tuple[str, ...], str]] = {
    "desired_attitude": (ATTITUDE_AXES, "attitude the position loop asks for (eq. (8)), rad: the attitude ESI is measured against it"),
    "filtered_attitude": (ATTITUDE_AXES, "desired attitude after the command filter, rad"),
    "filtered_attitude_rate": (ATTITUDE_AXES, "its rate, rad/s"),
    "filtered_attitude_acceleration": (ATTITUDE_AXES, "its acceleration, rad/s^2"),
    "virtual_input_unsaturated": (POSITION_AXES, "U*_v before the virtual-input saturation (eq. (12)), m/s^2"),
    "virtual_input": (POSITION_AXES, "U_v after it (eq. (13)), m/s^2"),
    "unsaturated_command": (INPUT_AXES, "U*_i before the actuator saturation (eq. (76)): N, N m"),
    "disturbance_estimate": (POSITION_AXES + ATTITUDE_AXES, "observer estimate of d (eq. (18)): m/s^2, rad/s^2"),
    "saturation_error": (POSITION_AXES + ATTITUDE_AXES, "delta = U - U* (eq. (14))"),
    "saturation_compensation": (POSITION_AXES + ATTITUDE_AXES, "compensator state delta_hat (eq. (15))"),
    "adaptive_gain": (POSITION_AXES + ATTITUDE_AXES, "adaptive estimate (eqs. (34), (57)-(59)); ``index`` numbers several per axis"),
    "switching_gain": (POSITION_AXES + ATTITUDE_AXES, "switching gain K of a sliding-mode law"),
    "sliding_surface": (POSITION_AXES + ATTITUDE_AXES, "sliding variable sigma"),
    "integral": (POSITION_AXES + ATTITUDE_AXES, "integral of the tracking error"),
}


@dataclass(frozen=True)
class Signal:
    """One recorded controller signal. ``role`` None: shown and saved, read by no metric."""

    name: str
    role: str | None = None
    axis: str | None = None
    unit: str = ""
    index: int | None = None  # several signals of one role and axis (adaptive gains L_hat_phi0..2)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"signal name must be a non-empty string, got {self.name!r}")
        if self.role is None:
            return
        if self.role not in ROLES:
            raise ConfigError(f"signal {self.name!r}: unknown role {self.role!r}; valid: {', '.join(ROLES)}")
        axes = ROLES[self.role][0]
        if self.axis not in axes:
            raise ConfigError(f"signal {self.name!r}: role {self.role!r} needs an axis in {', '.join(axes)}, got {self.axis!r}")

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "role": self.role, "axis": self.axis, "unit": self.unit, "index": self.index}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Signal:
        return cls(str(d["name"]), d.get("role"), d.get("axis"), str(d.get("unit", "")), d.get("index"))


def per_axis_signals(prefix: str, role: str | None, axes: Iterable[str], unit: str = "", *, sep: str = "_") -> tuple[Signal, ...]:
    """Signal(f"{prefix}_{axis}", role, axis, unit) for each axis."""
    return tuple(Signal(f"{prefix}{sep}{a}", role, a, unit) for a in axes)


def check_spec(spec: tuple[Signal, ...], owner: str) -> None:
    """Names unique; no (role, axis, index) given twice."""
    names = Counter(s.name for s in spec)  # counted once (a controller is built for every flight)
    dup = sorted(n for n, c in names.items() if c > 1)
    if dup:
        raise ConfigError(f"{owner}: signal names {dup} appear more than once")
    keys = Counter((s.role, s.axis, s.index) for s in spec if s.role is not None)
    twice = sorted(str(k) for k, c in keys.items() if c > 1)
    if twice:
        raise ConfigError(f"{owner}: (role, axis, index) {twice} given to more than one signal")


def find(spec: tuple[Signal, ...], role: str, axis: str, index: int | None = None) -> int | None:
    """Column of the signal with that role and axis (and index), or None."""
    for i, s in enumerate(spec):
        if s.role == role and s.axis == axis and s.index == index:
            return i
    return None


__all__ = ["Signal", "ROLES", "per_axis_signals", "check_spec", "find", "POSITION_AXES", "ATTITUDE_AXES", "INPUT_AXES"]
