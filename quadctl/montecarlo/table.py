"""The sweep table: one row per flight (:data:`COLUMNS`), and the flight of one row (:func:`flight_row`)."""

from __future__ import annotations

import dataclasses
import math
import time as wallclock
from collections.abc import Iterable, Mapping
from typing import Any

from quadctl.metrics import ESI_STATES, INPUTS
from quadctl.montecarlo.sampling import Perturbations, check_fly_options, draw_sample, sample_fly_arguments
from quadctl.result import FlightResult
from quadctl.runner import fly
from quadctl.stages.onboard import SENSOR_PARAMETERS

ID_COLUMNS = ("controller", "scenario", "sample_id", "seed", "flight_seed")
PERTURBATION_COLUMNS = (
    "inertia_variation",  # the configured ranges (constant over a sweep), then what was drawn
    "mass_variation",
    "mass",  # kg, the flown vehicle
    "J_xx",  # kg m^2
    "J_yy",
    "J_zz",
    "disturbance_scale",
    "disturbance_time_shift",  # s: the disturbance is played as d(t + shift)
    "start_dx",  # m
    "start_dy",
    "start_dz",
    "start_dphi",  # rad
    "start_dtheta",
    "start_dpsi",
    "noise_position",  # sensor-noise standard deviations (the noise itself comes from flight_seed)
    "noise_attitude",
    "noise_velocity",
    "noise_rate",
    "wind_speed",  # m/s, the mean wind (quadctl.montecarlo.sampling.Perturbations)
    "wind_direction",  # rad
    "turbulence_w20",  # m/s, Dryden intensity
    "gust_amplitude",  # m/s
    "gust_direction",  # rad
    "gust_time",  # s
)
#: The flown imu and mocap (a scenario file's [[stage]]s, drawn per flight where it gives distributions,
#: quadctl.stages.draws); NaN for a sensor the flight does not fly, or a rate of once a control step.
SENSOR_COLUMNS = SENSOR_PARAMETERS
METRIC_COLUMNS = (
    *(f"esi_{s}" for s in ESI_STATES),
    *(f"iau_{u}" for u in INPUTS),
    *(f"iadu_{u}" for u in INPUTS),
    "max_position_error",
    "saturated_fraction",
)
STATUS_COLUMNS = ("status", "failure_time", "failure_quantity", "message", "wall_s")
COLUMNS = (*ID_COLUMNS, *PERTURBATION_COLUMNS, *SENSOR_COLUMNS, *METRIC_COLUMNS, *STATUS_COLUMNS)
STATUSES = ("ok", "diverged", "error")
# wall_s is the one column that is not a function of (controller, scenario, seed, sample id, options)
NONDETERMINISTIC_COLUMNS = ("wall_s",)
_STR_COLUMNS = ("controller", "scenario", "status", "failure_quantity", "message")
_INT_COLUMNS = ("sample_id", "seed", "flight_seed")


def metric_columns(result: FlightResult) -> dict[str, float]:
    """The metric columns of a flight (:data:`METRIC_COLUMNS`)."""
    m = result.metrics()
    row = {f"esi_{k}": float(v) for k, v in m.esi.items()}
    row.update({f"iau_{k}": float(v) for k, v in m.iau.items()})
    row.update({f"iadu_{k}": float(v) for k, v in m.iadu.items()})
    row["max_position_error"] = float(m.max_position_error)
    row["saturated_fraction"] = float(m.saturated_fraction)
    return row


def error_row(controller: str, scenario: Any, seed: int, sample_id: int, message: str = "") -> dict[str, Any]:
    """The row of a flight that raised (or was never flown): status "error", everything else NaN."""
    row: dict[str, Any] = {c: math.nan for c in COLUMNS}
    name = scenario.name if hasattr(scenario, "name") else str(scenario)  # not getattr's default: a Scenario's repr is long
    row.update(controller=controller, scenario=name, sample_id=sample_id, seed=seed, flight_seed=-1)
    row.update(status="error", failure_quantity="", message=message)
    return row


@dataclasses.dataclass(frozen=True)
class SweepJob:
    """What every flight of a sweep shares; sent to each worker once. ``scenario`` is the loaded
    Scenario (a file is read once, by the client, so an edit during the sweep cannot reach it)."""

    scenario: Any
    perturbations: Perturbations
    seed: int
    fly_options: Mapping[str, Any]
    scenario_argument: str | None = None  # the name or file it was loaded from (for the workers' warm-up)


