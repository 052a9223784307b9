"""``quadctl bench``: what a flight costs against the bare MuJoCo step, in one run.

Rows (scenario 2, 7,778 control steps, each registered controller on each plant of :data:`PLANTS`):

* **whole flight**: ``fly()`` as a user calls it (set-up, the compiled loop, the result), CPU time of
  this process, paired with a bare ``mujoco.mj_step`` Python loop of models/quadrotor.xml over the
  same step count run just before it; the ratio is the median of the pairs' ratios (on a shared
  machine the load drifts; a pair sees nearly the same load). Target per row: :func:`target`.
* **the split** of a flight, per control step, by compiled replays of the flight's own recorded
  inputs (the timed flights carry no instrumentation): *physics* = the plant's physics kernel alone
  (MuJoCo's ``mj_step`` called from numba, or eq. (6)'s RK4) with the recorded commands; *plant I/O*
  = the plant's read-out (qpos/qvel to the state), the clamp, the command and the disturbance write
  (``xfrc_applied``) around it, less the physics; *control* = the controller's kernel alone over the
  recorded states; *loop overhead* = the flight's loop less those three (the record row, the checks,
  the stage calls); *set-up* = the whole flight less its loop (model, vehicle, controller, scenario
  tables, the result). Each round runs the bare loop, the flight and its replays one after the other;
  every figure is the median over rounds.
* **cold start**: a fresh ``python -m quadctl fly --scenario 2 --json`` with numba's cache warm, wall
  clock and the child's CPU time, and the heavy modules that process imported (scipy among them).
* **memory**: the peak bytes per control step of a scenario-2 flight (tracemalloc) beside
  :func:`quadctl.flight.record.flight_bytes`, for the default record and for a thinned one.
* **sweep**: flights per second of a Monte Carlo sweep against the physics limit (:func:`sweep_rows`, MuJoCo and eq. (6)).
"""

from __future__ import annotations

import dataclasses
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np
from quadctl.njit import njit

from quadctl.bare import bare_loop_seconds
from quadctl.controllers import CompiledController, controller_names
from quadctl.flight.step import UNCOUNTED_OPTIONS
from quadctl.plant import make_plant
from quadctl.plant.base import clamp_command
from quadctl.runner import fly, nominal_params
from quadctl.scenarios import get_scenario

PLANTS = ("mujoco", "analytic")
_WARM_UP = dataclasses.replace(get_scenario("2"), duration=0.5, transient=0.1)


def target(controller: str, plant: str) -> float:
    """The bound on a whole flight / the bare mj_step loop: NDOB-AFNTSM on MuJoCo 1.25, every
    other built-in on MuJoCo 1.2, any controller on eq. (6) 0.3."""
    if plant == "analytic":
        return 0.3
    return 1.25 if controller == "ndob-afntsm" else 1.2


@dataclass(frozen=True)
class BenchRow:
    controller: str
    plant: str
    us_per_step: float  # the whole fly(), CPU time, per control step
    ratio: float  # whole flight / bare mj_step loop (median of pairs)
    loop_ratio: float  # the flight's compiled loop alone / bare mj_step loop
    physics_us: float
    plant_io_us: float
    control_us: float
    overhead_us: float
    setup_ms: float  # per flight: the whole flight less its loop
    target: float
    wall_us_per_step: float = float("nan")  # the whole fly(), wall clock (includes waiting for a busy core)
    least_ratio: float = float("nan")  # the least whole flight / the least bare loop of the rounds (timeit's rule: noise only adds)

    @property
    def met(self) -> bool:
        return self.ratio <= self.target


def bare_step_us(steps: int, repeats: int) -> float:
    """The bare ``mujoco.mj_step`` Python loop (:mod:`quadctl.bare`), us per step (median of ``repeats``)."""
    return statistics.median(bare_loop_seconds(steps, repeats)) / steps * 1e6


