"""Every user-facing bound of quadctl in one place, each checked before the work it limits starts.

The numbers are where a value stops meaning a flight (a physics step of a day), where a float stops
being finite in the arithmetic that follows (a frequency whose square overflows), or where memory,
processes or a file's size would outgrow a 2-core, 24 GiB machine. Each check raises
:class:`~quadctl.errors.ConfigError` naming the parameter, the bound and the value
(:func:`quadctl.errors.require`). The Monte Carlo sweep has its own bounds (quadctl.montecarlo).
"""

from __future__ import annotations

import math
import numbers
import os

from quadctl.errors import require

#: Longest flight, s (a scenario's ``duration``, ``--duration``): one day.
MAX_DURATION = 86_400.0
#: Physics step range, s: below it a flight of a second is a million steps; above it no integrator of
#: a quadrotor (time constants ~0.05 s) is meaningful.
MIN_PHYSICS_DT, MAX_PHYSICS_DT = 1e-6, 0.1
#: Longest controller period, s, and most physics steps per control step.
MAX_CONTROL_DT = 1.0
MAX_SUBSTEPS = 100_000
#: Seeds: numpy's SeedSequence takes any non-negative integer; JSON and Parquet hold 63 bits.
MAX_SEED = 2**63 - 1
#: Workers (threads or processes) per usable core, for every command that flies in parallel: flights
#: are CPU-bound, so more only add memory (~165 MB a process) and wait.
WORKERS_PER_CORE = 4
#: A flight's memory (record, references, disturbances, the result's copies), checked before it starts.
MAX_FLIGHT_BYTES = 2 * 2**30
#: A scenario file's size (the paper's are ~3 kB); an endless device behind a link is refused at this.
MAX_SCENARIO_FILE_BYTES = 1 * 2**20
#: A disturbance or trajectory wave's frequency, rad/s (the second derivative carries frequency^2).
MAX_WAVE_FREQUENCY = 1e6
#: A scenario's disturbance accelerations times ``disturbance_scale``, m/s^2 or rad/s^2: 1e5 g, past
#: anything a vehicle survives, and far below where MuJoCo's integrator overflows and resets.
MAX_DISTURBANCE = 1e6
#: A sensor's noise figure (a standard deviation, a noise density, a bias walk) in its SI unit: a
#: million metres or radians is no sensor, and the filters' variances (squares) and their products stay
#: far from overflow.
MAX_SENSOR_NOISE = 1e6
#: A sensor's latency, control steps (each held in the stage's memory).
MAX_LATENCY_STEPS = 10_000
#: Flights in one command's work (a sweep, a study, a ranking): a sweep's table is held in memory (~1 kB
#: a flight), and two million flights of the paper's 40 s are days of both cores.
MAX_FLIGHTS = 2_000_000


def check_seed(seed: object, parameter: str = "seed") -> int:
    ok = isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and 0 <= int(seed) <= MAX_SEED
    require(ok, parameter, "an integer in [0, 2**63 - 1]", seed)
    return int(seed)  # type: ignore[arg-type]


def check_duration(duration: float, parameter: str = "duration", *, above: float = 0.0, above_name: str = "") -> float:
    """A flight length in (``above``, MAX_DURATION] s; ``above_name`` says what the lower bound is."""
    ok = isinstance(duration, numbers.Real) and not isinstance(duration, bool) and math.isfinite(duration) and above < duration <= MAX_DURATION
    low = f"{above_name} = {above:g}" if above_name else f"{above:g}"
    require(ok, parameter, f"in ({low}, {MAX_DURATION:g}] s", duration)
    return float(duration)


def check_physics_dt(dt: float, parameter: str = "physics_dt") -> float:
    ok = isinstance(dt, numbers.Real) and not isinstance(dt, bool) and MIN_PHYSICS_DT <= dt <= MAX_PHYSICS_DT
    require(ok, parameter, f"in [{MIN_PHYSICS_DT:g}, {MAX_PHYSICS_DT:g}] s", dt)
    return float(dt)


def check_control_dt(control_dt: float, physics_dt: float, parameter: str = "control_dt") -> int:
    """The number of physics steps per control step (``control_dt`` a whole multiple of ``physics_dt``)."""
    ok = isinstance(control_dt, numbers.Real) and not isinstance(control_dt, bool) and math.isfinite(control_dt)
    require(ok and physics_dt <= control_dt <= MAX_CONTROL_DT, parameter, f"in [physics_dt = {physics_dt:g} s, {MAX_CONTROL_DT:g} s]", control_dt)
    ratio = control_dt / physics_dt
    substeps = round(ratio)
    require(abs(ratio - substeps) < 1e-9, parameter, f"a whole multiple of physics_dt = {physics_dt:g} s", control_dt)
    require(substeps <= MAX_SUBSTEPS, f"{parameter} / physics_dt", f"<= {MAX_SUBSTEPS:,} physics steps per control step", substeps)
    return substeps


def _real(v: object) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


