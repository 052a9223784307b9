"""``quadctl compare``: every controller on one flight; Tables 2 and 3 in the paper's layout."""

from __future__ import annotations

import argparse

from quadctl.commands.options import FLIGHT_FIELDS, add_flight_options, controller_list, spec_from_args

HELP = "fly every controller on one scenario; print Tables 2 and 3 in the paper's layout"
EXAMPLES = """examples:
  quadctl compare --scenario 2
  quadctl compare --scenario 1 --plant analytic --json
  quadctl compare --scenario 2 --controllers ndob-afntsm,pid --ensemble 16
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("compare", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_flight_options(p, [f for f in FLIGHT_FIELDS if f != "controller"], text=("flight", "stages"),
                       scenario_help="1, 2, a registered name, or a scenario .toml file (default: the vehicle's scenario 1)")  # fmt: skip
    p.add_argument("--controllers", default="all", help="comma-separated registered names, or all (default: all, the paper's first)")
    p.add_argument("--json", action="store_true", help="print one JSON object keyed by controller name")
    p.add_argument("--processes", type=int, default=None, help="parallel flights, in [1, 64] (default: all cores)")
    p.add_argument("--ensemble", type=int, default=None, metavar="N", help="fly each controller from N starts 1 nm apart; medians with the range")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return p


def run(args: argparse.Namespace) -> int:
    from quadctl.batch import iter_flights
    from quadctl.bounds import check_processes
    from quadctl.progress import progress_bar

    processes = check_processes(args.processes, "--processes")
    names = controller_list(args.controllers)
    base = spec_from_args(args, "compare")  # every bound checked once, before any flight
    specs = [base.replace(controller=n) for n in names]
    if args.ensemble is not None:
        return _compare_ensembles(args, names, specs, processes)
    results: dict = {}
    try:
        with progress_bar(len(specs), "compare: flights", unit="flight", show=not args.no_progress) as bar:
            for i, result in iter_flights(specs, processes=processes):
                results[names[i]] = result
                bar.update(1)
    except KeyboardInterrupt:  # keep what finished: its table, then one line on stderr
        if results:
            _print({n: results[n] for n in names if n in results}, args.json)
        raise KeyboardInterrupt(f"{len(results)} of {len(names)} flights finished; their table is above") from None
    _print({n: results[n] for n in names}, args.json)  # the paper's order, whatever order they finished in
    return 0


def _print(results: dict, as_json: bool) -> None:
    from quadctl.report import format_comparison, metrics_json
    from quadctl.report import dumps_strict

    print(dumps_strict({n: metrics_json(r) for n, r in results.items()}) if as_json else format_comparison(results), flush=True)


def _compare_ensembles(args: argparse.Namespace, names: list[str], specs: list, processes: int | None) -> int:
    """``compare --ensemble N``: every controller's flight from N starts 1 nm apart; one table of medians
    and ranges (or ``--json``, keyed by controller)."""
    from quadctl.progress import progress_bar
    from quadctl.report import dumps_strict
    from quadctl.studies.ensemble import check_members, ensemble_table, fly_ensembles, spec_job

    members = check_members(args.ensemble, "--ensemble")
    with progress_bar(len(specs) * members, "compare: flights", unit="flight", show=not args.no_progress) as bar:
        flown = fly_ensembles([spec_job(s) for s in specs], members, processes=processes, on_flight=lambda: bar.update(1))
    by = dict(zip(names, flown))
    if args.json:
        print(dumps_strict({n: e.to_dict() for n, e in by.items()}), flush=True)
    else:
        print(ensemble_table(by, f"scenario {specs[0].scenario}: ESI (eq. 80), IAU and IADU (eq. 81), ensembles").text(), flush=True)
    return 0
