"""Start numba's CPU target without importing scipy.linalg (a fifth of a cold start).

When numba first compiles or loads a function, its CPU target imports its NumPy implementations, and
``numba.np.arraymath`` checks *at import* whether a BLAS is there by importing
``scipy.linalg.cython_blas`` — which imports all of ``scipy.linalg`` (~0.2 s), though no kernel of a
flight calls BLAS (no ``np.dot``, ``@`` or ``np.linalg`` in njit code). :func:`start_numba` starts the
target with a stand-in module under that one name, so the check passes as it would (numba still
checks scipy's integer width against its own through ``scipy.__config__``), then removes the stand-in:
numba imports the real module the first time it compiles something that calls BLAS, and anyone else
importing ``scipy.linalg`` gets the real one. Nothing compiled changes: the check only records that a
BLAS exists, which it does.
"""

from __future__ import annotations

import importlib.util
import sys
import types

_BLAS_MODULE = "scipy.linalg.cython_blas"
_started = False


def start_numba() -> None:
    """Start numba's CPU target now, once per process, without importing ``scipy.linalg`` (module doc).
    A no-op when it has started already, when scipy.linalg is loaded anyway, or without scipy (numba
    then finds no BLAS either way)."""
    global _started
    if _started:
        return
    _started = True
    if "numba.np.arraymath" in sys.modules or _BLAS_MODULE in sys.modules or importlib.util.find_spec("scipy") is None:
        return
    stand_in = types.ModuleType(_BLAS_MODULE, "stand-in while numba starts (quadctl.flight.jit)")
    sys.modules[_BLAS_MODULE] = stand_in
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    finally:
        if sys.modules.get(_BLAS_MODULE) is stand_in:
            del sys.modules[_BLAS_MODULE]


__all__ = ["start_numba"]
