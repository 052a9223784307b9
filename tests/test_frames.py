"""quadctl.frames, property-tested over the angle ranges of eq. (1).

phi, theta in (-pi/2, pi/2) less a margin (the ZYX chart is singular at theta = +-pi/2), psi in (-pi, pi).
References are independent: elementary rotations composed with numpy, scipy's Rotation, the Hamilton
product, and finite differences of the rotation matrix for the kinematics of eq. (2).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quadctl import frames

MARGIN = 1e-2  # rad from the singular pitch; cos(theta) >= 0.01 keeps asin/atan2 conditioned ~1/cos
HALF = math.pi / 2 - MARGIN
PHI = st.floats(-HALF, HALF)
THETA = st.floats(-HALF, HALF)
PSI = st.floats(-math.pi + MARGIN, math.pi - MARGIN)
RATE = st.floats(-10.0, 10.0)
# Round-off of the conversions is ~1e-16 amplified by at most 1/cos(theta) <= 100: 1e-12 leaves 100x room.
TOL = 1e-12
SETTINGS = settings(max_examples=400, deadline=None)

_worst: dict[str, float] = {}


def check(label: str, measured: float, tol: float) -> None:
    if measured > _worst.get(label, -1.0):
        _worst[label] = measured
        print(f"[{label}] worst so far {measured:.3e}  tol {tol:.1e}")
    assert measured <= tol, f"{label}: measured {measured:.3e} > tolerance {tol:.1e}"


def mat(r) -> np.ndarray:
    return np.array(r, dtype=float)


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def hamilton(p, q):
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def angle_diff(a: np.ndarray, b: np.ndarray) -> float:
    d = np.asarray(a) - np.asarray(b)
    return float(np.abs((d + math.pi) % (2 * math.pi) - math.pi).max())


@SETTINGS
@given(PHI, THETA, PSI)
def test_euler_to_matrix_is_zyx_product(phi, theta, psi):
    r = mat(frames.euler_to_matrix(phi, theta, psi))
    check("euler_to_matrix vs Rz Ry Rx", np.abs(r - rz(psi) @ ry(theta) @ rx(phi)).max(), TOL)
    check("R^T R - I", np.abs(r.T @ r - np.eye(3)).max(), TOL)
    check("det R - 1", abs(np.linalg.det(r) - 1.0), TOL)
    ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    check("euler_to_matrix vs scipy ZYX", np.abs(r - ref).max(), TOL)


@SETTINGS
@given(PHI, THETA, PSI)
def test_matrix_equals_quaternion_matrix(phi, theta, psi):
    q = frames.euler_to_quat(phi, theta, psi)
    check("|q| - 1", abs(math.sqrt(sum(v * v for v in q)) - 1.0), TOL)
    r = mat(frames.euler_to_matrix(phi, theta, psi))
    check("euler_to_matrix vs quat_to_matrix(euler_to_quat)", np.abs(r - mat(frames.quat_to_matrix(*q))).max(), TOL)
    # quat_to_matrix rotates like q v q* (Hamilton product), the body-to-world convention of MuJoCo.
    for v in np.eye(3):
        qv = hamilton(hamilton(q, (0.0, *v)), (q[0], -q[1], -q[2], -q[3]))
        check("quat_to_matrix vs q v q*", np.abs(np.array(qv[1:]) - r @ v).max() + abs(qv[0]), TOL)


@SETTINGS
@given(PHI, THETA, PSI)
def test_euler_round_trips(phi, theta, psi):
    e = (phi, theta, psi)
    check("euler -> quat -> euler", angle_diff(frames.quat_to_euler(*frames.euler_to_quat(*e)), e), TOL)
    check("euler -> matrix -> euler", angle_diff(frames.matrix_to_euler(frames.euler_to_matrix(*e)), e), TOL)


@SETTINGS
@given(PHI, THETA, PSI)
def test_euler_to_quat_is_mujocos_intrinsic_xyz(phi, theta, psi):
    """The video poses the vehicle with MuJoCo's own conversion: it must be the state's convention."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.array([phi, theta, psi]), "XYZ")
    check("mju_euler2Quat XYZ vs euler_to_quat", np.abs(q - np.array(frames.euler_to_quat(phi, theta, psi))).max(), TOL)


@SETTINGS
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: sum(x * x for x in v) > 1e-2))
def test_quaternion_round_trip(v):
    q = np.array(v) / np.linalg.norm(v)
    phi, theta, psi = frames.quat_to_euler(*q)
    if abs(theta) > HALF:  # outside the chart's well-conditioned part
        return
    back = np.array(frames.euler_to_quat(phi, theta, psi))
    check("quat -> euler -> quat (up to sign)", min(np.abs(back - q).max(), np.abs(back + q).max()), TOL)
    r = mat(frames.quat_to_matrix(*q))
    check("quat -> matrix vs scipy", np.abs(r - Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()).max(), TOL)
    check("matrix_to_euler vs quat_to_euler", angle_diff(frames.matrix_to_euler(frames.quat_to_matrix(*q)), (phi, theta, psi)), TOL)


