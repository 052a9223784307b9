"""``quadctl montecarlo``: controllers over random vehicles, disturbances and starts; the summary."""

from __future__ import annotations

import argparse
import sys
import time as wallclock
from pathlib import Path
from typing import Any

from quadctl.commands.options import add_executor_options, add_flight_options, controller_list
from quadctl.errors import require
from quadctl.montecarlo.options import add_perturbation_arguments, format_sample, perturbations_from_args, sample_flight

HELP = "fly controllers over random vehicles, disturbances and starts (threads by default, or Dask); print the summary"
EXAMPLES = """examples:
  quadctl montecarlo --scenario 1 --runs 100 --out results/mc
  quadctl montecarlo --controllers all --scenario 2 --runs 20 --wind-speed 0:3 --out results/mc-wind
  quadctl montecarlo --scenario 1 --runs 100 --sample 7 --out results/mc    # sample 7 alone
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("montecarlo", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    return p


def run(args: argparse.Namespace) -> int:
    return montecarlo_main(args)


# the compact summary printed by `quadctl montecarlo` (the full one goes to summary.md)
PRINTED_METRICS = ("esi_x", "esi_y", "esi_z", "esi_phi", "esi_theta", "esi_psi", "max_position_error")


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``quadctl montecarlo``; :func:`montecarlo_main` runs them."""
    a = parser.add_argument

    a("--controllers", default="ndob-afntsm", help="comma-separated registered names, or 'all' (default: ndob-afntsm)")
    a("--runs", type=int, default=100, help="samples per controller, ids 0..runs-1 (default: 100)")
    a("--seed", type=int, default=0, help="sweep seed; sample i draws from default_rng([seed, i]) (default: 0)")
    a("--inertia-variation", type=float, default=0.3, help="per-axis U(1-v, 1+v) of the moments of inertia (default: 0.3)")
    add_perturbation_arguments(parser)
    add_flight_options(parser, ("scenario", "plant", "vehicle", "start", "physics_dt", "control_dt"), text=(), title="every flight of the sweep (quadctl.FlightSpec)",
                       scenario_help="1, 2, a registered name, or a scenario .toml file (default: 1)")  # fmt: skip
    a("--sample", type=int, default=None, metavar="ID", help="fly sample ID of this sweep (its --seed and perturbations) alone and print its metrics")
    add_executor_options(parser)
    a("--out", default=None, metavar="DIR", help="output directory (default: results/montecarlo-s<scenario>-seed<seed>)")
    a("--no-resume", action="store_true", help="start over even if DIR holds finished flights")
    a("--no-progress", action="store_true", help="no progress bar")
    a("--no-plots", action="store_true", help="skip the PNG box plots")
    a("--json", action="store_true", help="with --sample: print the flight as one JSON object")
    a("--ci", default="t", choices=("t", "bootstrap"), help="confidence interval of the mean (default: t)")
    return parser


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
    controllers = controller_list(opts.controllers)  # all: a plugin that fails to load is left out, with one warning
    if opts.sample is not None:
        require(len(controllers) == 1, "--controllers", "one controller with --sample", opts.controllers)
    for name in controllers:  # every bound of a flight, as fly's, before the sweep (its seed is the sweep's own, checked by it)
        FlightSpec(controller=name, scenario=opts.scenario, **_flight_options(opts))
    if opts.sample is not None:
        return _fly_sample(opts, controllers[0])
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


def _fly_sample(opts: argparse.Namespace, controller: str) -> int:
    """``quadctl montecarlo --sample ID``: that sample of the sweep, flown alone, its metrics and draws printed."""
    from quadctl import interrupts
    from quadctl.report import dumps_strict, format_metrics_table, metrics_json
    from quadctl.runner import fly

    kwargs, sample = sample_flight(opts, {"scenario": opts.scenario, **_flight_options(opts)})
    with interrupts.dying():
        result = fly(controller, **kwargs)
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
