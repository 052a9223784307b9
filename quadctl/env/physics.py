"""The quadrotor as a ``dm_control.mujoco.Physics``: the model quadctl flies, with named read-outs.

:meth:`QuadrotorPhysics.for_vehicle` compiles models/quadrotor.xml through
:func:`quadctl.model.build_model` for a given vehicle (nominal or a perturbed draw, see
:func:`quadctl.runner.vehicle_for_flight`), the one model the ``mujoco`` plant of ``quadctl fly``
steps, drag damping included. The read-outs are those of :class:`quadctl.plant.MujocoPlant`:
position and world velocity of the free joint, its quaternion, ZYX Euler angles, body rates
(MuJoCo's free-joint angular velocity is in the body frame) and Euler rates through the inverse of
eq. (2), the 12-value :class:`quadctl.state.State` from the same compiled ``mujoco_measure``, and the
inputs U1..U4 the actuators applied in the last step (``actuator_force``, after MuJoCo's ctrlrange,
eq. (76)).

Disturbances (eq. (6)) are a table of rows (d_p world m/s^2, d_a body rad/s^2), one per physics step,
attached with :meth:`set_disturbances`. Before each physics step :meth:`step` writes the next row as
the MuJoCo plant does, with the plant's own functions and the same scale (the flown vehicle's m and J): on the ``wrench="xfrc"`` path (the ``mujoco`` plant, the default) the world force
m d_p and the world torque R J d_a at the body's attitude of that moment into ``xfrc_applied``
(``write_body_wrench``), on the ``"generalized"`` path (``mujoco-generalized``) (m d_p, J d_a) into
the free joint's ``qfrc_applied`` (``write_wrench``). A control step of several physics steps thus
changes the disturbance at every physics step, as a flight does. Without a table it is zero.

Then ``mj_step`` (the function the plant's physics kernel calls) and the plant's check of MuJoCo's
reset warnings: MuJoCo answers a NaN or a blow-up by resetting the simulation and carrying on;
``step`` then stops and records the flight's error in :attr:`failure` instead of raising, so an
episode can end on it. dm_control's own ``check_invalid_state`` (a ``PhysicsError`` on any new MuJoCo
warning) is not used: the flight's check is.
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
from quadctl.njit import njit

from quadctl.errors import ConfigError, SimulationError, UnknownNameError
from quadctl.frames import euler_to_quat, quat_to_euler
from quadctl.model import PAPER_TIMESTEP, build_model
from quadctl.params import VEHICLE_BODY, VehicleParams, params_from_model
from quadctl.plant.mujoco_plant import WRENCHES, mujoco_measure, reset_code, reset_error, route_mujoco_warnings, write_body_wrench, write_wrench_at

with warnings.catch_warnings():
    # dm_control picks its OpenGL backend when first imported; without a display its glfw probe
    # prints "X11: The DISPLAY environment variable is missing". Nothing here renders through it.
    warnings.filterwarnings("ignore", message=".*DISPLAY environment variable is missing.*")
    warnings.filterwarnings("ignore", category=UserWarning, module="glfw")
    from dm_control import mujoco as dm_mujoco
    from dm_control.mujoco.wrapper import core as dm_core
route_mujoco_warnings(replace=True)  # dm_control's handler logs MuJoCo's warnings on stderr; the flight reports its resets itself

_mj_step = mujoco.mj_step
_mj_step1 = mujoco.mj_step1
_NO_TABLE = np.zeros((0, 6))


@njit(cache=True)
def _write_row(table, row, scale, pose, wrench, xfrc):
    """Row ``row`` of the disturbance table (the last one held past its end) as the MuJoCo plant's
    disturbance kernels write it before a physics step: "xfrc" ``write_body_wrench`` (world force
    m d_p, world torque R J d_a at the attitude ``pose`` now), "generalized" ``write_wrench_at``
    (m d_p, J d_a; a row of 12 adds its force at a body point). The next row's index."""
    if table.shape[0] == 0:
        return row
    d = table[row] if row < table.shape[0] else table[table.shape[0] - 1]
    if xfrc:
        write_body_wrench(d, scale, pose, wrench)
    else:
        write_wrench_at(d, scale, pose, wrench)
    return row + 1


