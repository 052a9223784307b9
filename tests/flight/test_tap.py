"""``record_every`` keeps fewer rows, never other numbers: a thinned flight's metrics are accumulated in
the loop from every control step (quadctl.flight.tap), equal to the full record's to rounding (the
full record's sums are numpy's pairwise ones, the loop's run in step order), on the compiled and the
Python paths bit for bit, and a flight that keeps every step is unchanged (no tap)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadctl import fly
from quadctl.result import FlightResult
from quadctl.runner import DivergenceLimits

FLIGHT = dict(duration=8.0)


def _flat(m) -> dict[str, float]:
    d = m.to_dict()
    out = {f"{k}_{a}": v for k in ("esi", "iau", "iadu") for a, v in d[k].items()}
    out.update(max_position_error=d["max_position_error"], saturated_fraction=d["saturated_fraction"])
    return out


def _close(a: dict[str, float], b: dict[str, float], rel: float) -> None:
    for k in a:
        if math.isnan(a[k]):
            assert math.isnan(b[k]), k
        else:
            assert b[k] == pytest.approx(a[k], rel=rel, abs=1e-12), k


@pytest.mark.parametrize("controller", ["ndob-afntsm", "pid"])
def test_record_every_metrics_are_accumulated_from_every_control_step(controller):
    full = fly(controller, "2", **FLIGHT)
    reference = _flat(full.metrics())
    assert "accumulated_metrics" not in full.info  # every step kept: the metrics of the record, as always
    for every in (7, 100, 10**9):
        thin = fly(controller, "2", record_every=every, **FLIGHT)
        assert len(thin) == -(-len(full) // every)
        _close(reference, _flat(thin.metrics()), rel=1e-9)
        assert thin.metrics().saturated_fraction <= 1.0


def test_record_every_thinned_record_alone_would_give_other_metrics():
    """The property the tap exists for: the staircase of every 100th step is not the flight's."""
    full = fly("ndob-afntsm", "2", **FLIGHT)
    thin = fly("ndob-afntsm", "2", record_every=100, **FLIGHT)
    info = {k: v for k, v in thin.info.items() if k != "accumulated_metrics"}
    record_only = FlightResult(**{**{f: getattr(thin, f) for f in ("controller", "scenario", "plant", "dt", "time", "references", "disturbances",
                                  "states", "commands", "applied", "signals", "measured", "signal_spec", "status", "failure")}, "info": info})  # fmt: skip
    assert record_only.metrics().iadu["u2"] < 0.5 * full.metrics().iadu["u2"]
    assert thin.metrics().iadu["u2"] == pytest.approx(full.metrics().iadu["u2"], rel=1e-9)


def test_record_every_metrics_compiled_and_python_paths_are_bit_identical():
    compiled = fly("ndob-afntsm", "2", record_every=50, **FLIGHT)
    python = fly("ndob-afntsm", "2", record_every=50, python_loop=True, **FLIGHT)
    assert compiled.info["loop"]["compiled"] and not python.info["loop"]["compiled"]
    assert compiled.info["accumulated_metrics"] == python.info["accumulated_metrics"]
    assert np.array_equal(compiled.states, python.states)


def test_record_every_metrics_of_a_diverged_flight_cover_the_steps_flown():
    full = fly("pid", "2", limits=DivergenceLimits(max_tilt=0.05), **FLIGHT)  # stopped at a tilt the flight reaches early
    thin = fly("pid", "2", limits=DivergenceLimits(max_tilt=0.05), record_every=10, **FLIGHT)
    assert full.status == thin.status == "diverged"
    _close(_flat(full.metrics()), _flat(thin.metrics()), rel=1e-9)


def test_record_every_metrics_survive_save_and_load(tmp_path):
    thin = fly("pid", "2", record_every=100, **FLIGHT)
    thin.save(tmp_path / "f.npz")
    assert _flat(FlightResult.load(tmp_path / "f.npz").metrics()) == _flat(thin.metrics())
