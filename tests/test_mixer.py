"""The rotor mixer of eq. (5) against the compiled rotor model and the body-actuator model.

Run with ``-s`` to see every measured error next to its tolerance.
"""

from __future__ import annotations

import functools
import itertools
import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadctl.errors import ConfigError
from quadctl.mixer import RotorMixer
from quadctl.model import build_model
from quadctl.plant import make_plant

# Paper / model numbers quoted in models/quadrotor_rotors.xml: b (N s^2), nu (N m s^2), Omega_max (rad/s), l (m).
B, NU, OMEGA_MAX, ARM = 6.6375e-6, 1.062e-7, 1000.0, 0.225


def check(label: str, measured: float, tol: float) -> None:
    print(f"[{label}] measured {measured:.3e}  tol {tol:.1e}")
    assert measured <= tol, f"{label}: measured {measured:.3e} > tolerance {tol:.1e}"


@functools.cache
def rotor_model() -> mujoco.MjModel:
    return build_model("rotors")[0]


@functools.cache
def mixer() -> RotorMixer:
    return RotorMixer.from_model(rotor_model())


def test_mixer_reads_eq5_constants_from_model():
    mx = mixer()
    # Read back from the compiled model: exact up to the decimal-to-binary conversion of the MJCF text.
    check("arm length l", abs(mx.arm_length - ARM), 1e-15)
    check("kappa = nu / b", abs(mx.yaw_coefficient - NU / B) / (NU / B), 1e-12)
    check("T_max = b Omega_max^2", abs(mx.rotor_thrust_max - B * OMEGA_MAX**2), 1e-12)
    check("4 T_max = U1 max of eq. (76)", abs(4 * mx.rotor_thrust_max - 26.55), 1e-12)
    assert mx.layout == "+"
    # The limits the rotor plant clamps to (the model's quadctl_input_limits) are eq. (76), as the body
    # model's, and its U1 max is exactly the 4 T_max it was before the numeric existed.
    limits = build_model("rotors")[1].limits
    assert limits == build_model("body")[1].limits and limits.thrust_max == 4.0 * mx.rotor_thrust_max


def test_mixer_matrix_rank_and_singular_values():
    mx = mixer()
    m = mx.matrix()
    assert np.linalg.matrix_rank(m) == 4
    # The four rows of eq. (5) are mutually orthogonal, so the singular values are the row norms:
    # 2, l sqrt 2 (twice), 2 kappa. Exact up to the SVD's round-off (~1e-16 * 2).
    expected = sorted([2.0, mx.arm_length * math.sqrt(2), mx.arm_length * math.sqrt(2), 2 * mx.yaw_coefficient], reverse=True)
    check("singular values of M vs row norms", np.abs(np.linalg.svd(m, compute_uv=False) - expected).max(), 1e-14)
    # The closed-form inverse of thrusts() is M^-1.
    inv = np.column_stack([mx.thrusts(*e) for e in np.eye(4)])
    check("thrusts() matrix vs inv(M)", np.abs(inv - np.linalg.inv(m)).max(), 1e-12)


def test_yaw_row_alternates_between_diagonal_pairs():
    mx = mixer()
    yaw = mx.matrix()[3]
    k = mx.yaw_coefficient
    # Rotors 1, 3 (x axis) spin one way, 2, 4 (y axis) the other: yaw row = kappa (-1, +1, -1, +1), exactly.
    check("yaw row vs kappa(-1, 1, -1, 1)", np.abs(yaw - k * np.array([-1.0, 1.0, -1.0, 1.0])).max(), 0.0)
    # Counter-torque balance needs two rotors spinning each way. Of the six such sign assignments, only the
    # diagonal pairs (1, 3) vs (2, 4) keep full rank; the other four make the yaw row a combination of the
    # thrust, roll and pitch rows (the vehicle could not yaw without rolling or pitching).
    full_rank = []
    for signs in itertools.product((-1.0, 1.0), repeat=4):
        if sum(signs) != 0.0:
            continue
        m = mx.matrix()
        m[3] = k * np.array(signs)
        if np.linalg.matrix_rank(m) == 4:
            full_rank.append(signs)
        else:  # rank 3 to round-off: smallest singular value vs the largest (2)
            check(f"sigma_min of M with yaw signs {signs}", np.linalg.svd(m, compute_uv=False)[-1], 1e-15)
    assert sorted(full_rank) == [(-1.0, 1.0, -1.0, 1.0), (1.0, -1.0, 1.0, -1.0)]