class QuadrotorPhysics(dm_mujoco.Physics):
    """dm_control's Physics of models/quadrotor.xml ("body" variant: U1..U4 actuators at the CoM)."""

    wrench = "xfrc"  # how disturbances reach MuJoCo (WRENCHES); set by for_vehicle

    @classmethod
    def for_vehicle(cls, vehicle: VehicleParams | None = None, *, timestep: float = PAPER_TIMESTEP, wrench: str = "xfrc") -> QuadrotorPhysics:
        """The physics of ``vehicle`` (None: the nominal MJCF), compiled by :func:`quadctl.model.build_model`;
        disturbances through ``wrench`` "xfrc" (the ``mujoco`` plant) or "generalized" (``mujoco-generalized``)."""
        if wrench not in WRENCHES:
            raise UnknownNameError("wrench", wrench, WRENCHES)
        model, _ = build_model("body", params=vehicle, timestep=timestep)
        physics = cls.from_model(dm_core.MjModel(model))
        physics.wrench = wrench
        physics._bind()
        return physics

    # dm_control calls _reload_from_data from __init__ and every reload_from_*: bind the views there.
    def _reload_from_data(self, data):  # noqa: ANN001 - dm_control's signature
        super()._reload_from_data(data)
        self._bind()

    def _bind(self) -> None:
        model, data = self.model.ptr, self.data.ptr
        self._m, self._d = model, data
        self.params = params_from_model(model)
        body = model.body(VEHICLE_BODY)
        joint = int(body.jntadr[0])
        q, v = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])
        self._qadr, self._vadr = q, v
        # Views into MjData stay valid for its lifetime: fetched once, as MujocoPlant does.
        # Views into MjData stay valid for its lifetime: fetched once, as MujocoPlant does.
        self._pose = data.qpos[q : q + 7]  # (x, y, z, qw, qx, qy, qz)
        self._twist = data.qvel[v : v + 6]  # (vx, vy, vz, p, q, r)
        xfrc = self.wrench == "xfrc"
        self._wrench = data.xfrc_applied[int(body.id)] if xfrc else data.qfrc_applied[v : v + 6]
        self._ctrl = data.ctrl
        self._force = data.actuator_force
        jxx, jyy, jzz = self.params.inertia
        self._scale = np.array([self.params.mass] * 3 + [jxx, jyy, jzz])  # d_p, d_a -> force, torque (MujocoPlant._scale)
        self._clock = np.zeros(1)  # physics steps since the reset
        self._warn = data.warning.number  # MuJoCo's warning counters (cleared by mj_resetData)
        self._xfrc = xfrc
        self._state = np.zeros(12)
        self._dt = float(model.opt.timestep)
        self._lower = np.ascontiguousarray(model.actuator_ctrlrange[:, 0], dtype=float)
        self._upper = np.ascontiguousarray(model.actuator_ctrlrange[:, 1], dtype=float)
        self._dist: np.ndarray = _NO_TABLE
        self._row = 0
        self.failure: SimulationError | None = None

    # --- episode ---------------------------------------------------------------------------------
    def reset(self, keyframe_id=None):  # noqa: ANN001 - dm_control's signature
        super().reset(keyframe_id)
        self._clock[0] = 0.0
        self._row = 0
        self.failure = None

    def set_pose(self, position=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0)) -> None:
        """Put the vehicle at rest at ``position`` with ZYX ``euler`` angles (``MujocoPlant.reset``)."""
        q, v = self._qadr, self._vadr
        d = self._d
        d.qpos[q : q + 3] = position
        d.qpos[q + 3 : q + 7] = euler_to_quat(*euler)
        d.qvel[v : v + 6] = 0.0

    def set_disturbances(self, table: np.ndarray | None) -> None:
        """Play ``table`` (rows d_x, d_y, d_z, d_phi, d_theta, d_psi; one per physics step from now)."""
        if table is None:
            table = _NO_TABLE
        table = np.ascontiguousarray(table, dtype=float)
        if table.ndim != 2 or table.shape[1] not in (6, 12):  # 12: and a world force at a body point (6:12)
            raise ConfigError(f"disturbance table must have shape (steps, 6 or 12), got {table.shape}")
        self._dist = table
        self._row = 0

    def step(self, nstep: int = 1) -> None:
        """``nstep`` physics steps, each as a flight's: the next disturbance row written (eq. (6): the
        "xfrc" path puts the world force m d_p and the world torque R J d_a at the current attitude into
        ``xfrc_applied``, the "generalized" path (m d_p, J d_a) into ``qfrc_applied``), then ``mj_step``.
        MuJoCo resetting itself (a NaN or blow-up) stops the steps and sets :attr:`failure`."""
        if self.failure is not None:
            return
        m, d, table, scale, pose, wrench, xfrc, warn = self._m, self._d, self._dist, self._scale, self._pose, self._wrench, self._xfrc, self._warn
        for _ in range(nstep):
            self._row = _write_row(table, self._row, scale, pose, wrench, xfrc)
            _mj_step(m, d)
            self._clock[0] += 1.0
            code = reset_code(warn)  # the plant's own check: MuJoCo reset itself
            if code:
                self.failure = reset_error(code, float(self._clock[0] - 1.0) * self._dt)
                return
        if self.legacy_step:  # dm_control's default: mjData's derived position/velocity fields in sync, for renderers
            _mj_step1(m, d)

    # --- named read-outs -------------------------------------------------------------------------
    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of U1..U4: the actuators' ctrlrange, eq. (76)."""
        return self._lower.copy(), self._upper.copy()

    def position(self) -> np.ndarray:
        """(x, y, z) of the vehicle's centre of mass, world, m."""
        return self._pose[0:3].copy()

    def quaternion(self) -> np.ndarray:
        """(w, x, y, z) of the body in the world."""
        return self._pose[3:7].copy()

    def euler(self) -> np.ndarray:
        """(phi, theta, psi), ZYX Euler angles, rad."""
        return np.array(quat_to_euler(*self._pose[3:7].tolist()))

    def velocity(self) -> np.ndarray:
        """(vx, vy, vz), world, m/s."""
        return self._twist[0:3].copy()

    def body_rates(self) -> np.ndarray:
        """(p, q, r), body frame, rad/s."""
        return self._twist[3:6].copy()

    def euler_rates(self) -> np.ndarray:
        """(dphi, dtheta, dpsi) through the inverse of eq. (2), rad/s."""
        return self.state()[9:12]

    def state(self) -> np.ndarray:
        """The 12 values of :class:`quadctl.state.State` (x, y, z, phi, theta, psi, vx, vy, vz, dphi,
        dtheta, dpsi), read by the same compiled ``mujoco_measure`` as a flight."""
        s = np.empty(12)
        mujoco_measure(self._pose, self._twist, s)
        return s

    def applied_inputs(self) -> np.ndarray:
        """(U1, U2, U3, U4) the actuators applied in the last step (after the eq. (76) ctrlrange)."""
        return self._force[0:4].copy()

    def control(self) -> np.ndarray:
        """The command held now (``ctrl``)."""
        return self._ctrl.copy()

    def disturbance_wrench(self) -> np.ndarray:
        """The disturbance wrench held now: "xfrc", (m d_p, R J d_a) in the world frame (``xfrc_applied``
        of the body); "generalized", (m d_p, J d_a) on the free joint (``qfrc_applied``)."""
        return self._wrench.copy()

    @property
    def physics_steps(self) -> int:
        """Physics steps taken since the last reset."""
        return int(self._clock[0])


__all__ = ["QuadrotorPhysics"]
