"""The sliding surfaces of eqs. (27) and (52) and of the baselines, as compiled functions.

Each surface is a pair of ``@njit`` functions (value, and the drift or equivalent term the laws
need) that the compiled controller kernels call; the frozen dataclasses hold the constants and
delegate to the same functions for Python callers.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

from quadctl.njit import njit

from quadctl.controllers.functions import sig


@njit(cache=True)
def fast_terminal_value(e, de, alpha, beta, power):
    """sigma = de + alpha e + beta sig(e)^r, eqs. (27)/(52)."""
    return de + alpha * e + beta * sig(e, power)


@njit(cache=True)
def fast_terminal_drift(e, de, alpha, beta_power, power_less_one):
    """d/dt of (alpha e + beta sig(e)^r) = alpha de + beta r |e|^(r-1) de, the terms of eqs. (28)/(53)."""
    return alpha * de + beta_power * abs(e) ** power_less_one * de


@njit(cache=True)
def nonsingular_terminal_value(e, de, beta, power):
    """sigma = e + (1/beta) sig(de)^r (Feng, Yu & Man 2002)."""
    return e + sig(de, power) / beta


@njit(cache=True)
def nonsingular_terminal_equivalent(de, gain, equivalent_power):
    """dde = -(beta / r) sig(de)^(2 - r): the error acceleration that holds the surface still."""
    return gain * sig(de, equivalent_power)


@njit(cache=True)
def _braking_position(e, beta, power, brake):
    """(g(e), g'(e)) of the braking nonsingular surface: g = e inside, where on sigma = 0 the speed
    (beta |e|)^(1/r) is below sqrt(2 a |e|); beyond, g = sign(e) (2 a |e|)^(r/2) / beta, so that on
    sigma = 0 the speed is sqrt(2 a |e|) (decelerating at a)."""
    mag = abs(e)
    if brake == math.inf or mag == 0.0:
        return e, 1.0
    capped = (2.0 * brake * mag) ** (0.5 * power) / beta
    if capped >= mag:
        return e, 1.0
    return (capped if e > 0.0 else -capped), 0.5 * power * capped / mag


@njit(cache=True)
def braking_nonsingular_value(e, de, beta, power, brake):
    """sigma = g(e) + (1/beta) sig(de)^r: :func:`nonsingular_terminal_value` with e replaced by the
    braking g(e) of :func:`_braking_position` (a = ``brake``, inf: the textbook surface)."""
    g, _ = _braking_position(e, beta, power, brake)
    return g + sig(de, power) / beta


@njit(cache=True)
def braking_nonsingular_equivalent(e, de, beta, power, gain, equivalent_power, brake):
    """dde = -(beta / r) g'(e) sig(de)^(2 - r): holds the braking nonsingular surface still."""
    _, slope = _braking_position(e, beta, power, brake)
    return gain * slope * sig(de, equivalent_power)


@njit(cache=True)
def terminal_value(e, de, beta, power):
    """sigma = de + beta sig(e)^r, r = q/p in (0, 1) (Zhihong Man & Yu 1994)."""
    return de + beta * sig(e, power)


@njit(cache=True)
def terminal_drift(e, de, beta_power, power_less_one, e_min):
    """d/dt of beta sig(e)^r = beta r |e|^(r-1) de, with |e| clamped below at e_min."""
    a = abs(e)
    return beta_power * (a if a > e_min else e_min) ** power_less_one * de


@njit(cache=True)
def braking_terminal_value(e, de, beta, power, brake):
    """sigma = de + sign(e) min(beta |e|^r, sqrt(2 a |e|)), a = ``brake`` (inf: :func:`terminal_value`).

    On sigma = 0 the approach speed is the terminal one near e = 0 and, beyond the radius where the
    two meet, the speed from which the acceleration a stops within |e| (v dv/d|e| = a on the cap)."""
    mag = abs(e)
    term = beta * mag**power
    cap = math.sqrt(2.0 * brake * mag) if brake < math.inf else math.inf
    speed = term if term <= cap else cap
    return de + (speed if e > 0.0 else -speed)


@njit(cache=True)
def braking_terminal_drift(e, de, beta, power, beta_power, power_less_one, e_min, brake):
    """d/dt of the braking surface's e-term: :func:`terminal_drift` where the terminal part holds,
    sqrt(a / (2 |e|)) de on the cap (value continuous at the joint, slope r s/|e| -> s/(2|e|))."""
    mag = abs(e)
    if brake < math.inf and math.sqrt(2.0 * brake * mag) < beta * mag**power:
        return math.sqrt(brake / (2.0 * mag)) * de
    return terminal_drift(e, de, beta_power, power_less_one, e_min)


@njit(cache=True)
def braking_terminal_surface(e, de, beta, power, beta_power, power_less_one, e_min, brake):
    """(sigma, drift) = (:func:`braking_terminal_value`, :func:`braking_terminal_drift`) with beta |e|^r
    and sqrt(2 a |e|) computed once (the kernels need both every step; the same operations on the same
    numbers, so the same bits)."""
    mag = abs(e)
    term = beta * mag**power
    cap = math.sqrt(2.0 * brake * mag) if brake < math.inf else math.inf
    speed = term if term <= cap else cap
    sigma = de + (speed if e > 0.0 else -speed)
    if brake < math.inf and cap < term:
        return sigma, math.sqrt(brake / (2.0 * mag)) * de
    return sigma, terminal_drift(e, de, beta_power, power_less_one, e_min)


@njit(cache=True)
def braking_nonsingular_surface(e, de, beta, power, gain, equivalent_power, brake):
    """(sigma, dde) = (:func:`braking_nonsingular_value`, :func:`braking_nonsingular_equivalent`) with
    g(e) and g'(e) computed once (same bits)."""
    g, slope = _braking_position(e, beta, power, brake)
    return g + sig(de, power) / beta, gain * slope * sig(de, equivalent_power)


class _PowerTerm:
    """The constants of the beta r |e|^(r-1) de term that the kernels take folded (derived, not stored)."""

    beta: float
    power: float

    @property
    def beta_power(self) -> float:
        return self.beta * self.power  # beta r

    @property
    def power_less_one(self) -> float:
        return self.power - 1.0  # r - 1


@dataclass(frozen=True)
class FastTerminalSurface(_PowerTerm):
    """sigma = de + alpha e + beta sign(e)|e|^r.

    eq. (27) (position, r = c_i in (1, 2)) and eq. (52) (attitude, r = p/q in (1, 2)). With r > 1 the
    derivative term beta r |e|^(r-1) de of eqs. (28)/(53) is finite at e = 0: no singularity.
    """

    alpha: float
    beta: float
    power: float

    def value(self, e: float, de: float) -> float:
        """sigma, eq. (27)/(52)."""
        return fast_terminal_value(float(e), float(de), self.alpha, self.beta, self.power)

    def drift(self, e: float, de: float) -> float:
        """d/dt of (alpha e + beta sig(e)^r) = alpha de + beta r |e|^(r-1) de, the terms of eqs. (28)/(53)."""
        return fast_terminal_drift(float(e), float(de), self.alpha, self.beta_power, self.power_less_one)


@dataclass(frozen=True)
class NonsingularTerminalSurface:
    """sigma = e + (1/beta) sign(de)|de|^r: the nonsingular terminal surface of Feng, Yu & Man (2002).

    r = p/q in (1, 2) (p, q odd). Holding dsigma/dt = 0 needs the error acceleration
        dde = -beta (1/r) sign(de)|de|^(2 - r),
    a power 2 - r in (0, 1) of de, finite everywhere: no singularity (Feng et al., eq. (9)). On the
    surface de = -sign(e)|beta e|^(1/r): e reaches 0 in finite time.
    """

    beta: float
    power: float

    @property
    def gain(self) -> float:
        return -self.beta / self.power  # -beta / r

    @property
    def equivalent_power(self) -> float:
        return 2.0 - self.power  # 2 - r

    def value(self, e: float, de: float) -> float:
        return nonsingular_terminal_value(float(e), float(de), self.beta, self.power)

    def equivalent(self, e: float, de: float) -> float:
        """The error acceleration that keeps sigma constant (the nominal part of the control)."""
        return nonsingular_terminal_equivalent(float(de), self.gain, self.equivalent_power)


@dataclass(frozen=True)
class TerminalSurface(_PowerTerm):
    """sigma = de + beta sign(e)|e|^r: the classic terminal surface (Zhihong Man & Yu 1994), r = q/p in (0, 1).

    Holding dsigma/dt = 0 needs dde = -beta r |e|^(r-1) de, which is singular: |e|^(r-1) -> inf as
    e -> 0 with de != 0 (the flaw Feng et al. 2002 removed). The guard evaluates |e|^(r-1) at
    max(|e|, e_min): below e_min the term is the finite damping beta r e_min^(r-1) de. It is the
    only departure from the textbook law; the surface value itself is exact. ``brake`` a < inf: the
    braking surface of TSMC's and FGTSMC's position axes (:func:`braking_terminal_value`).
    """

    beta: float
    power: float
    e_min: float
    brake: float = math.inf

    def value(self, e: float, de: float) -> float:
        return braking_terminal_value(float(e), float(de), self.beta, self.power, self.brake)

    def drift(self, e: float, de: float) -> float:
        """d/dt of the e-term: beta r |e|^(r-1) de with |e| clamped below at e_min (on the braking cap:
        sqrt(a / (2|e|)) de)."""
        return braking_terminal_drift(float(e), float(de), self.beta, self.power, self.beta_power, self.power_less_one, self.e_min, self.brake)

    def equivalent(self, e: float, de: float) -> float:
        """The error acceleration that keeps sigma constant (the nominal part of the control)."""
        return -self.drift(e, de)
