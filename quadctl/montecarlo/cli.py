"""``quadctl montecarlo`` and ``quadctl fly --sample``: options, parsing, the command.

Nothing heavy is imported at module level (the CLI builds its parser from here on every command);
the flight code, pandas and dask are imported when a command runs.
"""

from __future__ import annotations

import argparse
import math
import sys
import time as wallclock
from pathlib import Path
from typing import Any

from quadctl.errors import ConfigError, require

# the perturbation options a sweep and `fly --sample` share (besides --seed and --inertia-variation):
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
# the compact summary printed by `quadctl montecarlo` (the full one goes to summary.md)
PRINTED_METRICS = ("esi_x", "esi_y", "esi_z", "esi_phi", "esi_theta", "esi_psi", "max_position_error")


def add_perturbation_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    for flag, dest, metavar, help_ in PERTURBATION_OPTIONS:
        parser.add_argument(flag, dest=dest, default=None, metavar=metavar, help=help_)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``quadctl montecarlo``; :func:`montecarlo_main` runs them."""
    a = parser.add_argument
    from quadctl.commands.options import add_flight_options

    a("--controllers", default="ndob-afntsm", help="comma-separated registered names, or 'all' (default: ndob-afntsm)")
    a("--runs", type=int, default=100, help="samples per controller, ids 0..runs-1 (default: 100)")
    a("--seed", type=int, default=0, help="sweep seed; sample i draws from default_rng([seed, i]) (default: 0)")
    a("--inertia-variation", type=float, default=0.3, help="per-axis U(1-v, 1+v) of the moments of inertia (default: 0.3)")
    add_perturbation_arguments(parser)
    add_flight_options(parser, ("scenario", "plant", "vehicle", "start", "physics_dt", "control_dt"), text=(), title="every flight of the sweep (quadctl.FlightSpec)",
                       scenario_help="1, 2, a registered name, or a scenario .toml file (default: 1)")  # fmt: skip
    a("--sample", type=int, default=None, metavar="ID", help="fly sample ID of this sweep (its --seed and perturbations) alone and print its metrics")
    a("--scheduler", default="threads", metavar="ADDRESS",
      help='"threads" (threads of this process, the compiled flights flying at once; the default), "processes" (worker processes), '
           '"local" (a local dask cluster of worker processes), "serial", or tcp://host:8786')  # fmt: skip
    a("--workers", type=int, default=None, help="threads or worker processes (default: every usable core)")
    a("--out", default=None, metavar="DIR", help="output directory (default: results/montecarlo-s<scenario>-seed<seed>)")
    a("--no-resume", action="store_true", help="start over even if DIR holds finished flights")
    a("--no-progress", action="store_true", help="no progress bar")
    a("--no-plots", action="store_true", help="skip the PNG box plots")
    a("--json", action="store_true", help="with --sample: print the flight as one JSON object")
    a("--ci", default="t", choices=("t", "bootstrap"), help="confidence interval of the mean (default: t)")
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
    """`quadctl fly --sample ID`: the fly() keyword arguments of sample ID of the sweep with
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


# --- quadctl montecarlo --------------------------------------------------------------------------------
def _flight_options(opts: argparse.Namespace) -> dict[str, Any]:
    """The fly() options every flight of the sweep shares (those given, beside plant and start)."""
    options: dict[str, Any] = {"plant": getattr(opts, "plant", "mujoco"), "start": getattr(opts, "start", "origin")}
    if getattr(opts, "vehicle", "paper") != "paper":  # only then: the manifest of a paper-vehicle sweep stays as it was
        options["vehicle"] = opts.vehicle
    for name in ("physics_dt", "control_dt"):
        if getattr(opts, name, None) is not None:
            options[name] = getattr(opts, name)
    return options


def _controllers(text: str) -> str | list[str]:
    if text.strip() == "all":
        from quadctl.controllers import CONTROLLERS

        return CONTROLLERS.loaded_names()  # a plugin that fails to load: one warning, left out (named, it is an error)
    return text


