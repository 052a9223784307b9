"""Controllers: the paper's NDOB-AFNTSM and the baselines, all through one interface and registry.

Importing this package registers the built-ins, in :data:`BUILTIN_CONTROLLERS` order; users add theirs
with :func:`register` or an entry point of the group ``quadctl.controllers``.
"""

from __future__ import annotations

from quadctl.controllers.base import (
    CONTROLLERS,
    CompiledController,
    Controller,
    ControllerEntry,
    controller_entry,
    controller_names,
    make_controller,
    make_gains,
    register,
    shipped_gain_overrides,
    vehicle_gains,
)
from quadctl.controllers import ndob_afntsm, pid, ntsmc, tsmc, fgtsmc, cascade  # noqa: E402,F401  (register on import, in this order)

#: The controllers quadctl ships, in the order tables list them; tests that pin behaviour iterate over
#: these, not over the registry a user may have extended.
BUILTIN_CONTROLLERS = ("ndob-afntsm", "pid", "ntsmc", "tsmc", "fgtsmc")
CONTROLLERS.put_first(BUILTIN_CONTROLLERS)

__all__ = [
    "BUILTIN_CONTROLLERS",
    "CONTROLLERS",
    "CompiledController",
    "Controller",
    "ControllerEntry",
    "controller_entry",
    "controller_names",
    "make_controller",
    "make_gains",
    "register",
    "shipped_gain_overrides",
    "vehicle_gains",
]
