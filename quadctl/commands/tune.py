"""``quadctl tune CONTROLLER``: tune a controller's gains with Optuna on stated training conditions."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from quadctl.commands.options import add_executor_options, add_flight_options, spec_from_args


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "tune",
        help="tune a controller's gains with Optuna on stated training conditions; write a --gains file (the 'tune' extra)",
        epilog="examples:\n  quadctl tune pid --trials 16 --samples 1 --out my-pid.toml\n  quadctl fly --controller pid --scenario 2 --gains my-pid.toml\n"
        "  quadctl tune tsmc --mode multi --scheduler local --workers 2    # a local Dask cluster: the 'cluster' extra",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("controller", help="a registered controller (quadctl list)")
    add_flight_options(p, ("vehicle", "plant"), text=(), title="the flights of every candidate (quadctl.FlightSpec)")
    p.add_argument(
        "--mode", default="single", choices=("single", "multi"), help="single: weighted ESI with the roughness guard; multi: ESI vs roughness, the Pareto front"
    )
    p.add_argument("--sampler", default="tpe", choices=("tpe", "cmaes"), help="Optuna sampler (default tpe; cmaes: single mode)")
    p.add_argument("--trials", type=int, default=48, help="candidates (default 48): the budget, trials x (2 scenarios x 2 starts x samples) flights")
    p.add_argument("--batch", type=int, default=8, help="candidates asked and flown together (default 8; part of the study's identity)")
    p.add_argument("--startup", type=int, default=12, help="random candidates before TPE's model (default 12)")
    p.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    p.add_argument("--samples", type=int, default=3, help="Monte Carlo draws of vehicle, disturbance and start per candidate, scenario and start (default 3)")
    p.add_argument("--roughness-cap", type=float, default=2.0, help="the guard: full-scale torque swings per second (default 2)")
    p.add_argument("--heldout-samples", type=int, default=10, help="draws of the held-out evaluation (default 10; 0 skips it)")
    p.add_argument("--storage", type=str, default=None, help="the Optuna SQLite file (default results/tune/NAME.db); the same command resumes it")
    p.add_argument("--out", type=str, default=None, help="the gains file to write (default results/tune/NAME.toml); NAME.json beside it")
    add_executor_options(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    return p


def config_from_args(args: argparse.Namespace):  # noqa: ANN201  (StudyConfig)
    """The study of ``args``; the vehicle and plant checked as every flight's are (quadctl.FlightSpec)."""
    from quadctl.tuning.conditions import training_conditions
    from quadctl.tuning.objective import Objective
    from quadctl.tuning.study import StudyConfig

    spec = spec_from_args(args, "tune", controller=args.controller)
    cond = training_conditions(spec.vehicle, samples=args.samples, plant=spec.plant)
    return StudyConfig(args.controller, cond, Objective(roughness_cap=args.roughness_cap), mode=args.mode, sampler=args.sampler,
                       trials=args.trials, batch=args.batch, startup=args.startup, seed=args.seed)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from quadctl.bounds import check_flights
    from quadctl.errors import require
    from quadctl.progress import progress_bar
    from quadctl.extras import require_extra

    require_extra("optuna", "tune", "quadctl tune")  # before any option is read or flight flown
    from quadctl.tuning.flights import FlightPool
    from quadctl.tuning.report import check_tune_outputs, study_report, tune_and_report

    require(args.heldout_samples >= 0, "--heldout-samples", ">= 0", args.heldout_samples)
    config = config_from_args(args)  # every option checked before a cluster starts
    per = len(config.conditions.scenarios) * len(config.conditions.starts)
    check_flights(args.heldout_samples * per, "--heldout-samples", args.heldout_samples, per, f"{per} flights a draw: scenarios x starts")
    flights = FlightPool(args.scheduler, n_workers=args.workers, parameter="--workers")  # scheduler and workers checked before anything is made
    storage = Path(args.storage) if args.storage is not None else Path("results/tune") / f"{config.name}.db"
    out = Path(args.out) if args.out is not None else Path("results/tune") / f"{config.name}.toml"
    check_tune_outputs(args.storage if args.storage is not None else storage, args.out if args.out is not None else out)
    storage.parent.mkdir(parents=True, exist_ok=True)
    with flights as pool, progress_bar(config.trials, f"tune {config.name}", unit="candidate") as bar:

        def progress(n: int, total: int) -> None:
            bar.total = total
            bar.update(n - bar.n)

        report = tune_and_report(config, storage, pool, heldout_samples=args.heldout_samples, gains_out=out, progress=progress)
    print(json.dumps(report) if args.json else study_report(report))
    return 0
