"""``quadctl bench``: the per-step cost of every controller against the bare MuJoCo step."""

from __future__ import annotations

import argparse

HELP = "per-step cost of every controller against the bare MuJoCo step, measured in the same run"
EXAMPLES = """examples:
  quadctl bench
  quadctl bench --json --repeats 3 --no-parallel --sweep-flights 0
  quadctl bench --env            (the vector environment against SyncVectorEnv and mj_step)
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("bench", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--repeats", type=int, default=5, help="timed repeats of each row, in [1, 100]; the minimum is reported (default 5)")
    p.add_argument("--no-parallel", action="store_true", help="skip the parallel-efficiency measurement")
    p.add_argument("--no-cold-start", action="store_true", help="skip the cold-start measurement")
    p.add_argument("--env", action="store_true", help="instead: the vector environment's env-steps/s (python -m quadctl.env.bench --vector)")
    p.add_argument("--threads", type=int, default=2, help="threads of the vector environment's threaded rows (--env; default 2)")
    p.add_argument("--sweep-flights", type=int, default=1000, help="flights of each Monte Carlo sweep row (MuJoCo, eq. (6)); 0 skips them (default 1000)")
    return p


def run(args: argparse.Namespace) -> int:
    from quadctl.bench import bench_main
    from quadctl.errors import require

    require(1 <= args.repeats <= 100, "--repeats", "in [1, 100]", args.repeats)
    if args.env:
        from quadctl.env.bench import run_bench

        print(run_bench(vector=True, repeats=args.repeats, threads=args.threads, as_json=args.json))
        return 0
    require(args.sweep_flights == 0 or 2 <= args.sweep_flights <= 100_000, "--sweep-flights", "0 (skip) or in [2, 100000]", args.sweep_flights)
    print(bench_main(as_json=args.json, repeats=args.repeats, parallel=not args.no_parallel, cold=not args.no_cold_start, sweep_flights=args.sweep_flights))
    return 0
