"""The second vehicle: the Crazyflie's MJCF holds the published numbers and flies by closed forms; the
paper's scenarios scale to it exactly by the documented rule; --vehicle reaches fly, montecarlo and
the dm_control environment; a vehicle's shipped gains are the defaults quadctl fly flies."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from quadctl.cli import main
from quadctl.errors import ConfigError, UnknownNameError
from quadctl.model import build_model
from quadctl.runner import fly, nominal_params
from quadctl.scenarios import get_scenario

# Förster 2015 (mass, inertia diagonal, arm, torque/thrust); RotorPy / Bitcraze (k_f, Omega_max)
MASS, INERTIA, ARM, KAPPA, KF, OMEGA_MAX = 0.027, (16.571710e-6, 16.655602e-6, 29.261652e-6), 0.046, 0.005964552, 2.3e-8, 2500.0


def test_crazyflie_model_holds_the_published_numbers_and_the_x_frame_limits():
    p = nominal_params("crazyflie")
    assert p.name == "crazyflie" and p.mass == MASS and p.inertia == INERTIA and p.gravity == 9.81
    t_max = KF * OMEGA_MAX**2  # per rotor
    assert p.limits.thrust_max == pytest.approx(4.0 * t_max, rel=1e-12)
    roll = 2.0 * (ARM / math.sqrt(2.0)) * t_max  # two rotors full, two off, moment arm d / sqrt 2
    assert p.limits.torque_max[0] == pytest.approx(roll, rel=1e-4) and p.limits.torque_max[1] == pytest.approx(roll, rel=1e-4)
    assert p.limits.torque_max[2] == pytest.approx(2.0 * KAPPA * t_max, rel=1e-4)
    assert p.limits.thrust_max / (p.mass * p.gravity) == pytest.approx(2.171, abs=1e-3)  # thrust to weight
    assert nominal_params().name == "paper" and nominal_params().mass == 1.5  # the paper's vehicle unchanged


def test_crazyflie_falls_and_rolls_by_the_closed_forms_of_eq6():
    """U = 0: v_z(t) = -(g/k)(1 - e^{-kt}); a roll torque U2 alone: J w' = U2 - k4 w, w = (U2/k4)(1 - e^{-k4 t/J})."""
    model, p = build_model("body", vehicle="crazyflie", timestep=0.001)
    data = mujoco.MjData(model)
    for _ in range(1000):
        mujoco.mj_step(model, data)
    k, g = p.drag_linear[2], p.gravity
    assert data.qvel[2] == pytest.approx(-(g / k) * (1.0 - math.exp(-k * 1.0)), rel=1e-9)
    mujoco.mj_resetData(model, data)
    u2 = 0.5 * p.limits.torque_max[0]
    data.ctrl[:] = (p.mass * p.gravity, u2, 0.0, 0.0)
    model.opt.gravity[:] = 0.0  # thrust in free space: no coupling through gravity
    for _ in range(20):  # 0.02 s: the vehicle turns 0.1 rad; single-axis rotation has no gyroscopic term
        mujoco.mj_step(model, data)
    j, k4 = p.inertia[0], p.drag_angular[0]
    assert data.qvel[3] == pytest.approx((u2 / k4) * (1.0 - math.exp(-k4 * 0.02 / j)), rel=1e-8)
    assert data.qvel[3] == pytest.approx(u2 / j * 0.02, rel=0.011)  # 564 rad/s^2 at full torque, / 2; drag takes 0.94 %


def test_paper_scenarios_scale_to_the_crazyflie_by_the_documented_rule():
    t = np.linspace(0.0, 70.0, 2001)
    for name, paper in (("crazyflie-1", "1"), ("crazyflie-2", "2"), ("crazyflie-tuning", "tuning"), ("crazyflie-tuning-steps", "tuning-steps")):
        ours, theirs = get_scenario(name), get_scenario(paper)
        assert ours.duration == theirs.duration and ours.steady_windows() == theirs.steady_windows()
        ref, ref_p = ours.reference(t), theirs.reference(t)
        np.testing.assert_allclose(ref[:, :9], 0.5 * ref_p[:, :9], rtol=0, atol=1e-15)  # positions, velocities, accelerations
        np.testing.assert_array_equal(ref[:, 9:], ref_p[:, 9:])  # yaw unchanged
        cf, pp = nominal_params("crazyflie"), nominal_params("paper")
        authority = [(u / j) / (up / jp) for u, j, up, jp in zip(cf.limits.torque_max, cf.inertia, pp.limits.torque_max, pp.inertia)]
        factors = np.array([0.5, 0.5, 0.5, *authority])
        np.testing.assert_allclose(ours.disturbances(t), theirs.disturbances(t) * factors, rtol=1e-12, atol=1e-15)
    assert 11.0 < authority[0] < 13.0 and 2.0 < authority[2] < 2.3  # roll 564 vs 47 rad/s^2, yaw 58.6 vs 27.3