def montecarlo_main(args: argparse.Namespace) -> int:
    """``quadctl montecarlo``: run the sweep, write results.{parquet,csv}, summary.{md,csv} and the
    plots into --out, print the summary. Missing attributes take the defaults of :func:`add_arguments`.

    Ctrl-C / SIGTERM: the flights finished so far stay in --out (the same command resumes); one line
    on stderr and exit code 130 / 143."""
    from quadctl.bounds import check_workers
    from quadctl.montecarlo.sweep import SweepInterrupted, run_montecarlo

    from quadctl.spec import FlightSpec

    defaults = vars(add_arguments(argparse.ArgumentParser(add_help=False)).parse_args([]))
    opts = argparse.Namespace(**{"scenario": "1", **defaults, **vars(args)})
    check_workers(opts.workers, "--workers")  # the bound every command's workers have, named as given
    perturbations = perturbations_from_args(opts)
    controllers = _controllers(opts.controllers)
    names = [n.strip() for n in controllers.split(",")] if isinstance(controllers, str) else controllers
    if opts.sample is not None:
        require(len(names) == 1, "--controllers", "one controller with --sample", opts.controllers)
    for name in names:  # every bound of a flight, as fly's, before the sweep (its seed is the sweep's own, checked by it)
        if name in _registered():
            FlightSpec(controller=name, scenario=opts.scenario, **_flight_options(opts))
    if opts.sample is not None:
        return _fly_sample(opts, controllers)
    from quadctl.extras import require_extra

    require_extra("pandas", "montecarlo", "quadctl montecarlo")  # the sweep's table
    if opts.scheduler not in (None, "threads", "serial"):  # the threads and serial sweeps need no dask
        require_extra("distributed", "cluster", f"--scheduler {opts.scheduler}")
    out = Path(opts.out) if opts.out else Path("results") / f"montecarlo-s{Path(str(opts.scenario)).stem}-seed{opts.seed}"
    began = wallclock.perf_counter()
    try:
        df = run_montecarlo(
            controllers,
            opts.scenario,
            opts.runs,
            opts.seed,
            perturbations,
            scheduler=opts.scheduler,
            out_dir=out,
            resume=False if opts.no_resume else None,
            progress=not opts.no_progress,
            n_workers=opts.workers,
            **_flight_options(opts),
        )
    except SweepInterrupted as stop:
        print(f"quadctl: interrupted; {stop.kept} finished flight(s) kept in {out}, run the same command again to resume", file=sys.stderr)
        return stop.exit_code
    wall = wallclock.perf_counter() - began
    return _report(df, out, wall, ci=opts.ci, plots=not opts.no_plots, vehicle=getattr(opts, "vehicle", "paper"))


def _registered() -> list[str]:
    from quadctl.controllers import controller_names

    return controller_names()


def _fly_sample(opts: argparse.Namespace, controllers: str | list[str]) -> int:
    """``quadctl montecarlo --sample ID``: that sample of the sweep, flown alone, its metrics and draws printed."""
    from quadctl import interrupts
    from quadctl.report import format_metrics_table, metrics_json
    from quadctl.runner import fly
    from quadctl.strict_json import dumps_strict

    names = [controllers] if isinstance(controllers, str) else controllers
    kwargs, sample = sample_flight(opts, {"scenario": opts.scenario, **_flight_options(opts)})
    with interrupts.dying():
        result = fly(names[0], **kwargs)
    sample.update(result.info.get("sensors", {}))  # the flown sensors, drawn from the flight's seed: as the sweep's row
    if getattr(opts, "json", False):
        print(dumps_strict({**metrics_json(result), "sample": sample}))
    else:
        print(format_metrics_table(result) + "\n" + format_sample(sample))
    return 0 if result.ok else 1


def _report(df, out: Path, wall: float, *, ci: str, plots: bool, vehicle: str = "paper") -> int:
    """The summary files and the printed summary first, with the law each controller flew; the
    figures (optional, the slow part) after."""
    from quadctl.controllers.laws import default_laws
    from quadctl.montecarlo.stats import plot_montecarlo, summarize, summary_markdown, summary_table
    from quadctl.montecarlo.store import atomic_write, record_outputs

    summary = summarize(df, ci=ci)
    record_outputs(out, [out / "summary.csv", out / "summary.md"])  # listed before they exist: a kill mid-write leaves them known
    atomic_write(out / "summary.csv", lambda tmp: summary.to_csv(tmp, index=False))
    laws = default_laws(sorted(df["controller"].unique()), vehicle=vehicle)
    text = summary_markdown(summary) + "\nLaws flown:\n\n" + "".join(f"* {line}\n" for line in laws)
    atomic_write(out / "summary.md", lambda tmp: tmp.write_text(text))
    print(summary_table(summary, metrics=PRINTED_METRICS, layout="wide").text())
    print("laws flown:\n  " + "\n  ".join(laws))
    counts = ", ".join(f"{k} {v}" for k, v in sorted(df["status"].value_counts().items()))
    executor = df.attrs.get("executor")
    flown = f" on {executor['workers']} {executor['scheduler']} worker(s) ({executor['reason']})" if executor else ""
    print(f"{len(df)} flights in {wall:.1f} s{flown} ({counts}); mean ± 95 % CI half-width over the ok flights; "
          f"every metric with medians and std in {out / 'summary.md'}, one row per flight in {out / 'results.parquet'}", flush=True)  # fmt: skip
    if plots:
        record_outputs(out, plot_montecarlo(df, out / "plots"))
    return 0