def check_flight_draws(*, inertia_variation: object = 0.0, mass_variation: object = 0.0, disturbance_scale: object = 1.0,
                       disturbance_time_shift: object = 0.0, start_offset: object = (0.0,) * 6) -> tuple[float, float, float, float, tuple[float, ...]]:  # fmt: skip
    """The numbers a flight's vehicle, disturbance and start are drawn with, checked as fly checks them
    (a string, None or NaN is one line naming the parameter, not a TypeError); returned as floats."""
    require(_real(inertia_variation) and 0.0 <= inertia_variation < 1.0, "inertia_variation", "in [0, 1)", inertia_variation)  # type: ignore[operator]
    require(_real(mass_variation) and 0.0 <= mass_variation < 1.0, "mass_variation", "in [0, 1)", mass_variation)  # type: ignore[operator]
    require(_real(disturbance_scale) and disturbance_scale >= 0.0, "disturbance_scale", ">= 0 and finite", disturbance_scale)  # type: ignore[operator]
    require(_real(disturbance_time_shift), "disturbance_time_shift", "finite", disturbance_time_shift)
    offset = tuple(start_offset) if isinstance(start_offset, (list, tuple)) else ()
    require(len(offset) == 6 and all(_real(v) for v in offset), "start_offset", "6 finite values", start_offset)
    return (float(inertia_variation), float(mass_variation), float(disturbance_scale), float(disturbance_time_shift),  # type: ignore[arg-type]
            tuple(float(v) for v in offset))  # fmt: skip


def check_num_envs(num_envs: object, vehicle_bytes: int, parameter: str = "num_envs") -> int:
    """The vehicles of a vector environment: an integer in [1, MAX_FLIGHT_BYTES / one vehicle's state]
    (its memory, N x ``vehicle_bytes``, is known before the first step)."""
    limit = max(1, MAX_FLIGHT_BYTES // max(1, int(vehicle_bytes)))
    ok = isinstance(num_envs, numbers.Integral) and not isinstance(num_envs, bool) and 1 <= int(num_envs) <= limit
    require(ok, parameter, f"an integer in [1, {limit:,}] ({MAX_FLIGHT_BYTES // 2**30} GiB / {int(vehicle_bytes):,} bytes a vehicle)", num_envs)
    return int(num_envs)  # type: ignore[arg-type]


def check_threads(threads: object, num_envs: int, parameter: str = "threads") -> int:
    """Threads of a vector environment: an integer in [1, min(num_envs, WORKERS_PER_CORE x the usable cores)]."""
    limit = max(1, min(int(num_envs), WORKERS_PER_CORE * usable_cores()))
    ok = isinstance(threads, numbers.Integral) and not isinstance(threads, bool) and 1 <= int(threads) <= limit
    require(ok, parameter, f"an integer in [1, {limit}] (at most one per sub-environment, {WORKERS_PER_CORE} per usable core)", threads)
    return int(threads)  # type: ignore[arg-type]


def check_disturbance_scale(scale: float, peak: float, parameter: str = "disturbance_scale") -> float:
    """``scale`` (finite, >= 0: :func:`check_flight_draws`) times ``peak``, the largest magnitude the
    scenario's disturbances reach (:attr:`quadctl.scenarios.Scenario.disturbance_peak`), within
    :data:`MAX_DISTURBANCE`: checked before the tables are evaluated, so that 1e308 is one line."""
    if peak > 0.0:
        require(scale <= MAX_DISTURBANCE / peak, parameter,
                f"<= {MAX_DISTURBANCE / peak:.6g} here (the scenario's disturbances reach {peak:g} m/s^2 or rad/s^2, scaled at most {MAX_DISTURBANCE:g})",
                scale)  # fmt: skip
    return scale


def check_flights(count: int, parameter: str, value: object, per: int = 1, what: str = "") -> None:
    """``count`` flights (``value`` of ``parameter`` x ``per`` flights each) within :data:`MAX_FLIGHTS`."""
    bound = f"<= {MAX_FLIGHTS // max(per, 1):,}{' here (' + what + ')' if what else ''}: at most {MAX_FLIGHTS:,} flights in one run"
    require(count <= MAX_FLIGHTS, parameter, bound, value)


def usable_cores() -> int:
    """The cores this process may run on (its affinity mask; every core where there is none)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def check_workers(workers: object, parameter: str = "workers") -> int | None:
    """None (one per usable core) or an integer in [1, WORKERS_PER_CORE x the usable cores]: the one
    bound of every command's ``--workers`` / ``--processes``."""
    if workers is None:
        return None
    limit = WORKERS_PER_CORE * usable_cores()
    ok = isinstance(workers, numbers.Integral) and not isinstance(workers, bool) and 1 <= int(workers) <= limit
    require(ok, parameter, f"an integer in [1, {limit}] ({WORKERS_PER_CORE} x the {usable_cores()} usable cores: flights are CPU-bound)", workers)
    return int(workers)  # type: ignore[arg-type]


check_processes = check_workers  # compare's and reproduce's --processes: the same bound


__all__ = [name for name in dir() if name.isupper() or name.startswith("check_")] + ["usable_cores"]
