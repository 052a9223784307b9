"""The ``ekf`` estimator stage: an error-state Kalman filter fusing the ``imu`` and the ``mocap``.

Nominal state: position p and velocity v (world), attitude q (body to world), gyro and accelerometer
biases b_g, b_a. Error state (15): dp, dv, dtheta (body frame, q_true = q (x) exp(dtheta)), db_g,
db_a, with covariance P. Strapdown propagation over an interval dt with the IMU sample (f_m, w_m) held:

  w = w_m - b_g,  f = f_m - b_a,  a = R f + g,  p += v dt + a dt^2 / 2,  v += a dt,  q = q (x) exp(w dt)
  F = I + A dt:  dp/dv = I,  dv/dtheta = -R [f]x,  dv/db_a = -R,  dtheta/dtheta = -[w]x,  dtheta/db_g = -I
  P = F P F^T + Q dt,  Q = diag(0, s_a^2, s_g^2, s_bg^2, s_ba^2)   (the IMU's densities and walks)

A mocap frame (position, quaternion) corrects it: residuals z_p - p and 2 vec(q^* (x) q_m) against the
estimate at the frame's time, applied one scalar at a time (R diagonal: the sequential form of the
batch update), then injected into the nominal state. A frame ``latency`` control steps old is compared
with the estimate of that time, kept in a ring and moved by every correction since (exact for no
latency, the usual stored-state approximation otherwise).

Timing (quadctl.plant.sensors): at control step k the read-out describes t_k - h (h the physics step).
The filter propagates its estimate from t_{k-1} to t_k - h, applies the frame, propagates h more, and
hands the controller the estimate at t_k: position, ZYX Euler angles, velocity and the Euler rates of
the bias-corrected gyro. It starts from the first frame (the vehicle at rest on the pad). With an IMU
at a rate of its own (samples on the physics steps, :mod:`quadctl.stages.onboard`) the first leg runs
through every sample of the last control step instead: from t_{k-1} to each sample's time t_j, where
that sample takes over, then on to t_k - h.

Each step it keeps its estimate and the Cholesky factor of P on (p, v, theta); after the flight they
are scored against the true state of the record, the normalised estimation error squared
NEES = e^T P^-1 e with 9 degrees of freedom (:mod:`quadctl.estimation`), whatever other stages did
to what the controller measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from quadctl.frames import euler_rates_from_body_rates, quat_multiply, quat_to_euler
from quadctl.errors import require
from quadctl.layout import index_layout
from quadctl.njit import njit
from quadctl.stages.base import FlightContext, SensorStage
from quadctl.stages.bus import BUS, check_density, flight_bus, imu_samples

#: The nominal state and the held IMU sample (mem[0]).
NOMINAL = index_layout("EkfNominal", ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "bgx", "bgy", "bgz", "bax", "bay", "baz",
                                      "fx", "fy", "fz", "wx", "wy", "wz", "started"))  # fmt: skip
#: The filter's constants (par).
EKF = index_layout("EkfConstants", ("control_dt", "physics_dt", "gravity", "q_accel", "q_gyro", "q_gyro_walk", "q_accel_walk",
                                    "r_position", "r_attitude", "latency", "p0_position", "p0_velocity", "p0_attitude", "p0_gyro_bias", "p0_accel_bias",
                                    "imu_physics_every", "substeps"))  # fmt: skip
NEES_DOF = 9
#: Kept per control step: the estimate (p, v, q) and the packed Cholesky factor of P[:9, :9].
HISTORY = 10 + NEES_DOF * (NEES_DOF + 1) // 2
_N = 15
#: The model noise's scale factors (Ekf.model_noise): set so that the paper vehicle at its 0.009 s step
#: gets 0.01 m/s^2/sqrt(Hz) and 0.005 rad/s/sqrt(Hz), where its NEES mean on scenario 2 is near 9.
MODEL_ACCEL_FACTOR = 0.01 / (26.55 / 1.5 * math.sqrt(0.009))
MODEL_GYRO_FACTOR = 0.005 / (math.hypot(1.0 / 0.0211, 1.0 / 0.0212, 1.0 / 0.0366) * 0.009**1.5)
#: Floors of the filter's variances: with noiseless sensors it still divides by something.
_R_FLOOR = 1e-12
_P0_FLOOR = 1e-10


@njit(cache=True)
def rotate_right(q, i, dx, j):
    """q[i:i+4] = q (x) exp(dx[j:j+3]) (the exact exponential of a rotation vector), normalised."""
    rx, ry, rz = dx[j], dx[j + 1], dx[j + 2]
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        ew, s = 1.0, 0.5
    else:
        ew, s = math.cos(0.5 * angle), math.sin(0.5 * angle) / angle
    w, x, y, z = quat_multiply(q[i], q[i + 1], q[i + 2], q[i + 3], ew, s * rx, s * ry, s * rz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    q[i], q[i + 1], q[i + 2], q[i + 3] = w / n, x / n, y / n, z / n


@njit(cache=True)
def _rotation(q, i, r):
    w, x, y, z = q[i], q[i + 1], q[i + 2], q[i + 3]
    r[0, 0], r[0, 1], r[0, 2] = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    r[1, 0], r[1, 1], r[1, 2] = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)
    r[2, 0], r[2, 1], r[2, 2] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True)
def strapdown(nom, R, step, gravity, dt):
    """The nominal state (:data:`NOMINAL`) over ``dt`` with the held IMU sample, bias-corrected: p, v
    with a = R f + g held, q (x) exp(w dt). ``R`` (3 x 3 at least) gets the attitude of the start,
    ``step`` (3 at least) is scratch; returns the corrected (f, w) it used."""
    N = NOMINAL
    _rotation(nom, N.qw, R)
    f0, f1, f2 = nom[N.fx] - nom[N.bax], nom[N.fy] - nom[N.bay], nom[N.fz] - nom[N.baz]
    w0, w1, w2 = nom[N.wx] - nom[N.bgx], nom[N.wy] - nom[N.bgy], nom[N.wz] - nom[N.bgz]
    a0 = R[0, 0] * f0 + R[0, 1] * f1 + R[0, 2] * f2
    a1 = R[1, 0] * f0 + R[1, 1] * f1 + R[1, 2] * f2
    a2 = R[2, 0] * f0 + R[2, 1] * f1 + R[2, 2] * f2 - gravity
    half = 0.5 * dt * dt
    nom[N.x], nom[N.y], nom[N.z] = nom[N.x] + nom[N.vx] * dt + a0 * half, nom[N.y] + nom[N.vy] * dt + a1 * half, nom[N.z] + nom[N.vz] * dt + a2 * half
    nom[N.vx], nom[N.vy], nom[N.vz] = nom[N.vx] + a0 * dt, nom[N.vy] + a1 * dt, nom[N.vz] + a2 * dt
    step[0], step[1], step[2] = w0 * dt, w1 * dt, w2 * dt
    rotate_right(nom, N.qw, step, 0)
    return f0, f1, f2, w0, w1, w2


@njit(cache=True)
def start_from_frame(nom, bus):
    """The nominal state at the first mocap frame: the vehicle at rest on the pad, biases zero."""
    N = NOMINAL
    for i in range(3):
        nom[N.x + i] = bus[BUS.mocap_x + i]
        nom[N.vx + i] = 0.0
        nom[N.bgx + i] = 0.0
        nom[N.bax + i] = 0.0
    for i in range(4):
        nom[N.qw + i] = bus[BUS.mocap_qw + i]
    nom[N.started] = 1.0


@njit(cache=True)
def estimate_to_state(nom, x):
    """The controller's State from the nominal state: p, ZYX Euler angles, v, and the Euler rates of
    the bias-corrected held gyro sample."""
    N = NOMINAL
    phi, theta, psi = quat_to_euler(nom[N.qw], nom[N.qx], nom[N.qy], nom[N.qz])
    dphi, dtheta, dpsi = euler_rates_from_body_rates(phi, theta, nom[N.wx] - nom[N.bgx], nom[N.wy] - nom[N.bgy], nom[N.wz] - nom[N.bgz])
    x[0], x[1], x[2], x[3], x[4], x[5] = nom[N.x], nom[N.y], nom[N.z], phi, theta, psi
    x[6], x[7], x[8], x[9], x[10], x[11] = nom[N.vx], nom[N.vy], nom[N.vz], dphi, dtheta, dpsi


@njit(cache=True)
def _propagate(nom, P, work, par, dt):
    """The nominal state and P over ``dt`` with the held IMU sample (module doc)."""
    if dt <= 0.0:
        return
    F, W, R, step = work[0], work[1], work[2], work[3]
    f0, f1, f2, w0, w1, w2 = strapdown(nom, R, step[0], par[EKF.gravity], dt)
    # F = I + E, E = A dt (module doc) sparse: E's blocks a = dv/dtheta, b = dv/db_a, c = dtheta/dtheta - I
    # (dp/dv = dt I and dtheta/db_g = -dt I written out below); held in F's top rows
    a, b, c = F[0:3, 0:3], F[3:6, 0:3], F[6:9, 0:3]
    for i in range(3):  # a = -R [f]x dt (column j of [f]x is f x e_j), b = -R dt
        a[i, 0] = -(R[i, 1] * f2 - R[i, 2] * f1) * dt
        a[i, 1] = -(R[i, 2] * f0 - R[i, 0] * f2) * dt
        a[i, 2] = -(R[i, 0] * f1 - R[i, 1] * f0) * dt
        for j in range(3):
            b[i, j] = -R[i, j] * dt
    c[0, 0], c[0, 1], c[0, 2] = 0.0, w2 * dt, -w1 * dt  # -[w]x dt
    c[1, 0], c[1, 1], c[1, 2] = -w2 * dt, 0.0, w0 * dt
    c[2, 0], c[2, 1], c[2, 2] = w1 * dt, -w0 * dt, 0.0
    for j in range(_N):  # W = F P = P + E P, row blocks of E
        for i in range(3):
            W[i, j] = P[i, j] + dt * P[3 + i, j]
            acc, acc2 = P[3 + i, j], P[6 + i, j] - dt * P[9 + i, j]
            for m in range(3):
                acc += a[i, m] * P[6 + m, j] + b[i, m] * P[12 + m, j]
                acc2 += c[i, m] * P[6 + m, j]
            W[3 + i, j], W[6 + i, j] = acc, acc2
        for i in range(9, _N):
            W[i, j] = P[i, j]
    for i in range(_N):  # P = W F^T = W + W E^T, column blocks
        for j in range(3):
            P[i, j] = W[i, j] + dt * W[i, 3 + j]
            acc, acc2 = W[i, 3 + j], W[i, 6 + j] - dt * W[i, 9 + j]
            for m in range(3):
                acc += W[i, 6 + m] * a[j, m] + W[i, 12 + m] * b[j, m]
                acc2 += W[i, 6 + m] * c[j, m]
            P[i, 3 + j], P[i, 6 + j] = acc, acc2
        for j in range(9, _N):
            P[i, j] = W[i, j]
    for i in range(_N):  # symmetric against rounding
        for j in range(i + 1, _N):
            v = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = v
            P[j, i] = v
    for i in range(3):
        P[3 + i, 3 + i] += par[EKF.q_accel] * dt
        P[6 + i, 6 + i] += par[EKF.q_gyro] * dt
        P[9 + i, 9 + i] += par[EKF.q_gyro_walk] * dt
        P[12 + i, 12 + i] += par[EKF.q_accel_walk] * dt


@njit(cache=True)
def attitude_residual(qw, qx, qy, qz, mw, mx, my, mz):
    """2 vec(q^* (x) m), the sign chosen so the rotation is the short one."""
    w, x, y, z = quat_multiply(qw, -qx, -qy, -qz, mw, mx, my, mz)
    s = 2.0 if w >= 0.0 else -2.0
    return s * x, s * y, s * z


@njit(cache=True)
def _correct(nom, P, ring, dx, work, par, bus, slot):
    """The mocap frame on the bus against the estimate of its time ``ring[slot]``; injects the correction
    into the nominal state and into every kept past estimate."""
    N = NOMINAL
    past = ring[slot]
    residual = work[3][1]
    for i in range(3):
        residual[i] = bus[BUS.mocap_x + i] - past[i]
    residual[3], residual[4], residual[5] = attitude_residual(past[3], past[4], past[5], past[6], bus[BUS.mocap_qw], bus[BUS.mocap_qx],
                                                               bus[BUS.mocap_qy], bus[BUS.mocap_qz])  # fmt: skip
    for i in range(_N):
        dx[i] = 0.0
    K, row = work[3][2], work[3][3]
    for m in range(6):
        s = m if m < 3 else m + 3  # the error-state index the component observes
        noise = par[EKF.r_position] if m < 3 else par[EKF.r_attitude]
        innovation = residual[m] - dx[s]
        S = P[s, s] + noise
        for i in range(_N):
            K[i] = P[i, s] / S
            row[i] = P[s, i]
        for i in range(_N):
            dx[i] += K[i] * innovation
            for j in range(_N):
                P[i, j] -= K[i] * row[j]
    for i in range(_N):  # symmetric against rounding
        for j in range(i + 1, _N):
            v = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = v
            P[j, i] = v
    for i in range(3):
        nom[N.x + i] += dx[i]
        nom[N.vx + i] += dx[3 + i]
        nom[N.bgx + i] += dx[9 + i]
        nom[N.bax + i] += dx[12 + i]
    rotate_right(nom, N.qw, dx, 6)
    for r in range(ring.shape[0]):
        for i in range(3):
            ring[r, i] += dx[i]
        rotate_right(ring[r], 3, dx, 6)


@njit(cache=True)
def _keep(nom, P, work, row):
    """The step's estimate (p, v, q) and the Cholesky factor of P[:9, :9] (packed rows of its lower
    triangle; NaN if P lost its positive definiteness) into ``row``, for the NEES against the truth."""
    N = NOMINAL
    for i in range(3):
        row[i] = nom[N.x + i]
        row[3 + i] = nom[N.vx + i]
    for i in range(4):
        row[6 + i] = nom[N.qw + i]
    L = work[4]
    at = 10
    for i in range(NEES_DOF):
        for j in range(i + 1):
            acc = P[i, j]
            for m in range(j):
                acc -= L[i, m] * L[j, m]
            if i == j:
                L[i, i] = math.sqrt(acc) if acc > 0.0 else math.nan
            else:
                L[i, j] = acc / L[j, j]
            row[at] = L[i, j]
            at += 1


@njit(cache=True)
def _propagate_samples(nom, P, work, par, samples, count, k):
    """From t_{k-1} through the ``count`` IMU samples of the last control step's physics steps, each
    held from its own physics step on (the estimate at t_j uses the samples taken at t_j and before),
    to the time of the mocap frame, t_k - h."""
    N = NOMINAL
    h, substeps = par[EKF.physics_dt], int(par[EKF.substeps])
    now = (k - 1) * substeps
    for n in range(count):
        j = int(samples[n, 0])
        _propagate(nom, P, work, par, (j - now) * h)
        now = j
        for i in range(6):
            nom[N.fx + i] = samples[n, 1 + i]
    _propagate(nom, P, work, par, (k * substeps - 1 - now) * h)


@njit(cache=True)
def _ekf(mem, par, k, t, x):
    """mem = (nominal, P, work, ring of past (p, q), dx, history per step, bus, IMU samples); module doc."""
    nom, P, work, ring, dx, history, bus, samples = mem[0], mem[1], mem[2], mem[3], mem[4], mem[5], mem[6], mem[7]
    N = NOMINAL
    slots = ring.shape[0]
    per_sample = par[EKF.imu_physics_every] != 0.0  # an IMU on the physics steps: propagate on every sample
    if bus[BUS.imu_fresh] != 0.0 and not per_sample:
        for i in range(6):
            nom[N.fx + i] = bus[BUS.imu_fx + i]
    if nom[N.started] == 0.0:  # the first frame, on the pad, at rest
        start_from_frame(nom, bus)
        for i in range(_N):
            for j in range(_N):
                P[i, j] = 0.0
        for i in range(3):
            P[i, i] = par[EKF.p0_position]
            P[3 + i, 3 + i] = par[EKF.p0_velocity]
            P[6 + i, 6 + i] = par[EKF.p0_attitude]
            P[9 + i, 9 + i] = par[EKF.p0_gyro_bias]
            P[12 + i, 12 + i] = par[EKF.p0_accel_bias]
    else:
        h = par[EKF.physics_dt]
        if per_sample:
            _propagate_samples(nom, P, work, par, samples, int(bus[BUS.imu_samples]), k)
        else:
            _propagate(nom, P, work, par, par[EKF.control_dt] - h)
        slot = k % slots
        for i in range(3):
            ring[slot, i] = nom[N.x + i]
        for i in range(4):
            ring[slot, 3 + i] = nom[N.qw + i]
        if bus[BUS.mocap_fresh] != 0.0:
            _correct(nom, P, ring, dx, work, par, bus, (k - int(par[EKF.latency])) % slots)
        _propagate(nom, P, work, par, h)
    _keep(nom, P, work, history[k])
    estimate_to_state(nom, x)


@dataclass(frozen=True)
class Ekf(SensorStage):
    """An error-state Kalman filter fusing the imu and mocap stages: the controller sees its estimate.

    Its states: position, velocity, attitude and the IMU's biases (module doc). Its noise model is the
    sensors' own figures (from the bus); ``model_accel`` and ``model_gyro`` (per sqrt(Hz))
    add white process noise for what the held-sample propagation leaves out (default: scaled to the
    nominal vehicle, :meth:`model_noise`), ``initial_velocity`` (m/s) is the standard deviation of
    the start's velocity."""

    model_accel: float | None = None  # m/s^2/sqrt(Hz); None: MODEL_ACCEL_FACTOR (T_max / m) sqrt(dt)
    model_gyro: float | None = None  # rad/s/sqrt(Hz); None: MODEL_GYRO_FACTOR |alpha_max| dt^(3/2)
    initial_velocity: float = 0.01  # m/s

    kernel = _ekf
    needs: ClassVar[tuple[str, ...]] = ("imu", "mocap")
    registered_name: ClassVar[str] = "ekf"

    def __post_init__(self) -> None:
        for name in ("model_accel", "model_gyro", "initial_velocity"):
            if getattr(self, name) is not None:
                check_density(f"ekf.{name}", getattr(self, name))

    def model_noise(self, nominal: Any, held: float) -> tuple[float, float]:
        """(model_accel, model_gyro): as given, or scaled to the nominal vehicle's authority over the
        ``held`` s an IMU sample is held (a control step, or the IMU's own period): what the held sample
        misses grows with how fast the force and the rate can change, the thrust over the mass and the
        torque limits over the inertia."""
        accel, gyro = self.model_accel, self.model_gyro
        if accel is None:
            accel = MODEL_ACCEL_FACTOR * nominal.limits.thrust_max / nominal.mass * math.sqrt(held)
        if gyro is None:
            alpha = math.hypot(*(t / j for t, j in zip(nominal.limits.torque_max, nominal.inertia)))
            gyro = MODEL_GYRO_FACTOR * alpha * held**1.5
        return float(accel), float(gyro)

    def prepare(self, flight: FlightContext) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        bus = flight_bus(flight.plant)
        require(bus[BUS.imu_present] == 1.0 and bus[BUS.mocap_present] == 1.0, "ekf", "after an imu and a mocap stage", "without them")
        b = BUS
        physics_every = int(bus[b.imu_physics_every])
        held = physics_every * flight.physics_dt if physics_every else flight.control_dt  # the longest an IMU sample is held
        model_accel, model_gyro = self.model_noise(flight.nominal, held)
        values = {
            "control_dt": flight.control_dt, "physics_dt": flight.physics_dt, "gravity": flight.vehicle.gravity,
            "q_accel": bus[b.imu_accel_density] ** 2 + model_accel**2, "q_gyro": bus[b.imu_gyro_density] ** 2 + model_gyro**2,
            "q_gyro_walk": bus[b.imu_gyro_walk] ** 2, "q_accel_walk": bus[b.imu_accel_walk] ** 2,
            "r_position": max(bus[b.mocap_position_sigma] ** 2, _R_FLOOR), "r_attitude": max(bus[b.mocap_attitude_sigma] ** 2, _R_FLOOR),
            "latency": bus[b.mocap_latency_steps],
            "p0_position": max(bus[b.mocap_position_sigma] ** 2, _P0_FLOOR), "p0_velocity": max(self.initial_velocity**2, _P0_FLOOR),
            "p0_attitude": max(bus[b.mocap_attitude_sigma] ** 2, _P0_FLOOR),
            "p0_gyro_bias": max(bus[b.imu_gyro_bias] ** 2, _P0_FLOOR), "p0_accel_bias": max(bus[b.imu_accel_bias] ** 2, _P0_FLOOR),
            "imu_physics_every": physics_every, "substeps": round(flight.control_dt / flight.physics_dt),
        }  # fmt: skip
        par = np.array([float(values[name]) for name in EKF._fields])
        slots = int(bus[b.mocap_latency_steps]) + 1
        mem = (
            np.zeros(len(NOMINAL)),
            np.zeros((_N, _N)),
            np.zeros((5, _N, _N)),
            np.zeros((slots, 7)),
            np.zeros(_N),
            np.full((flight.steps, HISTORY), np.nan),
            bus,
            imu_samples(flight.plant),
        )
        return mem, par

    def report(self, mem: Any, par: Any, samples: int, states: np.ndarray, every: int) -> dict[str, Any]:
        """The filter's consistency over the flight: NEES against the true ``states`` (the record's kept
        rows, control steps 0, every, 2 every, ...; the first, the start, left out)."""
        from quadctl.estimation import history_nees, nees_summary

        steps = np.arange(len(states)) * every
        return nees_summary(history_nees(mem[5][steps[1:]], states[1:], NEES_DOF), NEES_DOF)


__all__ = [
    "Ekf",
    "NOMINAL",
    "EKF",
    "rotate_right",
    "strapdown",
    "start_from_frame",
    "estimate_to_state",
    "attitude_residual",
    "NEES_DOF",
    "HISTORY",
    "MODEL_ACCEL_FACTOR",
    "MODEL_GYRO_FACTOR",
]
