"""Named slots in a float64 array: the one place an array layout is declared.

The compiled kernels keep a controller's internal state (and its folded gains) in flat float64 arrays,
because numba moves arrays across the Python boundary cheaply and objects not at all. A layout turns
a tuple of names into a NamedTuple of their indices: ``L = index_layout("Pid", ("integral_x", ...))``
gives ``L.integral_x == 0`` and ``len(L)`` the array size. numba reads a module-level layout as
compile-time constants, so ``mem[L.integral_x]`` costs what ``mem[0]`` does, and Python code
(``signal_names``, ``signals()``) reads the same names: no magic numbers on either side.
Per-axis names are declared consecutively (``sigma_x, sigma_y, sigma_z``) so that a loop over axes
may write ``mem[L.sigma_x + i]``.
"""

from __future__ import annotations

from collections import namedtuple
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np


def index_layout(typename: str, names: tuple[str, ...]) -> Any:
    """A NamedTuple instance whose field ``name`` holds the index of ``name`` in ``names``."""
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"layout {typename}: duplicate names {dup}")
    return namedtuple(typename, names)(*range(len(names)))


def names_of(layout: Any) -> tuple[str, ...]:
    return tuple(layout._fields)


def pack(layout: Any, values: dict[str, float]) -> np.ndarray:
    """The float64 array of ``layout`` filled from ``values`` by name (every name, and no other)."""
    import numpy as np

    names = names_of(layout)
    missing, extra = sorted(set(names) - set(values)), sorted(set(values) - set(names))
    if missing or extra:
        raise ValueError(f"layout {type(layout).__name__}: missing {missing}, unknown {extra}")
    return np.array([float(values[n]) for n in names], dtype=float)


def per_axis(prefix: str, axes: tuple[str, ...]) -> tuple[str, ...]:
    """("alpha_x", "alpha_y", "alpha_z") from ("alpha", ("x", "y", "z")): consecutive per-axis slots."""
    return tuple(f"{prefix}_{a}" for a in axes)


__all__ = ["index_layout", "names_of", "pack", "per_axis"]
