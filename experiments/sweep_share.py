"""The Monte Carlo sweep's share of the physics limit, measured in one run (a benchmark, not a test).

The sweep: :func:`quadctl.montecarlo.run_montecarlo` in this process on the default scheduler
(threads), ``--flights`` flights of ``--controller`` on ``--scenario`` with the default perturbations,
its directory written as ``quadctl montecarlo`` writes it (parts, results, record), timed from the
call to the returned table; one small sweep first, untimed (the compiled steps loaded, imports done).
F = flights / seconds of the sweep.

The physics limit: ``workers`` / the least of :data:`BARE_LOOPS` bare ``mujoco.mj_step`` loops of
the same flight (:mod:`quadctl.bare`: the flight's model, as many physics steps as one flight of the
scenario takes, nothing else; wall clock, one loop at a time in this process). Share = F / limit.
The bare loops are taken right before and right after each sweep and the least of either set is
used, so the share is never above the one of either set alone.

The machine is shared: a sweep lasts a minute and meets the other processes' load, the least of 5
loops of 70 ms meets the quietest moment. Beside the wall-clock share each row therefore gives the
CPU-time share (the same bare loops and the same sweep, each by this process's CPU time, which time
slicing with other processes does not stretch): ``flights`` x the least bare loop's CPU seconds over
the sweep's CPU seconds (every thread's). On one thread it is what the sweep's own overhead leaves of
the physics; on several it leaves out what waiting costs (the GIL, idle threads at the end), which
only the wall-clock share shows. And the bare loops flown on ``workers`` processes at once: what
this machine gives that many processes of physics.

Each repeat flies one sweep per ``--workers`` value, one after the other (the same minutes of
load for each), with its own seed. Prints one row per sweep and the min / median of the shares per
``--workers`` value, and writes them as JSON with ``--json``. ``--profile FILE`` writes instead where
a flight's time goes: cProfile of a serial sweep of 50 flights (the profiler sees one thread), and
each flight of the sweep's path timed in parts (its draw and spec, ``Flight(spec)``, the compiled
loop as ``run()`` times it, the rest of ``run()``: the result, and the row's metrics), by CPU time.

    PYTHONPATH=$PWD python experiments/sweep_share.py --flights 1000 --repeats 3 --workers 2 1
    PYTHONPATH=$PWD python experiments/sweep_share.py --profile /tmp/sweep-profile.txt
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BARE_LOOPS = 5


def both_clocks():
    """(wall, this process's CPU) seconds, as one array: ``bare_loop_seconds`` subtracts two readings."""
    import numpy as np

    return np.array([time.perf_counter(), time.process_time()])


def least_bare_seconds(steps: int) -> tuple[float, float]:
    """The least wall and the least CPU seconds of :data:`BARE_LOOPS` bare loops of ``steps`` steps."""
    from quadctl.bare import bare_loop_seconds

    loops = bare_loop_seconds(steps, BARE_LOOPS, both_clocks)
    return min(float(t[0]) for t in loops), min(float(t[1]) for t in loops)


def together_bare_seconds(steps: int, workers: int) -> float:
    """The median bare loop of ``workers`` processes flying :data:`BARE_LOOPS` loops each at once."""
    code = f"import json, time; from quadctl.bare import bare_loop_seconds; print(json.dumps(bare_loop_seconds({steps}, {BARE_LOOPS}, time.perf_counter)))"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env) for _ in range(workers)]
    loops = [s for p in procs for s in json.loads(p.communicate()[0])]
    return statistics.median(loops)


def physics_steps(scenario: str, controller: str) -> int:
    """The physics steps of one flight of the sweep (its spec's timing), whose model the bare loop
    flies: the MuJoCo plant's body model at the paper's step (quadctl.bare)."""
    from quadctl.model import PAPER_TIMESTEP
    from quadctl.spec import FlightSpec

    spec = FlightSpec(controller=controller, scenario=scenario)
    timing = spec.timing
    if spec.plant != "mujoco" or timing.physics_dt != PAPER_TIMESTEP:
        raise SystemExit(f"the bare loop flies the MuJoCo body model at {PAPER_TIMESTEP} s; this flight: {spec.plant}, {timing.physics_dt} s")
    return timing.steps * timing.substeps


def sweep_seconds(flights: int, scenario: str, controller: str, workers: int, seed: int, scheduler: str | None = None) -> tuple[float, float, dict]:
    """Wall and CPU seconds of one sweep, and what it reports (statuses, executor)."""
    from quadctl.montecarlo import run_montecarlo

    with tempfile.TemporaryDirectory(prefix="quadctl-share-") as tmp:
        began, cpu_began = time.perf_counter(), time.process_time()
        df = run_montecarlo(controller, scenario, flights, seed, scheduler=scheduler, n_workers=workers, out_dir=Path(tmp) / "mc", progress=False)
        took, cpu = time.perf_counter() - began, time.process_time() - cpu_began
    statuses = df["status"].value_counts().to_dict()
    return took, cpu, {"statuses": statuses, "executor": df.attrs.get("executor")}


