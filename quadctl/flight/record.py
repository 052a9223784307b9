"""The flight record and the checks every control step makes, on both paths of the loop.

The record is one float64 array, a row per control step, laid out by :data:`RECORD` (true state,
the controller's command, the applied command), then the measured state when the flight has sensor
stages, then the controller's signals. :data:`LIMITS` holds the flight's constants the step reads.
"""

from __future__ import annotations

import math
from typing import Any

from quadctl.njit import njit

from quadctl.errors import CommandError, SimulationError
from quadctl.layout import index_layout
from quadctl.state import COMMAND_FIELDS, REFERENCE, STATE, STATE_FIELDS

RECORD = index_layout("Record", STATE_FIELDS + COMMAND_FIELDS + tuple(f"applied_{c}" for c in COMMAND_FIELDS))
STATE_AT, COMMAND_AT, APPLIED_AT, MEASURED_AT = RECORD.x, RECORD.u1, RECORD.applied_u1, len(RECORD)
LIMITS = index_layout(
    "FlightLimits",
    (
        "max_position_error",
        "max_tilt",
        "substeps",
        "control_dt",
        "measured_at",
        "signals_at",
        "signals_from",
        *(f"lower_{c}" for c in COMMAND_FIELDS),
        *(f"upper_{c}" for c in COMMAND_FIELDS),
    ),
)


def record_width(sensors: bool, signals: int) -> int:
    """Columns of a record row: :data:`RECORD`, the measured state with sensor stages, the kept signals."""
    return MEASURED_AT + (12 if sensors else 0) + signals


def record_rows(steps: int, every: int) -> int:
    """Rows of the record of ``steps`` control steps keeping every ``every``-th (steps 0, every, ...)."""
    return -(-steps // every)


def flight_bytes(
    steps: int,
    substeps: int,
    *,
    every: int = 1,
    sensors: bool = False,
    signals: int,
    disturbance_columns: int = 6,
    tables: bool = True,
    own_disturbances: bool = False,
) -> int:
    """The most bytes of arrays a flight holds at once (what :func:`quadctl.runner.fly` allocates for
    ``steps`` control steps of ``substeps`` physics steps): the references (12 a step), the control
    times and the disturbance rows (one a physics step), with either the set-up's columns (the physics
    times when a control step holds several physics steps, and the scenario's signals evaluating one
    column: :data:`SIGNAL_SCRATCH_COLUMNS`) or the loop's record (its kept rows and a scratch row).
    The result's arrays are views of these, so a finished flight keeps the loop's share less the
    scratch row. ``tables`` False: the scenario's tables are shared with an earlier flight
    (:func:`quadctl.scenarios.scenario.flight_tables`), so the flight allocates only its record;
    ``own_disturbances``: it also makes its own disturbance rows of ``disturbance_columns`` (scaled, or
    with the world's added) beside the shared ones. Not counted: the model, plant and controller
    (about 0.1 MB, whatever the length)."""
    record = (record_rows(steps, every) + 1) * record_width(sensors, signals)
    own = steps * substeps * disturbance_columns if own_disturbances else 0
    if not tables:
        return 8 * (own + record)
    physics_times = steps * substeps if substeps > 1 else 0  # one physics step a control step: the control times serve
    setup = physics_times + SIGNAL_SCRATCH_COLUMNS * steps * substeps
    return 8 * (steps * (len(REFERENCE) + 1) + steps * substeps * 6 + own + max(record, setup))


#: Columns a piecewise signal holds while it evaluates one (quadctl.trajectories.signals: the piece's
#: result, its argument, sine and scaled sine, and the signal's output).
SIGNAL_SCRATCH_COLUMNS = 5


#: Codes 1-3 of :func:`divergence_code`; NAN_COMMAND + i: command U_i is NaN.
NOT_FINITE, POSITION, TILT, NAN_COMMAND = 1, 2, 3, 10


@njit(cache=True, inline="always")
def divergence_code(s, r, max_err, max_tilt):
    """0, or why the flight stops: 1 the state is not finite, 2 the position error (sum of |axis
    errors|) exceeds ``max_err``, 3 |phi| or |theta| exceeds ``max_tilt``."""
    total = 0.0
    for i in range(12):
        total += s[i]
    if total != total or abs(total) == math.inf:
        return 1
    if abs(s[STATE.x] - r[REFERENCE.x]) + abs(s[STATE.y] - r[REFERENCE.y]) + abs(s[STATE.z] - r[REFERENCE.z]) > max_err:
        return 2
    if abs(s[STATE.phi]) > max_tilt or abs(s[STATE.theta]) > max_tilt:
        return 3
    return 0


def failure_of(code: int, t: float, plant_time: float, max_position_error: float, max_tilt: float) -> SimulationError:
    """The error a step's code stands for (the same text on both paths)."""
    if code >= NAN_COMMAND:
        channel = code - NAN_COMMAND
        return CommandError(f"command U{channel} is NaN", time=plant_time, quantity=f"U{channel}")
    if code == NOT_FINITE:
        return SimulationError("the state is not finite", time=t, quantity="state")
    if code == POSITION:
        return SimulationError(f"position error exceeded {max_position_error:g} m", time=t, quantity="position")
    return SimulationError(f"tilt exceeded {max_tilt:g} rad", time=t, quantity="attitude")


def failure_dict(exc: SimulationError) -> dict[str, Any]:
    return {"time": exc.time, "quantity": exc.quantity, "message": str(exc)}


__all__ = [
    "flight_bytes",
    "record_width",
    "record_rows",
    "RECORD",
    "LIMITS",
    "STATE_AT",
    "COMMAND_AT",
    "APPLIED_AT",
    "MEASURED_AT",
    "divergence_code",
    "failure_of",
    "failure_dict",
    "NAN_COMMAND",
]
