"""The perturbation options of a Monte Carlo sweep: their flags, how their text is read, and the
:class:`~quadctl.montecarlo.sampling.Perturbations` and sample flights they give.

Nothing heavy is imported at module level (every command line builds its parser from here); the flight
code is imported when a sample flies.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from quadctl.errors import ConfigError, require

# the perturbation options of a sweep and of `montecarlo --sample` (besides --seed and --inertia-variation):
# (flag, dest, metavar, help); their default is None (= nominal), so `fly` can tell they were given
PERTURBATION_OPTIONS = (
    ("--mass-variation", "mass_variation", "W", "mass scaled by U(1-W, 1+W), W in [0, 1) (default 0)"),
    ("--disturbance-scale", "disturbance_scale", "LO:HI", "every disturbance times U(LO, HI), or one value (default 1)"),
    ("--disturbance-shift", "disturbance_shift", "LO:HI", "disturbance played as d(t + U(LO, HI)) s, e.g. 0:2pi (default 0)"),
    ("--start-offset", "start_offset", "M", "start position offset U(-M, M) m per axis (default 0)"),
    ("--attitude-offset", "attitude_offset", "A", "start roll/pitch/yaw offset U(-A, A) rad, A < pi/2 (default 0)"),
    (
        "--sensor-noise",
        "sensor_noise",
        "P,A,V,R",
        "noise std devs on the measured state: position m, attitude rad, velocity m/s, rate rad/s; "
        "4 values or name=value pairs, e.g. position=0.01,rate=0.002 (default none)",
    ),
    ("--noise-scale", "noise_scale", "LO:HI", "the sensor noise's std devs times U(LO, HI) per sample (default 1)"),
    ("--wind-speed", "wind_speed", "LO:HI", "horizontal mean wind U(LO, HI) m/s from a random direction (default 0: no wind)"),
    ("--turbulence", "turbulence", "LO:HI", "Dryden turbulence of intensity W20 = U(LO, HI) m/s (default 0; moderate is 15.4)"),
    ("--gust", "gust", "LO:HI", "a 1 - cosine gust of U(LO, HI) m/s, horizontal, random direction (default 0)"),
    ("--gust-time", "gust_time", "LO:HI", "the gust's start U(LO, HI) s (default 0)"),
    ("--wind-drag", "wind_drag", "K", "drag on the air-relative velocity, 1/s (default: the vehicle's, 0.01; a real frame ~0.25)"),
)


def add_perturbation_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    for flag, dest, metavar, help_ in PERTURBATION_OPTIONS:
        parser.add_argument(flag, dest=dest, default=None, metavar=metavar, help=help_)
    return parser


def parse_range(text: str | float, name: str = "range") -> tuple[float, float]:
    """ "LO:HI" or one value (a zero-width range); "pi" is allowed as a factor: "0:2pi"."""
    parts = str(text).split(":")
    require(len(parts) in (1, 2), name, '"LO:HI" or one value', text)
    values = tuple(_parse_number(s, name) for s in parts)
    return (values[0], values[0]) if len(values) == 1 else values  # type: ignore[return-value]


def _parse_number(text: str, name: str) -> float:
    s = text.strip().lower().replace(" ", "")
    factor = 1.0
    if s.endswith("pi"):
        factor, s = math.pi, s[:-2].rstrip("*")
        s = s or "1"
    try:
        return float(s) * factor
    except ValueError:
        raise ConfigError(f"{name} must be numbers, got {text!r}") from None


def parse_sensor_noise(text: str | None):
    """ "P,A,V,R" (4 std devs), "name=value,..." or "0" / "none" (no noise): a SensorNoise."""
    from quadctl.montecarlo.sampling import _sensor_noise
    from quadctl.runner import SensorNoise

    if text is None or str(text).strip() in ("", "0", "none"):
        return SensorNoise()
    items = [s.strip() for s in str(text).split(",") if s.strip()]
    if all("=" in s for s in items):
        return _sensor_noise({k.strip(): _parse_number(v, f"sensor_noise.{k.strip()}") for k, v in (s.split("=", 1) for s in items)})
    return _sensor_noise([_parse_number(s, "sensor_noise") for s in items])


def _option_number(args: argparse.Namespace, dest: str, default: float) -> float:
    value = getattr(args, dest, None)
    return default if value is None else _parse_number(str(value), dest)


def perturbations_from_args(args: argparse.Namespace):
    """The :class:`Perturbations` of parsed options (missing or None ones: nominal)."""
    from quadctl.montecarlo.sampling import Perturbations

    inertia = getattr(args, "inertia_variation", None)
    return Perturbations(
        inertia_variation=0.3 if inertia is None else inertia,
        mass_variation=_option_number(args, "mass_variation", 0.0),
        disturbance_scale=parse_range(getattr(args, "disturbance_scale", None) or "1", "disturbance_scale"),
        disturbance_time_shift=parse_range(getattr(args, "disturbance_shift", None) or "0", "disturbance_time_shift"),
        start_offset=_option_number(args, "start_offset", 0.0),
        attitude_offset=_option_number(args, "attitude_offset", 0.0),
        sensor_noise=parse_sensor_noise(getattr(args, "sensor_noise", None)),
        noise_scale=parse_range(getattr(args, "noise_scale", None) or "1", "noise_scale"),
        wind_speed=parse_range(getattr(args, "wind_speed", None) or "0", "wind_speed"),
        turbulence=parse_range(getattr(args, "turbulence", None) or "0", "turbulence"),
        gust=parse_range(getattr(args, "gust", None) or "0", "gust"),
        gust_time=parse_range(getattr(args, "gust_time", None) or "0", "gust_time"),
        wind_drag=None if getattr(args, "wind_drag", None) is None else _option_number(args, "wind_drag", 0.0),
    )


# --- quadctl fly --sample ------------------------------------------------------------------------------
def sample_flight(args: argparse.Namespace, kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """`quadctl montecarlo --sample ID`: the fly() keyword arguments of sample ID of the sweep with
    ``--seed`` and the perturbation options (``kwargs``: the plain flight's, whose seed and
    inertia_variation the sample replaces), and the sample's drawn values."""
    from quadctl.montecarlo.sampling import check_fly_options, draw_sample, index, sample_fly_arguments

    sample_id = index("--sample", args.sample)
    p = perturbations_from_args(args)
    drawn = draw_sample(p, args.seed, sample_id, kwargs.get("vehicle", "paper"))
    options = {k: v for k, v in kwargs.items() if k not in ("seed", "inertia_variation")}
    check_fly_options(options)
    return {**sample_fly_arguments(p, drawn), **options}, {"sample_id": sample_id, "seed": args.seed, **drawn}


def format_sample(sample: dict[str, Any]) -> str:
    s = sample
    return (
        f"  sample {s['sample_id']} of seed {s['seed']}: flight_seed {s['flight_seed']}, "
        f"m = {s['mass']:.4g} kg, J = ({s['J_xx']:.4g}, {s['J_yy']:.4g}, {s['J_zz']:.4g}) kg m^2, "
        f"disturbance x{s['disturbance_scale']:.4g} shifted {s['disturbance_time_shift']:.4g} s, "
        f"start offset ({s['start_dx']:.3g}, {s['start_dy']:.3g}, {s['start_dz']:.3g}) m"
    )
