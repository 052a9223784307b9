"""Scenarios: trajectories, disturbances and stages, by name. Users register their own."""

from __future__ import annotations

import os
from collections.abc import Callable

from quadctl.errors import ConfigError, UnknownNameError
from quadctl.registry import Registry
from quadctl.scenarios.files import is_scenario_path, load_scenario_file
from quadctl.scenarios.paper import scenario_1, scenario_2
from quadctl.scenarios.scenario import Scenario, scenario_from
from quadctl.scenarios.tuning import tuning_scenario, tuning_steps_scenario
from quadctl.trajectories.signals import Piece, PiecewiseSignal, Sinusoid, cosine

#: Scenario factories by name; installed packages add theirs through the entry-point group
#: ``quadctl.scenarios`` (target: a function returning a Scenario).
SCENARIOS: Registry[Callable[[], Scenario]] = Registry("scenario")


def register_scenario(name: str, factory: Callable[[], Scenario], *, replace: bool = True) -> Callable[[], Scenario]:
    """Make ``factory()`` flyable as ``fly(scenario=name)`` and ``--scenario name``."""
    if not callable(factory):
        raise ConfigError(f"scenario {name!r}: factory must be callable with no arguments, got {factory!r}")
    return SCENARIOS.register(name, factory, replace=replace)


register_scenario("1", scenario_1)
register_scenario("2", scenario_2)
register_scenario("tuning", tuning_scenario)  # the training scenarios of quadctl tune (neither paper scenario)
register_scenario("tuning-steps", tuning_steps_scenario)


def get_scenario(name: str | os.PathLike[str] | Scenario) -> Scenario:
    """A scenario by registry name ("1", "2", ...), a TOML file (a name ending in ".toml" or an
    existing file; see docs/scenario-files.md), or the Scenario itself."""
    if isinstance(name, Scenario):
        return name
    if isinstance(name, str) and name in SCENARIOS:
        scenario = SCENARIOS.get(name)()
        if not isinstance(scenario, Scenario):
            raise ConfigError(f"scenario {name!r}: its factory returned {type(scenario).__name__}, not a quadctl Scenario")
        return scenario
    if is_scenario_path(name):
        return load_scenario_file(name)
    raise UnknownNameError("scenario", str(name), SCENARIOS.names())


__all__ = [
    "SCENARIOS",
    "Scenario",
    "PiecewiseSignal",
    "Piece",
    "Sinusoid",
    "cosine",
    "get_scenario",
    "load_scenario_file",
    "register_scenario",
    "scenario_from",
]