# The replays run the flight's kernels as its compiled loop does, without numba's reference counting
# (quadctl.flight.step.loop_source): counted, each replayed step would carry ~0.1 us the flight does not.
_replay = njit(**UNCOUNTED_OPTIONS)


@_replay
def _replay_controller(kernel, mem, par, states, refs, u):
    for k in range(states.shape[0]):
        kernel(mem, par, states[k], refs[k], u)


@_replay
def _replay_physics(actuate, physics, arrays, physics_arg, commands, uc):
    for k in range(commands.shape[0]):
        for i in range(4):
            uc[i] = commands[k, i]
        actuate(arrays, uc)
        physics(arrays, physics_arg)


@_replay
def _replay_plant(measure, actuate, disturb, physics, arrays, physics_arg, commands, dist, lower, upper, s, uc):
    for k in range(commands.shape[0]):
        measure(arrays, s)
        clamp_command(commands[k], lower, upper, uc)
        actuate(arrays, uc)
        disturb(arrays, dist[k])
        physics(arrays, physics_arg)


class Replays:
    """Compiled replays of one flight's recorded inputs (module doc), each callable again: ``physics()``,
    ``plant()`` and ``control()`` return us per step (NaN where the flight's part has no kernel)."""

    def __init__(self, result, plant_name: str) -> None:
        from quadctl.controllers import make_controller

        self.steps = len(result)
        self.sim = sim = make_plant(plant_name, params=nominal_params())
        kernels = sim.compiled_kernels()
        self._phys = self._plant = self._kernel = None
        if kernels is not None and kernels.physics is not None:
            self.commands, self.dist = np.ascontiguousarray(result.commands), np.ascontiguousarray(result.disturbances)
            self.applied = np.ascontiguousarray(result.applied)
            self.lower, self.upper = np.array(sim.params.limits.lower()), np.array(sim.params.limits.upper())
            self._phys = (kernels.actuate, kernels.physics, kernels.arrays, kernels.physics_arg)
            self._plant = (kernels.measure, kernels.actuate, kernels.disturb, kernels.physics, kernels.arrays, kernels.physics_arg)
            _replay_physics(*self._phys, self.applied[:2], np.zeros(4))  # compile the replays first
            _replay_plant(*self._plant, self.commands[:2], self.dist[:2], self.lower, self.upper, np.zeros(12), np.zeros(4))
        self.ctrl = ctrl = make_controller(result.controller, params=nominal_params(), dt=result.dt)
        if isinstance(ctrl, CompiledController) and type(ctrl).python_only is None:
            self.states, self.refs = np.ascontiguousarray(result.states), np.ascontiguousarray(result.references)
            self._kernel = type(ctrl).kernel
            _replay_controller(self._kernel, ctrl.mem.copy(), ctrl.par, self.states[:2], self.refs[:2], np.zeros(4))

    def _timed(self, run) -> float:
        began = time.process_time()
        run()
        return (time.process_time() - began) / self.steps * 1e6

    def physics(self) -> float:
        if self._phys is None:
            return float("nan")
        self.sim.reset()
        return self._timed(lambda: _replay_physics(*self._phys, self.applied, np.zeros(4)))

    def plant(self) -> float:
        if self._plant is None:
            return float("nan")
        self.sim.reset()
        return self._timed(lambda: _replay_plant(*self._plant, self.commands, self.dist, self.lower, self.upper, np.zeros(12), np.zeros(4)))

    def control(self) -> float:
        if self._kernel is None:
            return float("nan")
        self.ctrl.reset()
        return self._timed(lambda: _replay_controller(self._kernel, self.ctrl.mem, self.ctrl.par, self.states, self.refs, np.zeros(4)))


