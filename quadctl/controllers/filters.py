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

Acceleration limit (optional, ``acceleration_limit`` a, rad/s^2; inf: the linear filter above). The same
filter written as a velocity loop, x2' = 2 zeta wn (v_d - x2) with v_d = (wn / 2 zeta) (u - x1), is the
linear one; the limited filter caps its acceleration at a and its velocity demand at the speed from
which a stops within the remaining error (:func:`~quadctl.controllers.functions.braking_error`):
    x2' = sat_a(2 zeta wn (v_d - x2)),  v_d = k e_b(u - x1, k, a),  k = wn / (2 zeta),
so the filtered command (value, rate, acceleration) is one the attitude loop can follow with an
acceleration of at most a, and it does not overshoot a step. Where |u - x1| <= a / k^2 and the linear
step's mean acceleration is within a, the step is the exact linear one (to rounding; a = inf: bit for bit); elsewhere the
velocity loop is stepped exactly toward v_d with the mean acceleration clipped to a, and x1 moves at
constant acceleration over the step.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from quadctl.njit import njit

from quadctl.controllers.functions import braking_error, saturate
from quadctl.errors import require, require_positive


@dataclass(frozen=True)
class CommandFilterGains:
    natural_frequency: float = 40.0  # wn, rad/s: well above the attitude loop (phi = 15 rad/s, eq. (56))
    damping: float = 1.0  # zeta, critical
    acceleration_limit: float = math.inf  # a, rad/s^2: the limited filter (module docstring); inf: linear

    def __post_init__(self) -> None:
        require_positive("natural_frequency", self.natural_frequency)
        require_positive("damping", self.damping)
        require_acceleration_limit(self.acceleration_limit)


def require_acceleration_limit(value: float) -> None:
    """A positive number of rad/s^2, or inf (no limit)."""
    require(isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0.0 and not math.isnan(value),
            "acceleration_limit", "> 0 rad/s^2 (inf: no limit)", value)  # fmt: skip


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
def limited_filter_output(x1, x2, u, a11, a12, a21, a22, b1, b2, inv_dt, a_max, k, decay):
    """(mean rate, mean acceleration) over the coming step of the acceleration-limited filter (module
    docstring); ``k`` = wn / (2 zeta), ``decay`` = exp(-2 zeta wn dt). a_max = inf: the linear filter."""
    rate, acceleration = command_filter_output(x1, x2, u, a11, a12, a21, a22, b1, b2, inv_dt)
    e = u - x1
    if abs(acceleration) <= a_max and abs(e) * k * k <= a_max:
        return rate, acceleration
    v_d = k * braking_error(e, k, a_max)
    acceleration = saturate((v_d + (x2 - v_d) * decay - x2) * inv_dt, a_max)  # the velocity loop's exact mean over the step
    return x2 + 0.5 * acceleration / inv_dt, acceleration


@njit(cache=True)
def command_filter_advance(x1, x2, u, a11, a12, a21, a22, b1, b2):
    """The filter state one step on (exact ZOH discretization)."""
    return a11 * x1 + a12 * x2 + b1 * u, a21 * x1 + a22 * x2 + b2 * u


@njit(cache=True)
def limited_filter_advance(x1, x2, u, a11, a12, a21, a22, b1, b2, a_max, rate, acceleration, dt):
    """The filter state one step on: the exact ZOH step for the linear filter (a_max = inf), else the
    step its :func:`limited_filter_output` handed out (constant mean ``rate`` and ``acceleration``)."""
    if a_max == math.inf:
        return command_filter_advance(x1, x2, u, a11, a12, a21, a22, b1, b2)
    return x1 + rate * dt, x2 + acceleration * dt


@functools.lru_cache(maxsize=64)
def command_filter_coefficients(gains: CommandFilterGains, dt: float) -> tuple[float, ...]:
    """(a11, a12, a21, a22, b1, b2, 1/dt) of the discretized filter, the constants of the two functions
    above (kept for the last few (gains, dt): every flight of a sweep builds its controller with them)."""
    wn, zeta = gains.natural_frequency, gains.damping
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([[0.0], [wn * wn]])
    ad, bd = zoh_discretize(a, b, dt)
    return (*(float(v) for v in ad.ravel()), *(float(v) for v in bd.ravel()), 1.0 / dt)


def limited_filter_constants(gains: CommandFilterGains, dt: float) -> tuple[float, float]:
    """(k, decay) = (wn / (2 zeta), exp(-2 zeta wn dt)) of the limited filter's velocity loop."""
    wn, zeta = gains.natural_frequency, gains.damping
    return wn / (2.0 * zeta), math.exp(-2.0 * zeta * wn * dt)


class CommandFilter:
    """Second-order command filter on plain floats; starts at rest on its first input.

    ``acceleration_limit`` (rad/s^2) overrides the gains' (the controllers derive theirs from the vehicle)."""

    __slots__ = ("gains", "coefficients", "x1", "x2", "_started", "a_max", "limited", "_rate", "_acc", "dt")

    def __init__(self, gains: CommandFilterGains, dt: float, acceleration_limit: float | None = None) -> None:
        self.gains = gains
        self.dt = float(dt)
        self.coefficients = command_filter_coefficients(gains, dt)
        self.a_max = float(gains.acceleration_limit if acceleration_limit is None else acceleration_limit)
        require_acceleration_limit(self.a_max)
        self.limited = (*limited_filter_constants(gains, dt),)
        self.reset()

    def reset(self) -> None:
        self.x1 = self.x2 = 0.0
        self._started = False
        self._rate = self._acc = 0.0

    def output(self, u: float) -> tuple[float, float, float]:
        """(value now, mean rate, mean acceleration over the coming step), given this step's input u
        (held until the next call)."""
        u = float(u)
        if not self._started:
            self.x1, self.x2, self._started = u, 0.0, True
        rate, acceleration = limited_filter_output(self.x1, self.x2, u, *self.coefficients, self.a_max, *self.limited)
        self._rate, self._acc = rate, acceleration
        return self.x1, rate, acceleration

    def advance(self, u: float) -> None:
        """One step on, driven by the input of the last :meth:`output` call (u, as the kernels)."""
        self.x1, self.x2 = limited_filter_advance(self.x1, self.x2, float(u), *self.coefficients[:6], self.a_max, self._rate, self._acc, self.dt)
