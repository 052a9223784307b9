"""The Student t quantile for the confidence intervals of sweeps and rankings, without scipy.

A sweep's summary needs t_{p, n-1} a few times; importing scipy.special for it costs about half a
second of every ``quadctl montecarlo``. Here: the exact t distribution function for an integer
number of degrees of freedom (Abramowitz & Stegun 26.7.3/26.7.4, a finite series in theta =
atan(t / sqrt(nu))), inverted by a bracketed Newton iteration; above :data:`SERIES_DOF` degrees of
freedom the Cornish-Fisher expansion (A&S 26.7.5) to nu^-4, whose error there is below 1e-15.
tests/test_student.py holds it to scipy's ``stdtrit`` within 1e-12 (relative).
"""

from __future__ import annotations

import math
from statistics import NormalDist

from quadctl.errors import require

SERIES_DOF = 1000  # up to here the exact series (nu / 2 terms); beyond, Cornish-Fisher


def t_cdf(t: float, dof: int) -> float:
    """P(T <= t) for Student's t with an integer ``dof`` >= 1 (A&S 26.7.3 and 26.7.4)."""
    theta = math.atan(abs(t) / math.sqrt(dof))
    s, c = math.sin(theta), math.cos(theta)
    c2 = c * c
    if dof % 2 == 1:  # A = 2/pi [theta + sin theta (cos theta + 2/3 cos^3 theta + ... )], the bracket empty for nu = 1
        term, total = c, 0.0
        for k in range(1, (dof - 1) // 2 + 1):
            total += term
            term *= c2 * (2 * k) / (2 * k + 1)
        a = 2.0 / math.pi * (theta + s * total)
    else:  # A = sin theta [1 + 1/2 cos^2 theta + (1 3)/(2 4) cos^4 theta + ... ]
        term, total = 1.0, 0.0
        for k in range(1, dof // 2 + 1):
            total += term
            term *= c2 * (2 * k - 1) / (2 * k)
        a = s * total
    return 0.5 + 0.5 * a if t >= 0.0 else 0.5 - 0.5 * a


def _density(t: float, dof: int) -> float:
    log_norm = math.lgamma((dof + 1) / 2.0) - math.lgamma(dof / 2.0) - 0.5 * math.log(dof * math.pi)
    return math.exp(log_norm - (dof + 1) / 2.0 * math.log1p(t * t / dof))


def _cornish_fisher(p: float, dof: int) -> float:
    z = NormalDist().inv_cdf(p)
    z2 = z * z
    g1 = (z2 + 1.0) * z / 4.0
    g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0
    g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0
    g4 = ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0
    return z + (g1 + (g2 + (g3 + g4 / dof) / dof) / dof) / dof


def t_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of Student's t with ``dof`` degrees of freedom (an integer >= 1), 0 < p < 1."""
    require(isinstance(dof, int) and dof >= 1, "dof", "an integer >= 1", dof)
    require(0.0 < p < 1.0, "p", "in (0, 1)", p)
    if p < 0.5:
        return -t_quantile(1.0 - p, dof)
    if p == 0.5:
        return 0.0
    if dof == 1:
        return math.tan(math.pi * (p - 0.5))
    if dof == 2:
        return (2.0 * p - 1.0) / math.sqrt(2.0 * p * (1.0 - p))
    if dof > SERIES_DOF:
        return _cornish_fisher(p, dof)
    lo, hi = 0.0, math.tan(math.pi * (p - 0.5))  # t_p decreases with dof: the Cauchy quantile bounds it
    t = min(max(_cornish_fisher(p, dof), lo), hi)
    for _ in range(100):
        f = t_cdf(t, dof) - p
        if f > 0.0:
            hi = t
        else:
            lo = t
        step = f / _density(t, dof)
        nxt = t - step
        if not lo < nxt < hi:  # Newton left the bracket: bisect
            nxt = 0.5 * (lo + hi)
        if abs(nxt - t) <= 1e-15 * max(1.0, abs(t)):
            return nxt
        t = nxt
    return t


__all__ = ["t_cdf", "t_quantile"]
