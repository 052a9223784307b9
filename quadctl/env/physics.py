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

The environment's physics is a flight's (:meth:`QuadrotorPhysics.of_flight`): the MjData of the
flight's plant, each :meth:`~QuadrotorPhysics.step` one control step of the flight
(:meth:`quadctl.runner.Flight.step`) with the command :meth:`~QuadrotorPhysics.hold` gave. A physics
of its own (:meth:`QuadrotorPhysics.for_vehicle`, for the benchmarks' rows) plays a disturbance table
of rows (d_p world m/s^2, d_a body rad/s^2), one per physics step, attached with
:meth:`~QuadrotorPhysics.set_disturbances`, through :func:`mujoco_substeps`, the kernel the vector
environment steps its vehicles with: before each physics step the next row written as the MuJoCo
plant writes it, with the plant's own functions and the same scale (the vehicle's m and J): on the
``wrench="xfrc"`` path the world force m d_p and the world torque R J d_a at the body's attitude of
that moment into ``xfrc_applied`` (``write_body_wrench``), on the ``"generalized"`` path (m d_p, J d_a)
into the free joint's ``qfrc_applied`` (``write_wrench``); then ``mj_step`` and the plant's check of
MuJoCo's reset warnings.

MuJoCo answers a NaN or a blow-up by resetting the simulation and carrying on; ``step`` then stops
and records the flight's error in :attr:`failure` instead of raising, so an episode can end on it.
dm_control's own ``check_invalid_state`` (a ``PhysicsError`` on any new MuJoCo warning) is not used:
the flight's check is.
"""

from __future__ import annotations

import ctypes
import warnings
from typing import Any

import mujoco
import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.extending import intrinsic

from quadctl.njit import njit

from quadctl.errors import ConfigError, SimulationError, UnknownNameError
from quadctl.flight.record import NAN_COMMAND
from quadctl.flight.step import PHYSICS_FAILED
from quadctl.frames import body_rates_from_euler_rates, euler_to_quat, quat_to_euler
from quadctl.model import PAPER_TIMESTEP, build_model
from quadctl.params import VEHICLE_BODY, VehicleParams, params_from_model
from quadctl.plant.analytic import Eq6Plant, _eq6_disturb, _eq6_physics
from quadctl.plant.mujoco_plant import (
    MJ_STEP,
    MujocoPlant,
    WRENCHES,
    mujoco_measure,
    reset_code,
    reset_error,
    route_mujoco_warnings,
    warning_code,
    write_body_wrench,
    write_wrench_at,
)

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
_NWARN = int(mujoco.mjtWarning.mjNWARNING)  # the counters of data.warning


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


#: The slots of a vehicle's address row (:func:`mujoco_addresses`): what the compiled step reaches in
#: its ``MjModel`` and ``MjData`` without Python.
ADDRESS_SLOTS = ("model", "data", "pose", "twist", "wrench", "ctrl", "force", "warnings")
_MODEL, _DATA, _POSE, _TWIST, _WRENCH, _CTRL, _FORCE, _WARN = range(len(ADDRESS_SLOTS))


def _pointer_at(item: types.Type, what: str):  # noqa: ANN202 - a numba intrinsic
    """A numba intrinsic: the ``item`` pointer at an integer address (``what`` it reaches)."""

    @intrinsic
    def pointer_at(typingctx, address):  # noqa: ANN001 - numba's intrinsic signature
        sig = types.CPointer(item)(types.int64)

        def codegen(context, builder, signature, args):  # noqa: ANN001
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(item)))

        return sig, codegen

    pointer_at.__doc__ = f"The {item} pointer at an integer address ({what})."
    return pointer_at


_float64_at = _pointer_at(types.float64, "an array of MjData, read and written in place")
_int32_at = _pointer_at(types.int32, "MjData's warning counters")
_uint8_at = _pointer_at(types.uint8, "a shared model's arrays, quadctl.env.vector.SharedModel")


@intrinsic
def _call_at(typingctx, function, model, data):  # noqa: ANN001 - numba's intrinsic signature
    """Call the C function ``void f(void*, void*)`` at address ``function`` (MuJoCo's ``mj_step``) on two
    addresses: an integer argument, where a ctypes function argument costs microseconds per call."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):  # noqa: ANN001
        pointer = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()

    return sig, codegen


#: The address of MuJoCo's ``mj_step`` in its shared library (0 where it was not found), for :func:`mujoco_substeps`.
MJ_STEP_ADDRESS = ctypes.cast(MJ_STEP, ctypes.c_void_p).value if MJ_STEP is not None else 0


def mujoco_addresses(model: mujoco.MjModel, data: mujoco.MjData, pose: np.ndarray, twist: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """The :data:`ADDRESS_SLOTS` of one vehicle (int64): its model and data, the free joint's pose and
    twist, the disturbance wrench (``xfrc_applied`` row or ``qfrc_applied`` slice), ``ctrl``,
    ``actuator_force`` and the first warning counter (``data.warning.number``, strided)."""
    number = data.warning.number
    if number.strides[0] != _WARNING_STRIDE * 4 or not all(v.flags.c_contiguous for v in (pose, twist, wrench, data.ctrl, data.actuator_force)):
        raise AssertionError("MjData's layout is not the one the compiled step reads")  # a MuJoCo build this module does not know
    views = (pose, twist, wrench, data.ctrl, data.actuator_force, number)
    return np.array([model._address, data._address, *(v.ctypes.data for v in views)], dtype=np.int64)


_WARNING_STRIDE = 2  # mjWarningStat is (lastinfo, number): int32 counters 2 apart


@njit(cache=True, nogil=True)
def mujoco_substeps(addresses, table, row, nstep, scale, xfrc, clock, mj_step_address):
    """``nstep`` physics steps of the vehicle at ``addresses`` (:func:`mujoco_addresses`), each as a
    flight's: the next disturbance row written (:func:`_write_row`), MuJoCo's ``mj_step`` (the shared
    library's, as the compiled flight calls it; at ``mj_step_address``, :data:`MJ_STEP_ADDRESS`), the clock advanced, the plant's reset check (the
    warning counters ``reset_code`` reads). (next row, 0 or the reset code of the step that failed)."""
    pose = carray(_float64_at(addresses[_POSE]), 7)
    wrench = carray(_float64_at(addresses[_WRENCH]), 6)
    warn = carray(_int32_at(addresses[_WARN]), _WARNING_STRIDE * _NWARN)
    for _ in range(nstep):
        row = _write_row(table, row, scale, pose, wrench, xfrc)
        _call_at(mj_step_address, addresses[_MODEL], addresses[_DATA])
        clock[0] += 1.0
        code = warning_code(warn, _WARNING_STRIDE)  # the flight's own check
        if code:
            return row, code
    return row, 0


@njit(cache=True, nogil=True)
def eq6_substeps(arrays, table, row, nstep, pose, twist):
    """``nstep`` RK4 steps of eq. (6) on the :class:`~quadctl.plant.analytic.Eq6Plant` arrays, each as a
    flight's: the next disturbance row held (the plant's ``_eq6_disturb``; the last held past the
    table's end), then the plant's ``_eq6_physics``. ``pose``/``twist`` (7 and 6, or empty) receive
    the state as a free joint's (position, quaternion; world velocity, body rates) for renderers.
    The next row."""
    for _ in range(nstep):
        if table.shape[0] > 0:
            _eq6_disturb(arrays, table[row] if row < table.shape[0] else table[table.shape[0] - 1])
            row += 1
        _eq6_physics(arrays, None)
    if pose.shape[0] == 7:
        eq6_pose(arrays[0], pose, twist)
    return row


@njit(cache=True, nogil=True)
def eq6_pose(x, pose, twist):
    """The eq. (6) state ``x`` as a free joint's: ``pose`` (position, quaternion), ``twist`` (world
    velocity, body rates through eq. (2)), for dm_control's specs and renderers."""
    pose[0], pose[1], pose[2] = x[0], x[1], x[2]
    pose[3], pose[4], pose[5], pose[6] = euler_to_quat(x[3], x[4], x[5])
    twist[0], twist[1], twist[2] = x[6], x[7], x[8]
    twist[3], twist[4], twist[5] = body_rates_from_euler_rates(x[3], x[4], x[9], x[10], x[11])


class QuadrotorPhysics(dm_mujoco.Physics):
    """dm_control's Physics of models/quadrotor.xml ("body" variant: U1..U4 actuators at the CoM).

    :meth:`of_flight` makes it the physics of a :class:`quadctl.runner.Flight`: its ``MjData`` is the
    flight plant's, and :meth:`step` flies the flight's control step with the command :meth:`hold`
    gave (:meth:`quadctl.runner.Flight.step`: the flight loop's own statements). :meth:`for_vehicle`
    makes a physics of its own, stepped by :func:`mujoco_substeps` (the benchmarks and replays)."""

    wrench = "xfrc"  # how disturbances reach MuJoCo (WRENCHES); set by for_vehicle
    flight: Any = None  # the Flight this physics steps (of_flight), or None

    @classmethod
    def of_flight(cls, flight: Any) -> QuadrotorPhysics:
        """The physics of ``flight`` (a :class:`quadctl.runner.Flight` on a MuJoCo plant of the "body"
        variant): the plant's own model and data, stepped a control step at a time by the flight."""
        plant = flight.plant
        if not isinstance(plant, MujocoPlant) or plant.mixer is not None:
            raise ConfigError(f"quadctl.env flies the body-variant MuJoCo plants and eq. (6), not {type(plant).__name__} with rotors")
        physics = cls.__new__(cls)
        physics.wrench, physics.flight = plant.wrench, flight
        dm_mujoco.Physics.__init__(physics, dm_core.MjData(plant.data))
        return physics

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
        self._addresses = mujoco_addresses(model, data, self._pose, self._twist, self._wrench)
        self.failure: SimulationError | None = None
        self._command = np.zeros(4)  # the command the next step flies (hold)
        if self.flight is not None:
            self._clock = self.flight.plant._clock  # the flight's physics steps
            self._substeps = self.flight.timing.substeps

    # --- episode ---------------------------------------------------------------------------------
    def reset(self, keyframe_id=None):  # noqa: ANN001 - dm_control's signature
        super().reset(keyframe_id)
        self._clock[0] = 0.0
        self._row = 0
        self.failure = None

    def begin(self) -> None:
        """The flight of :meth:`of_flight` from its start (:meth:`quadctl.runner.Flight.begin`): its start
        pose, stages and tables."""
        self.failure = None
        self.flight.begin()

    def hold(self, command: np.ndarray) -> None:
        """The command (U1..U4, 4 float64) the next :meth:`step` flies through the flight's own step,
        which clamps it (eq. (76)) and ends the flight on a NaN channel."""
        self._command = command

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
        MuJoCo resetting itself (a NaN or blow-up) stops the steps and sets :attr:`failure`. The
        physics of a flight (:meth:`of_flight`) flies its control step instead: ``nstep`` must be its
        physics steps per control step."""
        if self.failure is not None:
            return
        if self.flight is not None:
            self._fly(nstep)
            if self.failure is None and self.legacy_step:
                _mj_step1(self._m, self._d)
            return
        if MJ_STEP is not None:  # the compiled core the vector environment steps too
            self._row, code = mujoco_substeps(self._addresses, self._dist, self._row, nstep, self._scale, self._xfrc, self._clock, MJ_STEP_ADDRESS)
        else:  # no shared library to call from numba: the same steps through the Python bindings
            code = 0
            for _ in range(nstep):
                self._row = _write_row(self._dist, self._row, self._scale, self._pose, self._wrench, self._xfrc)
                _mj_step(self._m, self._d)
                self._clock[0] += 1.0
                code = reset_code(self._warn)
                if code:
                    break
        if code:  # the plant's own check: MuJoCo reset itself
            self.failure = reset_error(code, float(self._clock[0] - 1.0) * self._dt)
            return
        if self.legacy_step:  # dm_control's default: mjData's derived position/velocity fields in sync, for renderers
            _mj_step1(self._m, self._d)

    def _fly(self, nstep: int) -> None:
        flight = self.flight
        if nstep != self._substeps:
            raise ConfigError(f"the physics of a flight steps a whole control step ({self._substeps} physics steps), got nstep = {nstep}")
        if flight._failure is not None or flight._k >= flight.steps:  # ended (at the start, or by a NaN command): nothing more to fly
            return
        code = flight._advance(self._command)
        if code >= NAN_COMMAND:  # the flight's own failure, in its words: a NaN command raises it, as a flight's controller's would end it
            self.failure = flight._error
            if code < PHYSICS_FAILED:
                raise flight._error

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

    def measure(self, s: np.ndarray) -> None:
        """The measured :class:`quadctl.state.State` into ``s``, as a flight's plant reads it."""
        mujoco_measure(self._pose, self._twist, s)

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


class Eq6Physics(QuadrotorPhysics):
    """The ``analytic`` plant (eq. (6), RK4; :class:`quadctl.plant.analytic.Eq6Plant`) behind the same
    physics: the plant's own arrays and kernels step the vehicle (:func:`eq6_substeps`), each physics
    step holding the next disturbance row as a flight's ``_eq6_disturb`` holds it; the MuJoCo model of
    the same vehicle only carries the state (written into ``qpos``/``qvel`` after every step) for
    dm_control's specs and renderers. The command is clamped to the vehicle's eq. (76) limits and
    applied exactly (``applied_inputs`` is the clamped command), as a flight of ``--plant analytic``."""

    wrench = "eq6"
    _eq6: Eq6Plant | None = None

    @classmethod
    def for_vehicle(cls, vehicle: VehicleParams | None = None, *, timestep: float = PAPER_TIMESTEP, wrench: str = "eq6") -> Eq6Physics:
        model, read = build_model("body", params=vehicle, timestep=timestep)
        physics = cls.from_model(dm_core.MjModel(model))
        physics._eq6 = Eq6Plant(vehicle if vehicle is not None else read, timestep=float(model.opt.timestep))
        physics._bind()
        return physics

    @classmethod
    def of_flight(cls, flight: Any) -> Eq6Physics:
        """The physics of ``flight`` on the ``analytic`` plant: the flight's :class:`Eq6Plant` steps, the
        MuJoCo model of its vehicle carries the state for dm_control's specs and renderers."""
        if not isinstance(flight.plant, Eq6Plant):
            raise ConfigError(f"Eq6Physics flies the analytic plant, not {type(flight.plant).__name__}")
        model, _ = build_model("body", params=flight.vehicle, timestep=flight.timing.physics_dt)
        physics = cls.__new__(cls)
        physics._eq6, physics.flight = flight.plant, flight
        dm_mujoco.Physics.__init__(physics, dm_core.MjData(dm_core.MjModel(model)))
        return physics

    def _bind(self) -> None:
        super()._bind()
        plant = self._eq6
        if plant is None:  # from_model binds before for_vehicle has built the plant
            return
        self.params = plant.params
        self._state = plant.x
        self._ctrl = self._force = plant.u  # eq. (6) applies the clamped command exactly
        self._clock = plant._clock
        self._lower = np.array(plant.params.limits.lower(), dtype=float)
        self._upper = np.array(plant.params.limits.upper(), dtype=float)

    def reset(self, keyframe_id=None):  # noqa: ANN001 - dm_control's signature
        super().reset(keyframe_id)
        self._eq6.reset()

    def begin(self) -> None:
        super().begin()
        eq6_pose(self._state, self._pose, self._twist)

    def step(self, nstep: int = 1) -> None:
        if self.flight is not None:
            try:
                self._fly(nstep)
            finally:
                eq6_pose(self._state, self._pose, self._twist)
        else:
            self._row = eq6_substeps(self._eq6._arrays, self._dist, self._row, nstep, self._pose, self._twist)
        if self.legacy_step:
            _mj_step1(self._m, self._d)

    def measure(self, s: np.ndarray) -> None:
        s[:] = self._state

    def state(self) -> np.ndarray:
        return self._state.copy()

    def euler(self) -> np.ndarray:
        return self._state[3:6].copy()

    def velocity(self) -> np.ndarray:
        return self._state[6:9].copy()


__all__ = ["QuadrotorPhysics", "Eq6Physics", "mujoco_substeps", "eq6_substeps", "mujoco_addresses", "MJ_STEP_ADDRESS"]