@settings(max_examples=300, deadline=None)
@given(
    u1=st.floats(0.0, 26.55),
    u2=st.floats(-1.0, 1.0),
    u3=st.floats(-1.0, 1.0),
    u4=st.floats(-1.0, 1.0),
)
def test_mixer_round_trip(u1, u2, u3, u4):
    mx = mixer()
    u = np.array([u1, u2, u3, u4])
    t = np.array(mx.thrusts(*u))
    # |T| <= 26.55/4 + 1/(2*0.225) + 1/(4*0.016) ~ 24 N; a few ulp of that is ~1e-14.
    check("U -> T -> U", np.abs(np.array(mx.inputs(*t)) - u).max(), 1e-12)
    check("inputs() vs M @ T", np.abs(np.array(mx.inputs(*t)) - mx.matrix() @ t).max(), 1e-12)
    check("thrusts() vs solve(M, U)", np.abs(t - np.linalg.solve(mx.matrix(), u)).max(), 1e-12)


def test_each_rotor_produces_its_column_of_eq5_in_mujoco():
    """A unit thrust on rotor i gives MuJoCo body wrench (0, 0, 1 | M[1:, i]) at level attitude."""
    model = rotor_model()
    data = mujoco.MjData(model)
    m = mixer().matrix()
    for i in range(4):
        data.ctrl[:] = 0.0
        data.ctrl[i] = 1.0
        mujoco.mj_forward(model, data)
        expected = np.array([0.0, 0.0, m[0, i], m[1, i], m[2, i], m[3, i]])
        # Products of 1 N with site positions 0.225 m: a few ulp.
        check(f"rotor {i + 1} wrench vs eq. (5) column", np.abs(data.qfrc_actuator - expected).max(), 1e-15)


TILTED = dict(position=(0.2, 0.1, 1.0), euler=(0.25, -0.15, 0.9), velocity=(0.5, -0.2, 0.1), body_rates=(1.2, -0.7, 0.5))


@functools.cache
def twin_plants():
    return make_plant("mujoco"), make_plant("rotors")


@settings(max_examples=100, deadline=None)
@given(thrusts=st.lists(st.floats(0.0, 26.55 / 4), min_size=4, max_size=4))
def test_rotor_plant_matches_body_plant_within_rotor_limits(thrusts):
    """Any rotor-feasible command: same applied U, same accelerations, same one step as the body plant."""
    body, rotors = twin_plants()
    u = mixer().inputs(*thrusts)
    accs = []
    for plant in (body, rotors):
        plant.reset(**TILTED)
        plant.apply_command(*u)
        plant.set_disturbance((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        mujoco.mj_forward(plant.model, plant.data)
        accs.append(plant.data.qacc.copy())
    # Rotor thrusts ~6 N at arms 0.225 m, over J = 0.02: torque round-off ~1e-15 N m -> ~1e-13 rad/s^2.
    check("qacc rotors vs body plant (tilted, rotating)", np.abs(accs[0] - accs[1]).max(), 1e-12)
    body.step()
    rotors.step()
    check("applied U rotors vs body", np.abs(np.array(rotors.applied_command()) - np.array(body.applied_command())).max(), 1e-12)
    s_body = np.array([*body.position(), *body.quaternion(), *body.velocity(), *body.body_rates()])
    s_rot = np.array([*rotors.position(), *rotors.quaternion(), *rotors.velocity(), *rotors.body_rates()])
    # One step of h = 0.009 carries the 1e-12 rad/s^2 acceleration difference into ~1e-14 of state.
    check("one-step state rotors vs body", np.abs(s_body - s_rot).max(), 1e-13)


ROTOR_MJCF = """
<mujoco>
  <worldbody>
    <body name="quadrotor">
      <freejoint/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.0211 0.0212 0.0366"/>
      <site name="rotor_1" pos="{x1} 0 0"/>
      <site name="rotor_2" pos="0 0.225 0"/>
      <site name="rotor_3" pos="-0.225 0 0"/>
      <site name="rotor_4" pos="0 -0.225 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="T1" site="rotor_1" gear="0 0 1 0 0 -0.016" ctrllimited="true" ctrlrange="0 6.6375"/>
    <motor name="T2" site="rotor_2" gear="0 0 1 0 0 {k2}" ctrllimited="true" ctrlrange="0 6.6375"/>
    <motor name="T3" site="rotor_3" gear="0 0 1 0 0 -0.016" ctrllimited="true" ctrlrange="0 6.6375"/>
    <motor name="T4" site="rotor_4" gear="0 0 1 0 0 0.016" ctrllimited="true" ctrlrange="0 6.6375"/>
  </actuator>
</mujoco>
"""


@pytest.mark.parametrize(
    "x1, k2, ok",
    [("0.225", "0.016", True), ("0.225", "-0.016", False), ("0.3", "0.016", False)],
    ids=["plus-layout", "yaw-sign-flipped", "unequal-arm"],
)
def test_from_model_checks_layout(x1, k2, ok):
    model = mujoco.MjModel.from_xml_string(ROTOR_MJCF.format(x1=x1, k2=k2))
    if ok:
        mx = RotorMixer.from_model(model)
        check("inline model mixer matrix vs repository model", np.abs(mx.matrix() - mixer().matrix()).max(), 0.0)
    else:
        with pytest.raises(ConfigError):
            RotorMixer.from_model(model)
