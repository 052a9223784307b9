"""FlightResult: exact .npz round-trip, the DataFrame view, metrics from its own arrays, and a
diverged flight's partial record."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadctl.errors import ConfigError
from quadctl.result import DISTURBANCE_FIELDS, FlightResult
from quadctl.runner import DivergenceLimits, fly
from quadctl.scenarios import get_scenario
from quadctl.state import COMMAND_FIELDS, REFERENCE_FIELDS, STATE_FIELDS

ARRAYS = ("time", "states", "references", "commands", "applied", "disturbances", "signals")
META = ("controller", "scenario", "plant", "dt", "signal_names", "status", "failure", "info")


@pytest.fixture(scope="module")
def flight() -> FlightResult:
    return fly("ndob-afntsm", "1", plant="analytic")


@pytest.fixture(scope="module")
def diverged() -> FlightResult:
    return fly("ndob-afntsm", "1", plant="mujoco", disturbance_scale=200.0)


def _assert_identical(a: FlightResult, b: FlightResult) -> None:
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), f"{name} differs"  # bit for bit (NaN-safe)
    for name in META:
        assert getattr(a, name) == getattr(b, name), name


@pytest.mark.flight  # the tier rule cannot see it (docs/testing.md)
@pytest.mark.parametrize("which", ["flight", "diverged"])
def test_save_load_round_trip_is_exact(which, request, tmp_path):
    r = request.getfixturevalue(which)
    path = r.save(tmp_path / f"{which}.npz")
    back = FlightResult.load(path)
    _assert_identical(r, back)
    assert back.metrics().to_dict() == r.metrics().to_dict() or not r.ok
    # and a second trip changes nothing either
    _assert_identical(back, FlightResult.load(back.save(tmp_path / "again.npz")))


def test_load_of_a_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        FlightResult.load(tmp_path / "nope.npz")


def test_to_pandas_one_row_per_sample_with_named_columns(flight):
    df = flight.to_pandas()
    assert len(df) == len(flight) == len(flight.time)
    assert np.array_equal(df.index.to_numpy(), flight.time)
    expected = (
        list(STATE_FIELDS) + [f"{n}_ref" for n in REFERENCE_FIELDS] + [f"{n}_cmd" for n in COMMAND_FIELDS]
        + [f"{n}_applied" for n in COMMAND_FIELDS] + list(DISTURBANCE_FIELDS) + list(flight.signal_names)
    )  # fmt: skip
    assert list(df.columns) == expected
    # each column is its array, unchanged
    assert np.array_equal(df[list(STATE_FIELDS)].to_numpy(), flight.states)
    assert np.array_equal(df["psi_ref"].to_numpy(), flight.references[:, REFERENCE_FIELDS.index("psi")])
    assert np.array_equal(df["u1_applied"].to_numpy(), flight.applied[:, 0])
    assert np.array_equal(df["d_y"].to_numpy(), flight.disturbances[:, 1])
    assert np.array_equal(df["sigma_x"].to_numpy(), flight.signal("sigma_x"))


def test_metrics_equal_a_recomputation_from_the_arrays(flight):
    """ESI (80) over the Remark 6 windows, IAU/IADU (81) of the applied inputs, from the raw arrays."""
    m = flight.metrics()
    dt, t = flight.dt, flight.time
    windows = get_scenario("1").steady_windows()
    assert [tuple(w) for w in flight.info["steady_windows"]] == windows
    mask = np.zeros(len(t), dtype=bool)
    for a, b in windows:
        mask |= (t >= a) & (t < b)
    pos_err = flight.states[:, 0:3] - flight.references[:, 0:3]
    names = list(flight.signal_names)
    desired = np.column_stack([flight.signals[:, names.index("phi_d")], flight.signals[:, names.index("theta_d")], flight.references[:, 9]])
    att_err = np.angle(np.exp(1j * (flight.states[:, 3:6] - desired)))  # wrapped to (-pi, pi]
    errors = np.column_stack([pos_err, att_err])
    for i, name in enumerate(("x", "y", "z", "phi", "theta", "psi")):
        expected = float(np.sum(errors[mask, i] ** 2) * dt)
        assert m.esi[name] == pytest.approx(expected, rel=1e-12), name
    for i, name in enumerate(("u1", "u2", "u3", "u4")):
        u = flight.applied[:, i]
        assert m.iau[name] == pytest.approx(float(np.abs(u).sum() * dt), rel=1e-12), name
        assert m.iadu[name] == pytest.approx(float(np.abs(np.diff(u)).sum()), rel=1e-12), name
    assert m.max_position_error == pytest.approx(float(np.linalg.norm(pos_err[mask], axis=1).max()), rel=1e-14)
    star = flight.signals[:, [names.index(n) for n in ("ux_star", "uy_star", "uz_star")]]
    sat = flight.signals[:, [names.index(n) for n in ("ux", "uy", "uz")]]
    torque_star = flight.signals[:, [names.index(n) for n in ("u1_star", "u2_star", "u3_star", "u4_star")]]
    hit = (star != sat).any(axis=1) | (torque_star != flight.commands).any(axis=1)
    assert m.saturated_fraction == pytest.approx(hit.mean(), abs=1e-15)
    assert 0.0 < m.saturated_fraction < 1.0  # the climb from the origin saturates, the rest does not all


def test_recorded_reference_and_disturbance_are_the_scenarios(flight):
    scen = get_scenario("1")
    assert np.array_equal(flight.time, np.arange(len(flight)) * flight.dt)
    assert len(flight) == math.ceil(scen.duration / flight.dt - 1e-9)
    assert np.array_equal(flight.references, scen.reference(flight.time))
    assert np.array_equal(flight.disturbances, scen.disturbances(flight.time))


def test_diverged_flight_keeps_samples_up_to_failure(diverged):
    r = diverged
    assert r.status == "diverged" and not r.ok
    assert set(r.failure) == {"time", "quantity", "message"}
    assert r.failure["quantity"] in ("position", "attitude", "state")
    assert r.failure["time"] > 0.0 and f"{r.failure['time']:.3f}" in r.failure["message"]
    # sample k is the state at k dt; the check that fails reads the state at failure time, unrecorded
    assert abs(len(r) - r.failure["time"] / r.dt) <= 1.0
    for name in ARRAYS:
        assert getattr(r, name).shape[0] == len(r), name
        assert np.isfinite(getattr(r, name)).all(), name
    # the last kept sample was still inside the divergence limits (else the flight stops earlier)
    lim = DivergenceLimits()
    last_err = np.abs(r.states[-1, 0:3] - r.references[-1, 0:3]).sum()
    assert last_err <= lim.max_position_error
    assert np.abs(r.states[-1, 3:5]).max() <= lim.max_tilt
    # and the recorded samples are the flight's, not padding: the disturbance is 200 x eq. (78)
    assert np.allclose(r.disturbances, 200.0 * get_scenario("1").disturbances(r.time), rtol=1e-15, atol=0.0)


def test_actuator_limits_come_from_the_flown_vehicle_then_the_nominal_then_the_defaults():
    import dataclasses

    from quadctl.params import ActuatorLimits
    from quadctl.runner import fly
    from quadctl.scenarios import get_scenario

    r = fly("pid", dataclasses.replace(get_scenario("1"), duration=3.0))
    assert r.actuator_limits() == ActuatorLimits()
    r.info["vehicle"] = {"limits": {"thrust_min": 0.5, "thrust_max": 20.0, "torque_max": [0.3, 0.4, 0.1]}}
    assert r.actuator_limits() == ActuatorLimits(0.5, 20.0, (0.3, 0.4, 0.1))
    r.info["vehicle"] = {"limits": {"thrust_max": 20.0}}  # damaged: falls back to the nominal vehicle
    r.info["nominal"] = {"limits": {"thrust_min": 0.0, "thrust_max": 22.0, "torque_max": [1.0, 1.0, 0.5]}}
    assert r.actuator_limits() == ActuatorLimits(0.0, 22.0, (1.0, 1.0, 0.5))


def test_the_loader_says_is_a_directory_not_does_not_exist(tmp_path):
    with pytest.raises(ConfigError, match="is a directory") as info:
        FlightResult.load(tmp_path)
    assert "does not exist" not in str(info.value)