@SETTINGS
@given(PHI, THETA, PSI)
def test_third_column_is_eq7_thrust_direction(phi, theta, psi):
    s, c = math.sin, math.cos
    eq7 = np.array(
        [
            s(phi) * s(psi) + s(theta) * c(phi) * c(psi),
            -c(psi) * s(phi) + c(phi) * s(theta) * s(psi),
            c(phi) * c(theta),
        ]
    )
    check("R e3 vs eq. (7)", np.abs(mat(frames.euler_to_matrix(phi, theta, psi))[:, 2] - eq7).max(), TOL)


@SETTINGS
@given(PHI, THETA, PSI)
def test_printed_eq1_with_phi_psi_swapped_in_first_two_columns(phi, theta, psi):
    """docs claim: the printed eq. (1) swaps phi and psi in its first two columns; its third column is right."""
    s, c = math.sin, math.cos

    def printed(f, t, p):  # eq. (1) exactly as printed
        return np.array(
            [
                [c(t) * c(f), s(t) * c(f) * s(p) - c(p) * s(f), c(f) * s(t) * c(p) + s(f) * s(p)],
                [c(t) * s(f), s(t) * s(f) * s(p) + c(p) * c(f), c(f) * s(t) * s(p) - c(p) * s(f)],
                [-s(t), s(p) * c(t), c(f) * c(t)],
            ]
        )

    r = mat(frames.euler_to_matrix(phi, theta, psi))
    fixed = np.column_stack([printed(psi, theta, phi)[:, 0:2], printed(phi, theta, psi)[:, 2]])
    check("corrected eq. (1) vs euler_to_matrix", np.abs(fixed - r).max(), TOL)


def m_zeta(phi, theta):
    """M_zeta exactly as printed in eq. (2)."""
    s, c = math.sin, math.cos
    return np.array([[1.0, 0.0, -s(theta)], [0.0, c(phi), c(theta) * s(phi)], [0.0, -s(phi), c(theta) * c(phi)]])


@SETTINGS
@given(PHI, THETA, PSI, RATE, RATE, RATE)
def test_body_rates_from_euler_rates_is_eq2(phi, theta, psi, dphi, dtheta, dpsi):
    zd = np.array([dphi, dtheta, dpsi])
    w = np.array(frames.body_rates_from_euler_rates(phi, theta, dphi, dtheta, dpsi))
    check("body_rates_from_euler_rates vs printed M_zeta", np.abs(w - m_zeta(phi, theta) @ zd).max(), TOL * 10)
    back = np.array(frames.euler_rates_from_body_rates(phi, theta, *w))
    # The inverse divides by cos(theta) >= 0.01: rates up to 10 rad/s lose <= 100x of ~1e-15.
    check("Euler rates -> body rates -> Euler rates", np.abs(back - zd).max(), 1e-10)
    w_again = np.array(frames.body_rates_from_euler_rates(phi, theta, *frames.euler_rates_from_body_rates(phi, theta, *w)))
    check("body rates -> Euler rates -> body rates", np.abs(w_again - w).max(), 1e-10)


@SETTINGS
@given(PHI, THETA, PSI, RATE, RATE, RATE)
def test_eq2_is_the_rigid_body_kinematics(phi, theta, psi, dphi, dtheta, dpsi):
    """[w]x = R^T dR/dt along zeta(t) = zeta + zeta_dot t: eq. (2) gives the body-frame angular velocity."""
    h = 1e-6
    zeta, zd = np.array([phi, theta, psi]), np.array([dphi, dtheta, dpsi])
    rp = mat(frames.euler_to_matrix(*(zeta + h * zd)))
    rm = mat(frames.euler_to_matrix(*(zeta - h * zd)))
    omega_hat = mat(frames.euler_to_matrix(*zeta)).T @ (rp - rm) / (2 * h)
    w_fd = np.array([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
    w = np.array(frames.body_rates_from_euler_rates(phi, theta, dphi, dtheta, dpsi))
    # Central difference: truncation ~ h^2 |R'''| / 6 with |R'''| ~ |w|^3, |w| <= |M_zeta| |zeta_dot| <=
    # sqrt(3) * 17.3 = 30 rad/s: <= 1e-12 * 2.7e4 / 6 ~ 5e-9; round-off ~ 3 eps / h ~ 7e-10.
    check("M_zeta zeta_dot vs R^T dR/dt", np.abs(w - w_fd).max(), 1e-8)