def profile(path: Path, scenario: str, controller: str, flights: int = 50) -> None:
    """cProfile of a serial sweep of ``flights`` flights, then each flight's parts timed (CPU), into ``path``."""
    import cProfile
    import io
    import pstats

    from quadctl.montecarlo.sampling import Perturbations, draw_sample, sample_fly_arguments
    from quadctl.montecarlo.table import metric_columns
    from quadctl.runner import Flight
    from quadctl.scenarios import get_scenario
    from quadctl.spec import FlightSpec

    profiler = cProfile.Profile()
    profiler.enable()
    sweep_seconds(flights, scenario, controller, 1, seed=99, scheduler="serial")
    profiler.disable()
    out = io.StringIO()
    out.write(f"cProfile of a serial sweep of {flights} flights ({controller}, scenario {scenario}), by cumulative time:\n")
    pstats.Stats(profiler, stream=out).sort_stats("cumulative").print_stats(45)
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(30)

    scen, p, clock = get_scenario(scenario), Perturbations(), time.process_time
    parts: dict[str, list[float]] = {"draw and spec": [], "Flight(spec)": [], "the compiled loop": [], "the result": [], "metrics": []}
    for sample_id in range(flights):
        began = clock()
        spec = FlightSpec(controller=controller, scenario=scen, **sample_fly_arguments(p, draw_sample(p, 99, sample_id)))
        built = clock()
        flight = Flight(spec)
        flown = clock()
        result = flight.run()
        done = clock()
        metric_columns(result)
        parts["draw and spec"].append(built - began)
        parts["Flight(spec)"].append(flown - built)
        parts["the compiled loop"].append(result.info["cpu_s"])  # run()'s own CPU clock around the loop
        parts["the result"].append(done - flown - result.info["cpu_s"])
        parts["metrics"].append(clock() - done)
    out.write(f"\nOne flight of the sweep's path in parts, CPU ms, median (min) over {flights} flights:\n")
    for name, values in parts.items():
        out.write(f"  {name:<22} {statistics.median(values) * 1e3:7.2f} ({min(values) * 1e3:.2f})\n")
    path.write_text(out.getvalue())


def main(argv: list[str] | None = None) -> int:
    from quadctl.bounds import usable_cores

    cores = usable_cores()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=1000)
    parser.add_argument("--scenario", default="2")
    parser.add_argument("--controller", default="ndob-afntsm")
    parser.add_argument(
        "--workers", type=int, nargs="+", default=sorted({cores, 1}, reverse=True), help="threads of each sweep (default: the usable cores, and 1)"
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--profile", type=Path, default=None, help="write where a flight's time goes here (and fly no sweep)")
    args = parser.parse_args(argv)
    if args.profile is not None:
        sweep_seconds(4, args.scenario, args.controller, 1, 10_000, scheduler="serial")  # untimed: steps loaded, imports done
        profile(args.profile, args.scenario, args.controller)
        return 0
    steps = physics_steps(args.scenario, args.controller)
    sweep_seconds(2 * max(args.workers), args.scenario, args.controller, max(args.workers), 10_000)  # untimed: steps loaded, imports done
    rows = []
    for r in range(args.repeats):
        for workers in args.workers:
            before = least_bare_seconds(steps)
            took, cpu, info = sweep_seconds(args.flights, args.scenario, args.controller, workers, seed=r)
            after = least_bare_seconds(steps)
            together = together_bare_seconds(steps, workers)
            bare, bare_cpu = min(before[0], after[0]), min(before[1], after[1])
            limit, rate = workers / bare, args.flights / took
            row = {"repeat": r, "workers": workers, "sweep_s": took, "sweep_cpu_s": cpu, "flights_per_s": rate, "least_bare_s": bare,
                   "least_bare_cpu_s": bare_cpu, "bare_before_after_s": [before[0], after[0]], "limit_flights_per_s": limit, "share": rate / limit,
                   "cpu_share": args.flights * bare_cpu / cpu, "together_bare_s": together, "share_of_together": rate / (workers / together),
                   "load_average": os.getloadavg()[0], **info}  # fmt: skip
            rows.append(row)
            print(f"repeat {r}, {workers} thread(s): {args.flights} flights in {took:.1f} s = {rate:.2f} flights/s; limit {limit:.2f} flights/s "
                  f"({workers} / the least of {BARE_LOOPS} bare loops of {steps} steps, {bare * 1e3:.1f} ms): share {row['share']:.1%}; "
                  f"CPU: {cpu:.1f} s for {args.flights} x {bare_cpu * 1e3:.1f} ms, share {row['cpu_share']:.1%}; "
                  f"the bare loops on {workers} processes at once: share {row['share_of_together']:.1%}; load average {row['load_average']:.1f}", flush=True)  # fmt: skip
    for workers in args.workers:
        mine = [row for row in rows if row["workers"] == workers]
        summary = ", ".join(f"{key} min {min(row[key] for row in mine):.1%} median {statistics.median(row[key] for row in mine):.1%}"
                            for key in ("share", "cpu_share", "share_of_together"))  # fmt: skip
        print(f"{workers} thread(s), {len(mine)} repeats: {summary}")
    if args.json is not None:
        args.json.write_text(json.dumps({"flights": args.flights, "scenario": args.scenario, "controller": args.controller, "workers": args.workers,
                                         "steps_per_flight": steps, "repeats": rows}, indent=1, default=str))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
