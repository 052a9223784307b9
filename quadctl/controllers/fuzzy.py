"""The fuzzy gain scheduler of FGTSMC, written as data (Eltayeb et al. 2019; Yang & Yan 2016).

Two inputs, the sliding variable sigma and its rate dsigma/dt, each divided by a range and clipped to
[-1, 1]; one output, a switching-gain level in [0, 1] that the controller maps to [K_min, K_max].

* Membership functions: five triangles per input, NB NS ZO PS PB, peaks at -1, -0.5, 0, 0.5, 1 and feet
  at the neighbouring peaks (a uniform partition of unity: on [-1, 1] at most two sets fire and their
  degrees sum to 1).
* Rule base (``RULES``): the gain is large when the state moves away from the surface
  (sigma dsigma/dt > 0), medium when it sits off the surface, and small when it is already heading
  back fast (sigma dsigma/dt < 0: less gain, less overshoot and chattering) or sits on it. The table is
  point-symmetric, RULES[i][j] = RULES[4-i][4-j], so the gain is even in (sigma, dsigma/dt).
* Inference: the firing strength of rule (i, j) is the product mu_i(sigma) mu_j(dsigma); with singleton
  consequents (``OUTPUT_LEVELS``), the centroid defuzzification is the weighted average
  sum(w_ij y_ij) / sum(w_ij) (here sum(w_ij) = 1: the output is the bilinear interpolation of the table).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from quadctl.njit import njit

from quadctl.errors import ConfigError, require


@njit(cache=True)
def triangle_degree(x, left, peak, right):
    """Membership degree of x in the triangle 0 at ``left`` and ``right``, 1 at ``peak``."""
    if x <= left or x >= right:
        return 0.0
    if x <= peak:
        return (x - left) / (peak - left)
    return (right - x) / (right - peak)


@dataclass(frozen=True)
class Triangle:
    """Triangular membership function: 0 at ``left`` and ``right``, 1 at ``peak`` (left < peak < right)."""

    label: str
    left: float
    peak: float
    right: float

    def __post_init__(self) -> None:
        require(self.left < self.peak < self.right, f"membership function {self.label} feet/peak", "left < peak < right", (self.left, self.peak, self.right))

    def degree(self, x: float) -> float:
        return triangle_degree(float(x), self.left, self.peak, self.right)


INPUT_SETS: tuple[Triangle, ...] = (
    Triangle("NB", -1.5, -1.0, -0.5),
    Triangle("NS", -1.0, -0.5, 0.0),
    Triangle("ZO", -0.5, 0.0, 0.5),
    Triangle("PS", 0.0, 0.5, 1.0),
    Triangle("PB", 0.5, 1.0, 1.5),
)  # both inputs use the same sets, on the normalized, clipped value in [-1, 1]

#: Output singletons: fraction of the way from K_min to K_max.
OUTPUT_LEVELS: dict[str, float] = {"ZO": 0.0, "S": 0.25, "M": 0.5, "B": 0.75, "VB": 1.0}

#: RULES[i][j]: the output label when sigma is INPUT_SETS[i] and dsigma/dt is INPUT_SETS[j].
RULES: tuple[tuple[str, ...], ...] = (
    # dsigma:  NB    NS    ZO    PS    PB
    ("VB", "VB", "B", "M", "S"),  # sigma NB
    ("VB", "B", "M", "S", "ZO"),  # sigma NS
    ("M", "S", "ZO", "S", "M"),  # sigma ZO
    ("ZO", "S", "M", "B", "VB"),  # sigma PS
    ("S", "M", "B", "VB", "VB"),  # sigma PB
)


@dataclass(frozen=True)
class FuzzySystem:
    """Membership functions, rule base and output levels: the whole scheduler as values."""

    sets: tuple[Triangle, ...] = INPUT_SETS
    rules: tuple[tuple[str, ...], ...] = RULES
    levels: tuple[tuple[str, float], ...] = tuple(OUTPUT_LEVELS.items())

    def __post_init__(self) -> None:
        n = len(self.sets)
        require(len(self.rules) == n and all(len(row) == n for row in self.rules), "rules", f"a {n}x{n} table", [len(r) for r in self.rules])
        labels = dict(self.levels)
        for row in self.rules:
            for label in row:
                if label not in labels:
                    raise ConfigError(f"rule output {label!r} is not an output level; valid: {', '.join(labels)}")

    def consequents(self) -> tuple[tuple[float, ...], ...]:
        """The rule table with each label replaced by its output level."""
        labels = dict(self.levels)
        return tuple(tuple(labels[label] for label in row) for row in self.rules)


class FuzzyInference(NamedTuple):
    """The scheduler's output and every rule's firing strength, firing[i][j] for (sigma set i, dsigma set j)."""

    output: float
    firing: tuple[tuple[float, ...], ...]


@njit(cache=True)
def clip_unit(x):
    return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)


def infer(system: FuzzySystem, sigma: float, dsigma: float) -> FuzzyInference:
    """Product inference and weighted-average (singleton centroid) defuzzification on normalized inputs.

    ``sigma`` and ``dsigma`` are already divided by their ranges; they are clipped to [-1, 1] here.
    """
    x1, x2 = clip_unit(sigma), clip_unit(dsigma)
    m1 = [s.degree(x1) for s in system.sets]
    m2 = [s.degree(x2) for s in system.sets]
    firing = tuple(tuple(a * b for b in m2) for a in m1)
    total = weighted = 0.0
    for w_row, y_row in zip(firing, system.consequents()):
        for w, y in zip(w_row, y_row):
            total += w
            weighted += w * y
    return FuzzyInference(weighted / total if total > 0.0 else 0.0, firing)


@njit(cache=True)
def fuzzy_level(sigma, dsigma, sets, table, n):
    """The hot-loop form of :func:`infer` (same numbers): output level in [0, 1] from (sigma, dsigma).
    ``sets`` holds (left, peak, right) of the n input sets one after another, ``table`` the n x n
    consequents row by row (sigma set i, dsigma set j). Only the sets whose open support holds an input
    are evaluated (with ``INPUT_SETS`` at most two per input, so at most four rules), in the order
    :func:`infer` sums them.
    """
    return fuzzy_level_in(sigma, dsigma, sets, 0, table, 0, n)


@njit(cache=True)
def fuzzy_level_in(sigma, dsigma, sets, at, table, table_at, n):
    """:func:`fuzzy_level` with the sets at ``sets[at:]`` and the table at ``table[table_at:]`` (the
    kernels read both out of their parameter array in place). The dsigma sets that fire and their
    degrees do not depend on the sigma set: up to two (all that a partition like ``INPUT_SETS`` fires)
    are found once, before the sigma sets; with more, each sigma set evaluates them again. Either way
    the rules are summed in :func:`infer`'s order, with the same products."""
    x1, x2 = clip_unit(sigma), clip_unit(dsigma)
    j1 = j2 = -1
    d1 = d2 = 0.0
    more = False
    for j in range(n):
        left2, peak2, right2 = sets[at + 3 * j], sets[at + 3 * j + 1], sets[at + 3 * j + 2]
        if left2 < x2 < right2:
            m2 = triangle_degree(x2, left2, peak2, right2)
            if m2 != 0.0:
                if j1 < 0:
                    j1, d1 = j, m2
                elif j2 < 0:
                    j2, d2 = j, m2
                else:
                    more = True
    total = weighted = 0.0
    for i in range(n):
        left, peak, right = sets[at + 3 * i], sets[at + 3 * i + 1], sets[at + 3 * i + 2]
        if left < x1 < right:
            m1 = triangle_degree(x1, left, peak, right)
            if m1 != 0.0:
                if not more:
                    if j1 >= 0:
                        w = m1 * d1
                        total += w
                        weighted += w * table[table_at + i * n + j1]
                    if j2 >= 0:
                        w = m1 * d2
                        total += w
                        weighted += w * table[table_at + i * n + j2]
                    continue
                for j in range(n):
                    left2, peak2, right2 = sets[at + 3 * j], sets[at + 3 * j + 1], sets[at + 3 * j + 2]
                    if left2 < x2 < right2:
                        m2 = triangle_degree(x2, left2, peak2, right2)
                        if m2 != 0.0:
                            w = m1 * m2
                            total += w
                            weighted += w * table[table_at + i * n + j]
    return weighted / total if total > 0.0 else 0.0


