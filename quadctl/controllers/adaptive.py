"""Dead-zone adaptive laws, eqs. (33)/(34) (position) and (57)-(59) (attitude)."""

from __future__ import annotations

from quadctl.njit import njit


@njit(cache=True)
def dead_zone_adapt(value, sigma, regressor, rate, dead_zone, dt):
    """One forward-Euler step of dL_hat/dt = mu |sigma| w for |sigma| >= eps, else 0: eqs. (34), (57)-(59)."""
    a = abs(sigma)
    if a >= dead_zone:
        value += dt * rate * a * regressor
    return value


class DeadZoneAdaptiveGain:
    """L_hat with dL_hat/dt = mu |sigma| w  for |sigma| >= eps, else 0 (Remark 4).

    ``w`` is the regressor: 1 for eqs. (34)/(57), |v| for (58), |v_dot| for (59). Integrated with
    forward Euler at the control step; L_hat only grows, and stops growing inside the dead zone.
    """

    __slots__ = ("rate", "dead_zone", "initial", "value")

    def __init__(self, rate: float, dead_zone: float, initial: float = 0.0) -> None:
        self.rate = float(rate)
        self.dead_zone = float(dead_zone)
        self.initial = float(initial)
        self.value = self.initial

    def reset(self) -> None:
        self.value = self.initial

    def advance(self, sigma: float, regressor: float, dt: float) -> None:
        self.value = dead_zone_adapt(self.value, float(sigma), float(regressor), self.rate, self.dead_zone, float(dt))