def run_bench(*, repeats: int = 5, controllers: list[str] | None = None, plants=PLANTS) -> tuple[float, list[BenchRow]]:
    """Every (controller, plant) row: ``repeats`` rounds of a bare loop, a whole flight and the replays
    of that flight's split, one after the other (a round sees nearly one load); medians over rounds."""
    scen = get_scenario("2")
    steps = int(np.ceil(scen.duration / 0.009 - 1e-9))
    bares = [bare_step_us(steps, 1)]
    rows = []
    for name in controllers or controller_names():
        for plant in plants:
            fly(name, _WARM_UP, plant=plant)  # loads the compiled kernels (the cold start is measured on its own)
            replays = Replays(fly(name, "2", plant=plant), plant)  # and the vehicle's model, as a session's second flight finds it
            rounds: dict[str, list[float]] = {k: [] for k in ("whole", "loop", "wall", "ratio", "loop_ratio", "physics", "plant", "control")}
            for _ in range(repeats):
                bare = bare_step_us(steps, 1)
                began, wall_began = time.process_time(), time.perf_counter()
                r = fly(name, "2", plant=plant)
                whole, wall = time.process_time() - began, time.perf_counter() - wall_began
                bares.append(bare)
                rounds["whole"].append(whole / len(r) * 1e6)
                rounds["loop"].append(r.info["cpu_s"] / len(r) * 1e6)
                rounds["wall"].append(wall / len(r) * 1e6)
                rounds["ratio"].append(rounds["whole"][-1] / bare)
                rounds["loop_ratio"].append(rounds["loop"][-1] / bare)
                rounds["physics"].append(replays.physics())
                rounds["plant"].append(replays.plant())
                rounds["control"].append(replays.control())
            m = {k: statistics.median(v) for k, v in rounds.items()}
            physics = m["physics"]
            # The split's differences are taken within each round (its loop and replays ran back to back, at
            # nearly one machine speed) and then the median over rounds: a difference of two medians from
            # different rounds carries the machine's drift, which here is larger than the parts.
            plant_io = _paired_median(rounds["plant"], rounds["physics"]) if physics == physics else float("nan")
            parts = [[v for v in (pl if pl == pl else ph, c) if v == v] for pl, ph, c in zip(rounds["plant"], rounds["physics"], rounds["control"])]
            overhead = statistics.median([lp - sum(known) for lp, known in zip(rounds["loop"], parts)])
            rows.append(BenchRow(
                name, plant, m["whole"], m["ratio"], m["loop_ratio"], physics, max(plant_io, 0.0), m["control"], max(overhead, 0.0),
                (m["whole"] - m["loop"]) * len(r) / 1e3, target(name, plant), m["wall"],
                min(rounds["whole"]) / min(bares[-repeats:]),
            ))  # fmt: skip
    return statistics.median(bares), rows


def _paired_median(a: list[float], b: list[float]) -> float:
    """The median over rounds of ``a - b`` (each round's own difference)."""
    return statistics.median([x - y for x, y in zip(a, b)])


_HEAVY = ("scipy", "scipy.linalg", "rerun", "mediapy", "matplotlib", "pandas", "dask", "distributed")


def cold_start_s(repeats: int = 5) -> dict[str, object]:
    """Wall time of a fresh ``python -m quadctl fly --scenario 2 --json`` (numba's cache warm: one
    untimed run first), its least and median over ``repeats``, and which heavy modules such a process
    has imported once it flew."""
    env = dict(os.environ)
    command = [sys.executable, "-m", "quadctl", "fly", "--scenario", "2", "--json"]
    subprocess.run(command, capture_output=True, env=env, check=True)  # warm numba's cache and the OS's
    times, cpus = [], []
    for _ in range(repeats):
        t, cpu = time.perf_counter(), _children_cpu_s()
        subprocess.run(command, capture_output=True, env=env, check=True)
        times.append(time.perf_counter() - t)
        cpus.append(_children_cpu_s() - cpu)
    code = ("import sys\nfrom quadctl.cli import main\nimport contextlib, io\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    main(['fly', '--scenario', '2', '--json'])\n"
            f"print(','.join(m for m in {_HEAVY!r} if m in sys.modules))")  # fmt: skip
    heavy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout.strip().splitlines()[-1:]
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], capture_output=True, env=env, check=True)
    python_s = time.perf_counter() - t
    return {"fly_scenario_2_s": min(times), "fly_scenario_2_median_s": statistics.median(times), "python_alone_s": python_s,
            "fly_scenario_2_cpu_s": min(cpus),
            "heavy_modules_imported": heavy[0].split(",") if heavy and heavy[0] else []}  # fmt: skip


