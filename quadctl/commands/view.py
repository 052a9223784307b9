"""``quadctl view``: a flight live in dm_control's viewer."""

from __future__ import annotations

import argparse

from quadctl.commands.options import add_flight_options, spec_from_args
from quadctl.commands.options import parse_size

HELP = "fly a controller live in dm_control's viewer (space: run/pause, backspace: reset)"
EXAMPLES = """examples:
  quadctl view --scenario 2
  quadctl view --controller pid --vehicle crazyflie --size 1280x720
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("view", help=HELP, description=HELP + ". Needs a display.", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_flight_options(p, ("controller", "scenario", "plant", "vehicle", "start", "seed", "inertia_variation", "mass_variation", "physics_dt", "control_dt", "duration",
                           "disturbance_scale"), text=("flight", "stages", "gains", "set_gains"),
                       scenario_help="1, 2, a registered name, or a scenario .toml file (default: the vehicle's scenario 2: 2, or crazyflie-2)")  # fmt: skip
    p.add_argument("--size", default="1024x768", help="window WIDTHxHEIGHT, each in [64, 8192] (default 1024x768)")
    return p


def run(args: argparse.Namespace) -> int:
    from quadctl.env.viewer import check_display

    width, height = parse_size(args.size)
    spec = spec_from_args(args, "view")  # every bound, before the display is looked at
    if spec.plant not in ("mujoco", "mujoco-generalized"):
        from quadctl.errors import ConfigError

        raise ConfigError(f"--plant {spec.plant}: quadctl view flies the MuJoCo plants (mujoco, mujoco-generalized)")
    from quadctl.errors import require

    require(64 <= width <= 8192, "--size width", "in [64, 8192] pixels", width)
    require(64 <= height <= 8192, "--size height", "in [64, 8192] pixels", height)
    check_display()  # no display: one line and exit 2
    from quadctl.env.viewer import view

    view(spec, width=width, height=height)
    return 0