@njit(cache=True)
def backward_rate(sigma, previous, started, inv_dt):
    """dsigma/dt as the backward difference over the control step; 0 before the first step."""
    return (sigma - previous) * inv_dt if started != 0.0 else 0.0


@njit(cache=True)
def fuzzy_scheduled_gain(sigma, rate, k_min, span, inv_sigma, inv_dsigma, sets, table, n):
    """K = K_min + (K_max - K_min) level(sigma / sigma_range, dsigma / dsigma_range) (FGTSMC's switching gain)."""
    return k_min + span * fuzzy_level(sigma * inv_sigma, rate * inv_dsigma, sets, table, n)


@njit(cache=True)
def fuzzy_scheduled_gain_in(sigma, rate, k_min, span, inv_sigma, inv_dsigma, p, at, n):
    """:func:`fuzzy_scheduled_gain` with the sets at ``p[at:]`` and the table right after them."""
    return k_min + span * fuzzy_level_in(sigma * inv_sigma, rate * inv_dsigma, p, at, p, at + 3 * n, n)


class FuzzyScheduler:
    """:func:`fuzzy_level` for one :class:`FuzzySystem`, its sets and table packed as the kernels take them.

    ``infer`` is the textbook form it is tested against.
    """

    __slots__ = ("system", "sets", "table", "n")

    def __init__(self, system: FuzzySystem) -> None:
        self.system = system
        self.n = len(system.sets)
        self.sets = np.array([(s.left, s.peak, s.right) for s in system.sets], dtype=float).ravel()
        self.table = np.array(system.consequents(), dtype=float).ravel()

    def level(self, sigma: float, dsigma: float) -> float:
        return fuzzy_level(float(sigma), float(dsigma), self.sets, self.table, self.n)


__all__ = ["FuzzyInference", "FuzzyScheduler", "FuzzySystem", "INPUT_SETS", "OUTPUT_LEVELS", "RULES", "Triangle", "infer"]