def _children_cpu_s() -> float:
    """CPU seconds (user + system) of this process's finished children: a cold start's own cost, which
    other processes' load on a shared machine does not inflate as it does the wall clock."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def memory_per_step() -> dict[str, float]:
    """Peak bytes per control step of a scenario-2 NDOB-AFNTSM flight (the most signals: 51), measured
    with tracemalloc, beside fly()'s own estimate made before the flight; and the same thinned
    (every 10th step, no signals)."""
    import tracemalloc

    out = {}
    for label, kw in (("default", {}), ("every_10th_no_signals", {"record_every": 10, "record_signals": ()})):
        fly("ndob-afntsm", "2", **kw)
        tracemalloc.start()
        try:
            r = fly("ndob-afntsm", "2", **kw)
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        steps = round(r.info["duration"] / r.info["control_dt"] + 0.5)
        out[f"{label}_peak_bytes_per_step"] = peak / steps
        out[f"{label}_estimate_bytes_per_step"] = r.info["memory_bytes"] / steps
    return out


#: The sweep targets: flights/s of the whole command against the physics limit measured in the
#: same run (MuJoCo), and flights/s outright (eq. (6), whose physics costs next to nothing).
SWEEP_TARGET_RATIO = 0.75
SWEEP_TARGET_EQ6_FLIGHTS_PER_S = 150.0
SWEEP_TARGET_FIXED_S = 2.0  # a sweep's fixed cost without figures
COLD_START_TARGET_S = 0.5  # a warm-cache `quadctl fly --scenario 2` as a whole process
#: The bare mj_step loop on the reference machine the absolute targets were written for: 47.3 ms for the
#: 7,778 steps of scenario 2. The ratio of this run's bare step to it says how those seconds and
#: flights per second translate to this machine (the ratio targets need no translation).
REFERENCE_MACHINE_BARE_US = 47.3e3 / 7778


def sweep_rows(flights: int = 1000) -> list[dict[str, object]]:
    """A Monte Carlo sweep of ``flights`` flights of scenario 2 on the MuJoCo and on the eq. (6) plant,
    each beside the physics limit measured in the same run
    (:func:`quadctl.montecarlo.throughput.measure_sweep_throughput`)."""
    from quadctl.montecarlo.throughput import measure_sweep_throughput

    return [dict(measure_sweep_throughput(flights, plant=plant)) for plant in ("mujoco", "analytic")]


def _sweep_line(r: dict) -> str:
    if r["plant"] == "analytic":
        target, met = f">= {SWEEP_TARGET_EQ6_FLIGHTS_PER_S:g} flights/s", r["flights_per_s"] >= SWEEP_TARGET_EQ6_FLIGHTS_PER_S
    else:
        target, met = f">= {SWEEP_TARGET_RATIO:.0%} of the limit", r["ratio"] >= SWEEP_TARGET_RATIO
    return (f"sweep {r['plant']}: {r['flights']} flights of scenario {r['scenario']} ({r['controller']}, {r['workers']} workers) in "
            f"{r['sweep_s']:.1f} s = {r['flights_per_s']:.1f} flights/s (per flight alone {r['marginal_flights_per_s']:.1f}); "
            f"physics limit {r['limit_flights_per_s']:.1f} flights/s, ratio {r['ratio']:.2f} (per flight {r['marginal_ratio']:.2f}); "
            f"the same flights alone {r['alone_flights_per_s']:.1f} flights/s (sweep / alone {r['flights_per_s'] / r['alone_flights_per_s']:.2f}); "
            f"fixed cost {r['fixed_cost_s']:.2f} s (target <= {SWEEP_TARGET_FIXED_S:g} s: {'met' if r['fixed_cost_s'] <= SWEEP_TARGET_FIXED_S else 'NO'}); "
            f"target {target}: {'met' if met else 'NO'}; "
            f"load average {r['load_average_before'][0]:.1f} -> {r['load_average_after'][0]:.1f}")  # fmt: skip


def parallel_efficiency(jobs: int = 40, processes: int | None = None, repeats: int = 5) -> dict[str, float]:
    """Speed-up of fly_many over N independent flights (the 5 controllers x 2 scenarios x N/10 seeds).

    A flight now takes ~0.1 s, so a batch must hold enough of them that the pool's start-up and the
    results' trip back do not dominate: 40 by default, as a Monte Carlo batch would. Each repeat times
    serial, parallel, serial again, against the mean of the two serial runs (this machine's speed drifts
    by tens of percent over seconds); the median repeat is reported, beside the same measure for the
    bare ``mj_step`` loop (``machine_efficiency``: what the machine gives two processes of physics)."""
    from quadctl.batch import fly_many

    processes = processes or os.cpu_count() or 1
    names = controller_names()
    work = [dict(controller=names[i % len(names)], scenario=("1", "2")[(i // len(names)) % 2], seed=i) for i in range(jobs)]
    fly_many(work[:processes], processes=processes)  # warm the pool's imports once

    def timed(n_processes: int) -> tuple[float, list]:
        t = time.perf_counter()
        results = fly_many(work, processes=n_processes)
        return time.perf_counter() - t, results

    pairs, identical = [], True
    for _ in range(repeats):
        (s1, serial), (t_parallel, parallel), (s2, _) = timed(1), timed(processes), timed(1)
        t_serial = 0.5 * (s1 + s2)
        pairs.append((t_serial / (processes * t_parallel), t_serial, t_parallel))
        identical &= all(np.array_equal(a.states, b.states) and np.array_equal(a.applied, b.applied) for a, b in zip(serial, parallel))
    efficiency, t_serial, t_parallel = sorted(pairs)[len(pairs) // 2]
    return {
        "jobs": jobs,
        "processes": processes,
        "serial_s": t_serial,
        "parallel_s": t_parallel,
        "efficiency": efficiency,
        "machine_efficiency": _bare_step_efficiency(processes, repeats),
        "identical": identical,
    }


def _bare_loop_s(steps: int) -> float:
    t = time.perf_counter()
    bare_step_us(steps, 1)
    return time.perf_counter() - t


def _bare_step_efficiency(processes: int, repeats: int, steps: int = 50_000) -> float:
    """The same measure for the bare ``mj_step`` loop alone (median of ``repeats``)."""
    from quadctl.executor import Executor

    effs = []
    with Executor("processes", processes) as pool:
        pool.map(_bare_loop_s, [100] * processes, batch_seconds=None)  # workers up, model loaded
        for _ in range(repeats):
            s1 = _bare_loop_s(steps)
            t = time.perf_counter()
            pool.map(_bare_loop_s, [steps] * processes, batch_seconds=None)  # one loop per worker, all at once
            parallel = time.perf_counter() - t
            s2 = _bare_loop_s(steps)
            effs.append(0.5 * (s1 + s2) / parallel)
    return statistics.median(effs)


def format_table(bare: float, rows: list[BenchRow]) -> str:
    lines = [
        f"bare mujoco.mj_step Python loop (RK4, models/quadrotor.xml): {bare:.2f} us/step CPU time (median); ratio = the median",
        "over flights of the whole fly() / the bare loop run just before it (the verdict); least / least: the least flight over the least bare loop",
        "of the rounds (each only gains from noise); the split per control step by compiled replays",
        "",
        "| controller | plant | whole fly() us/step | ratio | target | met | least / least | loop alone ratio | physics us | plant I/O us | control us | loop overhead us | set-up ms/flight | wall us/step |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.controller} | {r.plant} | {r.us_per_step:.2f} | {r.ratio:.3f} | {r.target:g} | {'yes' if r.met else 'NO'} | {r.least_ratio:.3f} | {r.loop_ratio:.3f} | "
            f"{r.physics_us:.2f} | {r.plant_io_us:.2f} | {r.control_us:.2f} | {r.overhead_us:.2f} | {r.setup_ms:.2f} | {r.wall_us_per_step:.2f} |"
        )
    return "\n".join(lines)


def format_extra(extra: dict[str, object]) -> str:
    lines = []
    if "parallel" in extra:
        p = extra["parallel"]
        lines.append(
            f"parallel: {p['jobs']} flights, {p['processes']} processes: serial {p['serial_s']:.2f} s, parallel {p['parallel_s']:.2f} s, efficiency {100 * p['efficiency']:.0f}% (the bare mj_step loop on the same processes: {100 * p['machine_efficiency']:.0f}%), identical results: {p['identical']}"
        )
    if "cold_start" in extra:
        c = extra["cold_start"]
        lines.append(
            f"cold start: `quadctl fly --scenario 2 --json` {c['fly_scenario_2_s']:.3f} s wall least, {c['fly_scenario_2_median_s']:.3f} s median, {c['fly_scenario_2_cpu_s']:.3f} s CPU (a bare `python -c pass` {c['python_alone_s']:.3f} s wall); "
            f"target <= {COLD_START_TARGET_S:g} s: {'met' if c['fly_scenario_2_s'] <= COLD_START_TARGET_S else 'NO'}; heavy modules imported: {', '.join(c['heavy_modules_imported']) or 'none'}"
        )
    if "memory" in extra:
        m = extra["memory"]
        lines.append(
            f"memory: {m['default_peak_bytes_per_step']:.0f} B/step peak for the default record (fly's estimate {m['default_estimate_bytes_per_step']:.0f}), {m['every_10th_no_signals_peak_bytes_per_step']:.0f} B/step every 10th step without signals (estimate {m['every_10th_no_signals_estimate_bytes_per_step']:.0f})"
        )
    for r in extra.get("sweep", []):
        lines.append(_sweep_line(r))
    return "\n".join(lines)


def bench_main(*, as_json: bool, repeats: int, parallel: bool, cold: bool, memory: bool = True, sweep_flights: int = 1000) -> str:
    bare, rows = run_bench(repeats=repeats)
    extra: dict[str, object] = {}
    if memory:
        extra["memory"] = memory_per_step()
    if sweep_flights:
        extra["sweep"] = sweep_rows(sweep_flights)
    if parallel:
        extra["parallel"] = parallel_efficiency()
    if cold:
        extra["cold_start"] = cold_start_s()
    if as_json:
        return json.dumps({"bare_us_per_step": bare, "rows": [{**asdict(r), "met": r.met} for r in rows], **extra}, indent=2)
    return format_table(bare, rows) + "\n\n" + format_extra(extra) + "\n" + machine_line(bare)


def machine_line(bare: float) -> str:
    """This machine against the reference machine the absolute targets were written for (:data:`REFERENCE_MACHINE_BARE_US`)."""
    f = bare / REFERENCE_MACHINE_BARE_US
    return (
        f"machine: the bare step here is {bare:.2f} us, {f:.2f}x the {REFERENCE_MACHINE_BARE_US:.2f} us of the reference machine the "
        f"absolute targets were written for: on this machine's clock they read as an eq. (6) sweep >= {SWEEP_TARGET_EQ6_FLIGHTS_PER_S / f:.0f} "
        f"flights/s, a fixed cost <= {SWEEP_TARGET_FIXED_S * f:.1f} s and a cold start <= {COLD_START_TARGET_S * f:.2f} s "
        "(the ratio targets need no translation; the met/NO above are against the targets as written)"
    )
