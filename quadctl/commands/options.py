"""The flight's options on every command line, declared once: from :class:`~quadctl.spec.FlightSpec`'s fields.

:func:`add_flight_options` adds, to any command's parser, the options of the spec fields it names
(their flag, help and type are the fields' own metadata), and the few options that build a field
from text (``--stage``, ``--gains``, ``--set``, ``--fault``, ``--record-signals``, ``--flight``).
Options that are not given are absent from the parsed arguments (``argparse.SUPPRESS``), so the spec's
own defaults apply. :func:`spec_from_args` builds the one spec from whatever was given: every bound
is then checked by the spec's constructor, the same way for every command.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from quadctl.errors import ConfigError, require

#: Options of every flight field the spec declares on the command line, in help order.
FLIGHT_FIELDS = ("controller", "scenario", "plant", "vehicle", "start", "seed", "inertia_variation", "mass_variation", "physics_dt", "control_dt", "duration",
                 "disturbance_scale", "record_every")  # fmt: skip
#: Options that build a field from text: (flag, the field, how it is given, help).
TEXT_OPTIONS = {
    "stages": (
        "--stage",
        "NAME:P=V,...",
        'add a registered stage with its parameters, e.g. torque-limit:channel="u4",limit=0.05,start=20 (repeatable; quadctl list)',
    ),
    "gains": ("--gains", "FILE.toml", "the controller's gains from a TOML file (fields to change; written by quadctl tune, or by --write-gains)"),
    "set_gains": ("--set", "NAME=VALUE", "set one gain, e.g. --set eta_position=[3,3,3] or --set loop.virtual_limits.ux_max=3 (repeatable, after --gains)"),
    "faults": ("--fault", "NAME", "inject a named fault case (quadctl list); selects the plant it needs"),
    "record_signals": ("--record-signals", "NAME,...", "keep only these controller signals (comma-separated; '' for none; default: all)"),
    "flight": ("--flight", "FILE.toml", "a flight file (quadctl.FlightSpec's fields as TOML keys); options given beside it change its fields"),
}
#: Which of the vehicle's paper scenarios a command flies unless told (--scenario).
DEFAULT_SCENARIO = {"fly": 0, "compare": 0, "explain": 0, "view": 1}


def add_flight_options(parser: argparse.ArgumentParser, fields: Iterable[str] = FLIGHT_FIELDS, text: Iterable[str] = ("stages", "gains", "set_gains"),
                       *, title: str = "the flight (quadctl.FlightSpec)", scenario_help: str | None = None) -> argparse._ArgumentGroup:  # fmt: skip
    """Add the options of ``fields`` (FlightSpec fields) and of ``text`` (keys of :data:`TEXT_OPTIONS`)
    to ``parser``, in one group; return the group."""
    from quadctl.spec import FlightSpec

    declared = {f.name: f for f in dataclasses.fields(FlightSpec)}
    group = parser.add_argument_group(title)
    for name in fields:
        cli = declared[name].metadata["cli"]
        help_ = scenario_help if name == "scenario" and scenario_help else cli["help"]
        extra = {k: cli[k] for k in ("type", "metavar") if k in cli}
        group.add_argument(cli["flag"], dest=name, default=argparse.SUPPRESS, help=help_, **extra)
    for name in text:
        flag, metavar, help_ = TEXT_OPTIONS[name]
        repeat = {"action": "append"} if name in ("stages", "set_gains") else {}
        kind = {"type": Path} if name in ("gains", "flight") else {}
        group.add_argument(flag, dest=f"{name}_text", default=argparse.SUPPRESS, metavar=metavar, help=help_, **repeat, **kind)
    return group


def given(args: argparse.Namespace) -> dict[str, Any]:
    """The flight fields given on the command line (plain fields only), by field name."""
    from quadctl.spec import FlightSpec

    return {f.name: getattr(args, f.name) for f in dataclasses.fields(FlightSpec) if hasattr(args, f.name)}


def spec_from_args(args: argparse.Namespace, command: str | None = None, **fixed: Any):  # noqa: ANN201  (FlightSpec)
    """The :class:`~quadctl.spec.FlightSpec` of a command's arguments: a ``--flight`` file's fields, then
    the options given, then ``fixed``; ``--scenario`` not given flies the vehicle's own paper scenario
    (:data:`DEFAULT_SCENARIO`), so ``--vehicle crazyflie`` flies the scaled flight. Every bound is
    checked here, before any work, by the spec."""
    from quadctl.spec import FlightSpec

    base: dict[str, Any] = {}
    flight_file = getattr(args, "flight_text", None)
    if flight_file is not None:
        base = _fields_of(FlightSpec.from_toml(flight_file))
    fields = {**base, **given(args), **fixed}
    controller = fields.get("controller", "ndob-afntsm")
    if "scenario" not in fields:
        from quadctl.vehicles import get_vehicle

        fields["scenario"] = get_vehicle(fields.get("vehicle", "paper")).scenarios[DEFAULT_SCENARIO.get(command or "", 0)]
    if getattr(args, "stages_text", None):
        from quadctl.stages import parse_stage

        fields["stages"] = (*fields.get("stages", ()), *(parse_stage(text) for text in args.stages_text))
    fault = getattr(args, "faults_text", None)
    if fault:
        from quadctl.faults import fault_case

        faults, plant = fault_case(fault)
        if "plant" in given(args) and args.plant != plant:
            raise ConfigError(
                f"--fault {fault} flies the {plant!r} plant (its faults act there), got --plant {args.plant}: drop --plant or give --plant {plant}"
            )
        fields.update(faults=(*fields.get("faults", ()), *faults), plant=plant)
    settings = gain_settings(args, controller) if isinstance(controller, str) else {}
    if settings:
        fields["set_gains"] = {**dict(fields.get("set_gains") or {}), **settings}
    signals = getattr(args, "record_signals_text", None)
    if signals is not None:
        fields["record_signals"] = tuple(name.strip() for name in signals.split(",") if name.strip())
    return FlightSpec(**fields)


def _fields_of(spec: Any) -> dict[str, Any]:
    return {f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)}


def gain_settings(args: argparse.Namespace, controller: str) -> dict[str, Any]:
    """``--gains FILE`` then ``--set NAME=VALUE``, as gain overrides (the spec checks every value)."""
    from quadctl.controllers import make_gains
    from quadctl.gains import load_gains_file, parse_settings

    gains_file = getattr(args, "gains_text", None)
    vehicle = getattr(args, "vehicle", None)  # a gains file names the vehicle it was tuned for
    settings = load_gains_file(gains_file, controller, make_gains(controller), vehicle=vehicle) if gains_file else {}
    settings.update(parse_settings(getattr(args, "set_gains_text", None) or []))
    return settings


def add_executor_options(parser: argparse.ArgumentParser) -> None:
    """``--scheduler`` and ``--workers``: where a command's many flights fly (:mod:`quadctl.executor`)."""
    parser.add_argument("--scheduler", default="threads", metavar="ADDRESS",
                        help='"threads" (threads of this process, the compiled flights flying at once; the default), "processes" (worker processes), '
                             '"local" (a local dask cluster of worker processes: the cluster extra), "serial", or a running cluster tcp://host:8786')  # fmt: skip
    parser.add_argument("--workers", type=int, default=None, help="threads or worker processes (default: every usable core)")


def controller_list(text: str, option: str = "--controllers") -> list[str]:
    """``text``'s controllers: comma-separated registered names, or ``all`` (every controller that loads,
    the paper's first, a plugin that fails to load left out with one warning). A name asked for must load."""
    from quadctl.controllers import CONTROLLERS
    from quadctl.reproduce import controllers_in_paper_order

    if text.strip() == "all":
        return controllers_in_paper_order()
    names = [n.strip() for n in text.split(",")]
    for name in names:
        CONTROLLERS.get(name)  # an unknown name: one line naming the registered ones; a plugin that fails: its error
    require(len(set(names)) == len(names), option, "each controller once", text)
    return names


def parse_size(text: str, option: str = "--size") -> tuple[int, int]:
    """``WIDTHxHEIGHT`` as two integers (each bounded by the command that uses them)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"{option} must be WIDTHxHEIGHT, got {text!r}") from None
    return w, h


__all__ = [
    "FLIGHT_FIELDS",
    "TEXT_OPTIONS",
    "DEFAULT_SCENARIO",
    "add_flight_options",
    "spec_from_args",
    "given",
    "gain_settings",
    "controller_list",
    "parse_size",
]
