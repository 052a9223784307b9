"""Scalar functions the sliding-mode laws share, compiled (numba) because every control step calls them.

Each is an ``@njit`` function: the compiled kernels call it inside their own machine code, and Python
callers (tests, the classes' methods) call the very same function through numba's dispatcher.
"""

from __future__ import annotations

import math

from quadctl.njit import njit

from quadctl.errors import UnknownNameError


@njit(cache=True)
def sig(x, r):
    """sign(x)|x|^r: the real fractional power of eqs. (27), (52), (55) for negative x too."""
    if x > 0.0:
        return x**r
    if x < 0.0:
        return -((-x) ** r)
    return 0.0


@njit(cache=True)
def sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
def saturate(u, limit):
    """sats(u) of eq. (13): clip to [-limit, limit]."""
    return limit if u > limit else (-limit if u < -limit else u)


@njit(cache=True)
def clip(u, low, high):
    return low if u < low else (high if u > high else u)


@njit(cache=True)
def braking_error(e, k, a_max):
    """The error a proportional term sees so that kp e_b = -kd v(e), with v the velocity demand -k e
    (k = kp/kd) capped at the speed sqrt(2 a_max (|e| - d/2)) from which a_max stops within |e|
    beyond d = a_max / k^2 (value and slope continuous at d). a_max = inf leaves e unchanged.
    Used by PID's position loop and by the acceleration-limited command filter (filters.py)."""
    d = a_max / (k * k)
    magnitude = abs(e)
    if magnitude <= d:
        return e
    shaped = math.sqrt(2.0 * a_max * (magnitude - 0.5 * d)) / k
    return shaped if e > 0.0 else -shaped


@njit(cache=True)
def switching(s, smooth, inv_width):
    """sign(sigma) of eqs. (31)/(32) and (56), or tanh(sigma / width) when ``smooth`` (1.0) is set."""
    if smooth != 0.0:
        return math.tanh(s * inv_width)
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


class Switching:
    """The discontinuous sign(sigma) of eqs. (31)/(32) and (56), or its smooth tanh(sigma/width).

    The paper flies sign(.) in its laws but remarks (Scenario 1) that tanh(.) smooths the inputs; the
    choice is a gain (``switching``) with ``boundary_layer`` the tanh width (1 = the paper's tanh(sigma)).
    ``smooth`` and ``inv_width`` are what the compiled kernels receive of it (:func:`switching`).
    """

    __slots__ = ("kind", "width", "inv_width", "smooth")

    KINDS = ("sign", "tanh")

    def __init__(self, kind: str = "tanh", boundary_layer: float = 1.0) -> None:
        if kind not in self.KINDS:
            raise UnknownNameError("switching function", kind, self.KINDS)
        self.kind = kind
        self.width = float(boundary_layer)
        self.inv_width = 1.0 / self.width
        self.smooth = 1.0 if kind == "tanh" else 0.0

    def __call__(self, s: float) -> float:
        return switching(float(s), self.smooth, self.inv_width)
