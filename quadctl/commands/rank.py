"""``quadctl rank``: the paper's ranking three ways, from the recorded tuning studies."""

from __future__ import annotations

import argparse
import time as wallclock
from pathlib import Path

from quadctl.commands.options import add_executor_options, add_flight_options, spec_from_args


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "rank",
        help="the paper's ranking three ways (paper gains vs tuned baselines; all tuned by one study; Pareto fronts)",
        epilog="examples:\n  quadctl rank --vehicle paper --samples 8 --out results/rank",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_flight_options(p, ("vehicle",), text=(), title="the vehicle ranked (quadctl.FlightSpec)")
    p.add_argument(
        "--studies",
        type=Path,
        default=None,
        help="folder of the study results NAME.json (default: experiments/studies/VEHICLE of quadctl's checkout, wherever it is run from)",
    )
    p.add_argument("--samples", type=int, default=10, help="held-out Monte Carlo draws per scenario and start (default 10)")
    p.add_argument("--out", type=str, default="results/rank", help="tables.md, rank.json and the Pareto figure (default results/rank)")
    add_executor_options(p)
    return p


def run(args: argparse.Namespace) -> int:
    from quadctl.tuning.flights import FlightPool
    from quadctl.tuning.rank import check_rank_outputs, rank_vehicle, studies_dir

    from quadctl.tuning.conditions import training_conditions

    vehicle = spec_from_args(args, "rank").vehicle  # checked as every flight's vehicle is
    training_conditions(vehicle, samples=args.samples)  # --samples bounded, as every flight count, before a cluster starts
    studies = studies_dir(vehicle, args.studies)
    check_rank_outputs(vehicle, studies, args.out)
    out = Path(args.out)
    with FlightPool(args.scheduler, n_workers=args.workers, parameter="--workers") as pool:
        began = wallclock.perf_counter()
        md = rank_vehicle(vehicle, studies, pool, samples=args.samples, out=out)
    print(md)
    print(f"({wallclock.perf_counter() - began:.0f} s; written into {out})")
    return 0