def fly_key(job: SweepJob, key: tuple[str, int]) -> dict[str, Any]:
    """The row of the (controller, sample id) pair ``key`` of the sweep ``job`` (what the executor
    runs for each flight of a sweep)."""
    return flight_row(key[0], job.scenario, job.perturbations, job.seed, key[1], job.fly_options)


def warm_flight(controller: str, job: SweepJob) -> bool:
    """A 0.2 s flight of sample 0 of ``controller`` with the sweep's options: loads its compiled step
    (from numba's cache, or compiles it) before a sweep's threads or workers fly. Whether it ran as one
    compiled loop (``info["loop"]["whole_flight"]``): then its loop releases the GIL."""
    short = dataclasses.replace(job.scenario, duration=min(0.2, job.scenario.duration), transient=0.0)
    options = dict(job.fly_options)
    try:
        sample = draw_sample(job.perturbations, job.seed, 0, options.get("vehicle", "paper"))
        result = fly(controller, short, **sample_fly_arguments(job.perturbations, sample), **options)
    except Exception:  # noqa: BLE001  the sweep's own flights report what is wrong, one row each
        return True
    return bool(result.info["loop"]["whole_flight"])


def flight_row(
    controller: str,
    scenario: Any,
    perturbations: Perturbations,
    seed: int,
    sample_id: int,
    fly_options: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Fly one sample and return its row; never raises for a flight (an exception gives status
    "error" and its message). Metrics are NaN unless the flight is "ok"."""
    fly_options = dict(fly_options or {})
    row = error_row(controller, scenario, seed, sample_id)
    began = wallclock.perf_counter()
    try:
        sample = draw_sample(perturbations, seed, sample_id, fly_options.get("vehicle", "paper"))
        row.update(sample)
        check_fly_options(fly_options)
        result = fly(controller, scenario, **sample_fly_arguments(perturbations, sample), **fly_options)
        row["scenario"] = result.scenario
        row.update(result.info.get("sensors", {}))
        row["status"] = result.status
        if result.ok:
            row.update(metric_columns(result))
        else:
            failure = result.failure or {}
            row["failure_time"] = float(failure.get("time", math.nan))
            row["failure_quantity"] = str(failure.get("quantity", ""))
            row["message"] = str(failure.get("message", ""))
    except Exception as exc:  # noqa: BLE001  the sweep records it and goes on
        row["status"] = "error"
        row["message"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = wallclock.perf_counter() - began
    return row


def arrow_schema():
    """The pyarrow schema of the table: strings, int64 ids, float64 everything else."""
    import pyarrow as pa

    return pa.schema([(c, pa.string() if c in _STR_COLUMNS else pa.int64() if c in _INT_COLUMNS else pa.float64()) for c in COLUMNS])


def rows_table(rows: Iterable[Mapping[str, Any]]):
    """Rows as a pyarrow Table of :data:`COLUMNS` (what a batch of flights travels and is stored as)."""
    import pyarrow as pa

    rows = list(rows)
    columns = {}
    for c in COLUMNS:
        values = [r.get(c, math.nan) for r in rows]
        if c in _STR_COLUMNS:
            values = ["" if isinstance(v, float) and math.isnan(v) else str(v) for v in values]
        columns[c] = values
    return pa.Table.from_pydict(columns, schema=arrow_schema())


def results_frame(rows: Iterable[Mapping[str, Any]]):
    """The sweep table from rows: the columns of :data:`COLUMNS` in order, fixed dtypes,
    sorted by (controller, sample_id)."""
    import pandas as pd

    rows = list(rows)
    return typed_frame(pd.DataFrame([{c: r.get(c, math.nan) for c in COLUMNS} for r in rows], columns=list(COLUMNS)))


def typed_frame(df):
    """``df`` (of :data:`COLUMNS`) with the table's dtypes, sorted by (controller, sample_id)."""
    df = df[list(COLUMNS)].copy()
    for c in COLUMNS:
        if c in _STR_COLUMNS:
            df[c] = df[c].fillna("").astype(str)
        elif c in _INT_COLUMNS:
            df[c] = df[c].astype("int64")
        else:
            df[c] = df[c].astype("float64")
    return df.sort_values(["controller", "sample_id"], kind="stable").reset_index(drop=True)