def test_vehicle_selection_reaches_the_flight_and_refuses_what_it_cannot_fly():
    r = fly("pid", "crazyflie-1", vehicle="crazyflie", duration=3.0)
    assert r.info["vehicle"]["name"] == "crazyflie" and r.info["nominal"]["mass"] == MASS
    assert 0.7 * INERTIA[0] <= r.info["vehicle"]["inertia"][0] <= 1.3 * INERTIA[0]  # the paper's 30 % draw, of this vehicle
    assert max(r.applied[:, 0]) <= 0.575 + 1e-12 and np.all(np.abs(r.applied[:, 3]) <= 0.0017148 + 1e-15)  # its own limits
    with pytest.raises(UnknownNameError, match="vehicle"):
        fly("pid", "1", vehicle="no-such-vehicle")
    import dataclasses

    from quadctl.vehicles import get_vehicle

    with pytest.raises(ConfigError, match="vehicle 'crazyflie' has no motor model"):  # a vehicle without one is refused in one line
        dataclasses.replace(get_vehicle("crazyflie"), motors=None).motor_model()


def test_a_vehicles_shipped_gains_are_the_defaults_fly_flies():
    from quadctl.controllers import BUILTIN_CONTROLLERS, make_gains
    from quadctl.gains import gains_dict
    from quadctl.controllers import shipped_gain_overrides
    from quadctl.vehicles import get_vehicle

    for c in BUILTIN_CONTROLLERS:
        assert get_vehicle("crazyflie").gains_file(c) is not None, c
        overrides = shipped_gain_overrides("crazyflie", c)
        r = fly(c, "crazyflie-1", vehicle="crazyflie", duration=2.5)
        assert r.info["gains"] == gains_dict(make_gains(c, **overrides))
        paper = shipped_gain_overrides("paper", c)  # the paper vehicle: the grid study's files, equal to the dataclass defaults
        assert bool(paper) == (c != "ndob-afntsm") and make_gains(c, **paper) == make_gains(c)  # NDOB-AFNTSM: the paper's gains, no file
    r = fly("pid", "crazyflie-1", vehicle="crazyflie", duration=2.5, set_gains={"kp_position": [1.0, 1.0, 1.0]})
    assert r.info["gains"]["kp_position"] == [1.0, 1.0, 1.0]  # --set still wins over the vehicle's file


def test_crazyflie_environment_flies_the_flight_bitwise():
    import quadctl.env as qe

    env = qe.load("crazyflie-1", vehicle="crazyflie", seed=2, duration=3.0)
    assert env.nominal.name == "crazyflie" and env.physics.model.body("quadrotor").mass[0] == env.vehicle.mass
    episode = qe.record_episode(env, qe.policy("pid", env=env))
    flight = fly("pid", "crazyflie-1", vehicle="crazyflie", seed=2, duration=3.0)
    np.testing.assert_array_equal(episode.states, flight.states)
    np.testing.assert_array_equal(episode.applied, flight.applied)


def test_montecarlo_rows_and_the_command_line_take_the_vehicle(capsys):
    from quadctl.montecarlo import Perturbations, flight_row

    p = Perturbations(mass_variation=0.1)
    row = flight_row("tsmc", "crazyflie-1", p, 1, 0, {"vehicle": "crazyflie", "start": "reference"})
    assert 0.9 * MASS <= row["mass"] <= 1.1 * MASS and row["status"] == "ok"
    capsys.readouterr()
    assert main(["fly", "--vehicle", "crazyflie", "--scenario", "crazyflie-2", "--controller", "fgtsmc", "--duration", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok"
    assert main(["fly", "--vehicle", "nope", "--duration", "3"]) == 2
    assert "vehicle" in capsys.readouterr().err
