"""Command filter for the desired attitude: phi_d, theta_d of eq. (8) -> value, rate, acceleration.

Eqs. (54)/(60) need d(phi_d)/dt and d2(phi_d)/dt2, which the paper never says how to get. phi_d is a
staircase here (eq. (8) evaluated once per control step), so differencing it would turn each step
into a spike. A critically damped second-order filter
    x1' = x2,  x2' = wn^2 (u - x1) - 2 zeta wn x2,  acceleration = x2'
is discretized exactly for a zero-order-hold input (matrix exponential of the augmented system), so
it is the continuous filter driven by the staircase itself: unit DC gain, and on a ramp of slope s
its value lags by s (2 zeta / wn + dt / 2) (the dt/2 being the staircase's own lag). The rate and
acceleration handed out are their exact means over the coming hold interval, (x(t+dt) - x(t)) / dt:
on a ramp they converge to s and 0 exactly. (The instantaneous x2 and x2' at the sample, just after
the staircase's jump, are biased on a ramp by about -s (wn dt)^2 / 8 and +s wn^2 dt / 2.)
A forward-Euler filter would add a step-size-dependent bias to all three.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadctl.njit import njit

from quadctl.errors import require_positive


@dataclass(frozen=True)
class CommandFilterGains:
    natural_frequency: float = 40.0  # wn, rad/s: well above the attitude loop (phi = 15 rad/s, eq. (56))
    damping: float = 1.0  # zeta, critical

    def __post_init__(self) -> None:
        require_positive("natural_frequency", self.natural_frequency)
        require_positive("damping", self.damping)


def zoh_discretize(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretization x+ = Ad x + Bd u of x' = A x + B u with u held over dt."""
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a * dt
    aug[:n, n:] = b * dt
    e = _expm(aug)
    return e[:n, :n], e[:n, n:]


def _expm(x: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring a Taylor series (tiny matrices, done once)."""
    norm = float(np.max(np.sum(np.abs(x), axis=1)))
    squarings = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0.5 else 0
    y = x / (2.0**squarings)
    term = np.eye(x.shape[0])
    result = term.copy()
    for k in range(1, 20):
        term = term @ y / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


@njit(cache=True)
def command_filter_output(x1, x2, u, a11, a12, a21, a22, b1, b2, inv_dt):
    """(mean rate, mean acceleration) over the coming step from the filter state and this step's input."""
    rate = ((a11 - 1.0) * x1 + a12 * x2 + b1 * u) * inv_dt
    acceleration = (a21 * x1 + (a22 - 1.0) * x2 + b2 * u) * inv_dt
    return rate, acceleration


@njit(cache=True)
def command_filter_advance(x1, x2, u, a11, a12, a21, a22, b1, b2):
    """The filter state one step on (exact ZOH discretization)."""
    return a11 * x1 + a12 * x2 + b1 * u, a21 * x1 + a22 * x2 + b2 * u


def command_filter_coefficients(gains: CommandFilterGains, dt: float) -> tuple[float, ...]:
    """(a11, a12, a21, a22, b1, b2, 1/dt) of the discretized filter, the constants of the two functions above."""
    wn, zeta = gains.natural_frequency, gains.damping
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([[0.0], [wn * wn]])
    ad, bd = zoh_discretize(a, b, dt)
    return (*(float(v) for v in ad.ravel()), *(float(v) for v in bd.ravel()), 1.0 / dt)


class CommandFilter:
    """Second-order command filter on plain floats; starts at rest on its first input."""

    __slots__ = ("gains", "coefficients", "x1", "x2", "_started")

    def __init__(self, gains: CommandFilterGains, dt: float) -> None:
        self.gains = gains
        self.coefficients = command_filter_coefficients(gains, dt)
        self.reset()

    def reset(self) -> None:
        self.x1 = self.x2 = 0.0
        self._started = False

    def output(self, u: float) -> tuple[float, float, float]:
        """(value now, mean rate, mean acceleration over the coming step), given this step's input u
        (held until the next call)."""
        u = float(u)
        if not self._started:
            self.x1, self.x2, self._started = u, 0.0, True
        rate, acceleration = command_filter_output(self.x1, self.x2, u, *self.coefficients)
        return self.x1, rate, acceleration

    def advance(self, u: float) -> None:
        self.x1, self.x2 = command_filter_advance(self.x1, self.x2, float(u), *self.coefficients[:6])
