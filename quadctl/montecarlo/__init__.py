"""Monte Carlo sweeps: many flights of several controllers under random perturbations, in parallel.

Every sample draws all of its perturbations from a stream of its own,
``np.random.default_rng([seed, sample_id])``, so a sample replays alone and exactly
(:func:`fly_sample`, ``quadctl fly --sample ID``), and the same sample id gives every controller the
same vehicle, disturbance and start. :func:`run_montecarlo` flies (controller, sample id) pairs on
the executor (quadctl.executor: threads, processes, a local dask cluster it starts and closes, a cluster at
``tcp://...``, or in-process), many flights per task, writes each finished batch as it arrives into a
locked sweep directory that records everything defining its flights, resumes an interrupted sweep and
returns one row per flight (:data:`COLUMNS`, docs/montecarlo.md). :func:`summarize`,
:func:`summary_markdown` and :func:`plot_montecarlo` turn the table into statistics and plots.

Modules: ``sampling`` (Perturbations, draw_sample, fly_sample), ``table`` (columns, flight_row),
``sweep`` (run_montecarlo, dask and serial execution, signals), ``store`` (the sweep directory),
``fingerprint`` (what defines a sweep), ``warm`` (the workers' fork server), ``stats`` (summaries,
plots), ``throughput`` (sweep against the physics limit), ``cli`` (``quadctl montecarlo`` and ``fly --sample``). The names below are
imported on first use, so ``import quadctl.montecarlo`` (done by the CLI's parser) stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "sampling": ("Perturbations", "draw_sample", "fly_sample", "sample_fly_arguments"),
    "table": (
        "COLUMNS",
        "METRIC_COLUMNS",
        "NONDETERMINISTIC_COLUMNS",
        "PERTURBATION_COLUMNS",
        "SENSOR_COLUMNS",
        "STATUSES",
        "flight_row",
        "metric_columns",
        "results_frame",
    ),
    "sweep": ("SweepInterrupted", "run_montecarlo"),
    "throughput": ("measure_sweep_throughput",),
    "stats": ("SUMMARY_COLUMNS", "plot_montecarlo", "summarize", "summary_markdown"),
    "options": ("parse_range", "parse_sensor_noise", "perturbations_from_args"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)

if TYPE_CHECKING:
    from quadctl.montecarlo.options import parse_range, parse_sensor_noise, perturbations_from_args
    from quadctl.montecarlo.sampling import Perturbations, draw_sample, fly_sample, sample_fly_arguments
    from quadctl.montecarlo.stats import SUMMARY_COLUMNS, plot_montecarlo, summarize, summary_markdown
    from quadctl.montecarlo.sweep import SweepInterrupted, run_montecarlo
    from quadctl.montecarlo.throughput import measure_sweep_throughput
    from quadctl.montecarlo.table import (
        COLUMNS,
        METRIC_COLUMNS,
        NONDETERMINISTIC_COLUMNS,
        PERTURBATION_COLUMNS,
        SENSOR_COLUMNS,
        STATUSES,
        flight_row,
        metric_columns,
        results_frame,
    )


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'quadctl.montecarlo' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"quadctl.montecarlo.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
