"""quadctl's commands, one module each: its parser (``add_parser``) and its handler (``run``).

A command is a thin layer: it declares its own options, builds the flight from the shared options
(:mod:`quadctl.commands.options`, from :class:`quadctl.FlightSpec`'s fields), checks its outputs
before any work (:func:`quadctl.atomic.check_output`) and calls the library. ``quadctl.cli`` only
dispatches. A new command is a new module here, named in :data:`NAMES`.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: Every command, in the order ``quadctl --help`` lists them.
NAMES = ("list", "fly", "compare", "explain", "view", "reproduce", "montecarlo", "tune", "rank", "bench")


def command(name: str) -> ModuleType:
    """The module of command ``name`` (``add_parser(subparsers)`` and ``run(args) -> int``)."""
    return importlib.import_module(f"quadctl.commands.{name}")


__all__ = ["NAMES", "command"]
