"""The MuJoCo plant: ``mujoco.mj_step`` on models/quadrotor*.xml, with named read-outs.

The disturbance accelerations of eq. (6) (d_p world, m/s^2; d_a body, rad/s^2) reach MuJoCo as a
wrench, written before every physics step, one of two ways (``wrench``):

* ``"xfrc"`` (the default, as the design card says): ``xfrc_applied`` of the vehicle body, the world
  frame force m d_p at the centre of mass and the world frame torque R J d_a, R refreshed from the
  body's attitude at the start of each step. MuJoCo holds it through the step's four RK4 stages, so
  the torque's direction lags the body by at most |omega| dt within a step (docs/paper-notes.md #3).
* ``"generalized"``: ``qfrc_applied`` on the free joint, (m d_p, J d_a) with the torque in the body
  frame: exact through every RK4 stage, the reference the xfrc path is tested against.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import threading
from collections import OrderedDict

import mujoco
import numpy as np
from quadctl.njit import njit

from quadctl.errors import ConfigError, SimulationError, UnknownNameError
from quadctl.frames import Quat, Vec3, euler_rates_from_body_rates, euler_to_quat, quat_to_euler, quat_rotate
from quadctl.mixer import MotorModel, RotorMixer
from quadctl.model import PAPER_TIMESTEP, build_model, model_path
from quadctl.params import VEHICLE_BODY, VehicleParams
from quadctl.plant.base import Plant, PlantKernels, copy_values, point_torque
from quadctl.plant.sensors import mujoco_readout
from quadctl.state import Command, State

_mj_step = mujoco.mj_step
LOG = logging.getLogger("quadctl.mujoco")


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warning text into quadctl's log at DEBUG level. Without a handler MuJoCo prints it and
    appends it to MUJOCO_LOG.TXT in the current directory; the warnings a flight must act on (its
    resets) are counted in ``data.warning`` and reported by the flight in its own words (reset_error)."""
    LOG.debug("MuJoCo: %s", message)


def route_mujoco_warnings(*, replace: bool = False) -> None:
    """Send MuJoCo's warnings to :func:`_mujoco_warning`, unless the process has a handler of its own
    (``replace``: even then, for dm_control's, which logs them as warnings). The handler is one pointer
    in libmujoco, so it serves ``mujoco.mj_step`` and the compiled loops' ctypes ``mj_step`` alike; it
    takes the GIL, so a loop flying without it (nogil) calls it too."""
    if replace or mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_mujoco_warning)


route_mujoco_warnings()


def _ctypes_mj_step():
    """MuJoCo's own ``mj_step`` from its shared library, callable from numba (None if not found)."""
    import ctypes
    import glob
    import os

    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            try:
                fn = ctypes.CDLL(path).mj_step
            except (OSError, AttributeError):
                continue
            fn.argtypes, fn.restype = [ctypes.c_void_p, ctypes.c_void_p], None
            return fn
    return None


MJ_STEP = _ctypes_mj_step()
_new_tuple = tuple.__new__  # _new_tuple(State, values) builds the NamedTuple without its Python-level __new__


@njit(cache=True, inline="always")
def mujoco_measure(pose, twist, s):
    """The measured :class:`State` into ``s`` from the free joint's pose (x, y, z, qw, qx, qy, qz) and
    twist (vx, vy, vz, p, q, r): ZYX Euler angles, and Euler rates through the inverse of eq. (2)."""
    phi, theta, psi = quat_to_euler(pose[3], pose[4], pose[5], pose[6])
    dphi, dtheta, dpsi = euler_rates_from_body_rates(phi, theta, twist[3], twist[4], twist[5])
    s[0], s[1], s[2], s[3], s[4], s[5] = pose[0], pose[1], pose[2], phi, theta, psi
    s[6], s[7], s[8], s[9], s[10], s[11] = twist[0], twist[1], twist[2], dphi, dtheta, dpsi


@njit(cache=True, inline="always")
def write_wrench(d, scale, wrench):
    """The free joint's generalized force for disturbance accelerations d = (d_p, d_a): (m d_p, J d_a)."""
    for i in range(6):
        wrench[i] = scale[i] * d[i]


@njit(cache=True, inline="always")
def write_wrench_at(d, scale, pose, wrench):
    """:func:`write_wrench` for a row of 12: plus the world force F at the body point r (``point_torque``)."""
    write_wrench(d, scale, wrench)
    if d.shape[0] > 6:
        px, py, pz = point_torque(d, pose)
        wrench[0], wrench[1], wrench[2] = wrench[0] + d[6], wrench[1] + d[7], wrench[2] + d[8]
        wrench[3], wrench[4], wrench[5] = wrench[3] + px, wrench[4] + py, wrench[5] + pz


# The compiled read-out and inputs on MujocoPlant.kernel_arrays: (pose, twist, actuator_force, ctrl,
# wrench, disturbance scale). Each is what the method of the same job does.
@njit(cache=True, inline="always")
def _measure(a, s):
    mujoco_measure(a[0], a[1], s)


@njit(cache=True, inline="always")
def _actuate(a, u):
    copy_values(u, a[3], 4)


@njit(cache=True, inline="always")
def _disturb(a, d):
    write_wrench_at(d, a[5], a[0], a[4])


@njit(cache=True, inline="always")
def write_body_wrench(d, scale, pose, xfrc):
    """``xfrc_applied`` of the body for d = (d_p, d_a): world force m d_p, world torque R (J d_a) with R
    the body-to-world rotation of the quaternion pose[3:7] (the body's attitude now). A row of 12 adds
    the world force F = d[6:9] at the body point r = d[9:12]: force + F, body torque + r x (R^T F)."""
    tx, ty, tz = scale[3] * d[3], scale[4] * d[4], scale[5] * d[5]
    xfrc[0], xfrc[1], xfrc[2] = scale[0] * d[0], scale[1] * d[1], scale[2] * d[2]
    if d.shape[0] > 6:
        px, py, pz = point_torque(d, pose)
        tx, ty, tz = tx + px, ty + py, tz + pz
        xfrc[0], xfrc[1], xfrc[2] = xfrc[0] + d[6], xfrc[1] + d[7], xfrc[2] + d[8]
    xfrc[3], xfrc[4], xfrc[5] = quat_rotate(pose[3], pose[4], pose[5], pose[6], tx, ty, tz)


@njit(cache=True)
def _physics(a, mj_step):
    """One ``mj_step`` on (..., held, clock, (model, data) addresses, warning counters): the held body
    torque refreshed first on the xfrc path; 0, or 1 + i if MuJoCo flagged _RESET_WARNINGS[i] (it
    resets itself on a NaN or blow-up and carries on: the flight must stop)."""
    held, flags = a[6], a[10]  # flags: (written for this step, xfrc path)
    if flags[1] == 1.0 and flags[0] == 0.0:  # hold d_a in the body frame: R J d_a at this attitude
        write_body_wrench(held, a[5], a[0], a[4])
    flags[0] = 0.0
    ptr, warn = a[8], a[9]
    mj_step(ptr[0], ptr[1])
    a[7][0] += 1.0
    return warning_code(warn, 1)


@njit(cache=True, inline="always")
def warning_code(warn, stride):
    """:func:`reset_code` compiled, on MuJoCo's warning counters ``warn`` (counter w at ``stride`` w)."""
    for i in range(len(_BAD)):
        if warn[stride * _BAD[i]] > 0:
            return i + 1
    return 0


@njit(cache=True, inline="always")
def _disturb_xfrc(a, d):
    held = a[6]  # the row (12): step() refreshes the world torque from it unless just written
    for i in range(12):
        held[i] = d[i] if i < d.shape[0] else 0.0
    a[10][0] = 1.0
    write_body_wrench(d, a[5], a[0], a[4])


@njit(cache=True, inline="always")
def _applied(a, out):
    copy_values(a[2], out, 4)


_MODELS: OrderedDict[tuple, tuple[mujoco.MjModel, VehicleParams]] = OrderedDict()
_MODELS_KEPT = 8
_BUILT_ONCE: OrderedDict[tuple, None] = OrderedDict()  # vehicles compiled once and not kept (yet)
_BUILT_ONCE_KEPT = 64
_MODELS_LOCK = threading.Lock()  # a sweep's threads fly at once (quadctl.montecarlo)


_PICTURES = threading.local()  # pictured(): the plants this thread builds keep their models' textures


@contextlib.contextmanager
def pictured():
    """MuJoCo plants built by this thread inside the block keep their models' textures (the floor's
    grid), which only rendering reads: the plant of a flight a viewer draws (quadctl.env). Its
    physics is the same, number for number."""
    before = getattr(_PICTURES, "on", False)
    _PICTURES.on = True
    try:
        yield
    finally:
        _PICTURES.on = before


def compiled_model(variant: str, params: VehicleParams | None, timestep: float) -> tuple[mujoco.MjModel, VehicleParams]:
    """:func:`quadctl.model.build_model`'s (model, params read back), without pictures unless :func:`pictured` (a plant renders
    nothing), the model a copy of its own. A vehicle compiled a second time is kept, with the last few
    (per version of the model file), and copied from then on, since compiling one costs more than a
    short flight's physics and a session flies the same vehicle again and again (controllers compared,
    a figure's flights, a sweep's controllers on one sample); a vehicle flown once (a Monte Carlo
    draw) compiles its own and is handed over as it is, no copy kept."""
    path = model_path(variant, params.name) if params is not None else model_path(variant)
    pictures = getattr(_PICTURES, "on", False)
    key = (variant, str(path), path.stat().st_mtime_ns, params, float(timestep), pictures)
    with _MODELS_LOCK:
        built = _MODELS.get(key)
        if built is not None:
            _MODELS.move_to_end(key)
    if built is not None:
        return copy.copy(built[0]), built[1]
    built = build_model(variant, params=params, timestep=timestep, pictures=pictures)  # outside the lock: threads compile at once
    with _MODELS_LOCK:
        if _BUILT_ONCE.pop(key, 0) is None:  # the second time: kept
            _MODELS[key] = built
            while len(_MODELS) > _MODELS_KEPT:
                _MODELS.popitem(last=False)
            return copy.copy(built[0]), built[1]
        _BUILT_ONCE[key] = None
        while len(_BUILT_ONCE) > _BUILT_ONCE_KEPT:
            _BUILT_ONCE.popitem(last=False)
    return built


#: How disturbances reach MuJoCo (module docstring).
WRENCHES = ("xfrc", "generalized")

_RESET_WARNINGS = (
    (mujoco.mjtWarning.mjWARN_BADQACC, "qacc"),
    (mujoco.mjtWarning.mjWARN_BADQVEL, "qvel"),
    (mujoco.mjtWarning.mjWARN_BADQPOS, "qpos"),
    (mujoco.mjtWarning.mjWARN_BADCTRL, "ctrl"),
)
_BAD = tuple(int(w) for w, _ in _RESET_WARNINGS)  # warning indices, numba constants


def reset_code(warning_counts: np.ndarray) -> int:
    """0, or 1 + i if MuJoCo flagged ``_RESET_WARNINGS[i]`` in ``data.warning.number`` (it resets
    itself on a NaN or blow-up and carries on: the flight must stop). The compiled ``_physics`` kernel
    makes the same test on the same counters."""
    for i, w in enumerate(_BAD):
        if warning_counts[w] > 0:
            return i + 1
    return 0


def reset_error(code: int, time: float) -> SimulationError:
    """The flight's failure for a nonzero :func:`reset_code`, at simulated ``time`` (s)."""
    quantity = _RESET_WARNINGS[code - 1][1]
    return SimulationError(f"MuJoCo reset the simulation (bad {quantity}: NaN or blow-up); the flight diverged", time=time, quantity=quantity)


class MujocoPlant(Plant):
    """MuJoCo physics of the quadrotor; ``variant`` "body" (U1..U4 actuators) or "rotors" (eq. (5))."""

    def __init__(
        self,
        variant: str = "body",
        *,
        params: VehicleParams | None = None,
        timestep: float = PAPER_TIMESTEP,
        wrench: str = "xfrc",
        motors: MotorModel | None = None,
    ) -> None:
        """``motors`` (the "rotors" variant only): rotor speed dynamics between the mixer and the thrust."""
        if wrench not in WRENCHES:
            raise UnknownNameError("wrench", wrench, WRENCHES)
        self.wrench = wrench
        model, read = compiled_model(variant, params, timestep)
        super().__init__(read, model.opt.timestep)
        self.variant = variant
        self.model = model
        self.data = mujoco.MjData(model)
        self.mixer = RotorMixer.from_model(model) if variant == "rotors" else None
        if motors is not None and self.mixer is None:
            raise ConfigError("motors need the 'rotors' variant (models/quadrotor_rotors.xml)")
        self.motors = motors
        if motors is not None:
            self._speed_limits = motors.limits(self.mixer.rotor_thrust_max)
            self._lag = 1.0 - math.exp(-model.opt.timestep / motors.time_constant)  # exact over a held step
            self._speed, self._speed_command = np.zeros(4), np.zeros(4)
        body = model.body(VEHICLE_BODY)
        joint = body.jntadr[0]
        self._qadr = int(model.jnt_qposadr[joint])
        self._vadr = int(model.jnt_dofadr[joint])
        self._body_id = int(body.id)
        jxx, jyy, jzz = read.inertia
        self._inertia = (jxx, jyy, jzz)
        # Views into MjData stay valid for its lifetime: fetch them once, not per step.
        d = self.data
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._qfrc = d.qfrc_applied
        self._force = d.actuator_force
        q, v = self._qadr, self._vadr
        self._pose = d.qpos[q : q + 7]  # (x, y, z, qw, qx, qy, qz) of the free joint
        self._twist = d.qvel[v : v + 6]  # (vx, vy, vz, p, q, r)
        self._wrench = d.qfrc_applied[v : v + 6] if wrench == "generalized" else d.xfrc_applied[self._body_id]
        self._mass = read.mass
        self._scale = np.array([read.mass] * 3 + [jxx, jyy, jzz])  # d_p, d_a -> force, torque
        self._state = np.zeros(12)
        self._disturbance = np.zeros(6)
        self._held = np.zeros(12)  # the held disturbance row (d_p, d_a, a point force F and its body point r)
        self._flags = np.array([0.0, 1.0 if wrench == "xfrc" else 0.0])  # (written for this step, xfrc path)
        self._clock = np.zeros(1)  # physics steps since reset
        self._arrays = (self._pose, self._twist, self._force, self._ctrl, self._wrench, self._scale, self._held, self._clock,
                        np.array([model._address, self.data._address], dtype=np.int64), self.data.warning.number, self._flags)  # fmt: skip
        self._effectiveness: tuple[float, ...] | None = None
        self._readout = mujoco_readout(model, self.data)
        self.reset()

    # --- life cycle -------------------------------------------------------------------------
    def reset(
        self,
        *,
        position: Vec3 = (0.0, 0.0, 0.0),
        euler: Vec3 = (0.0, 0.0, 0.0),
        velocity: Vec3 = (0.0, 0.0, 0.0),
        body_rates: Vec3 = (0.0, 0.0, 0.0),
    ) -> None:
        mujoco.mj_resetData(self.model, self.data)
        q, v = self._qadr, self._vadr
        self._qpos[q : q + 3] = position
        self._qpos[q + 3 : q + 7] = euler_to_quat(*euler)
        self._qvel[v : v + 3] = velocity
        self._qvel[v + 3 : v + 6] = body_rates
        self._clock[0] = 0.0
        self._effectiveness = None
        if self.motors is not None:  # the rotors start at their idle speed
            self._speed[:] = self._speed_command[:] = self._speed_limits[0]
            self._ctrl[:] = self.motors.thrust_coefficient * self._speed**2
        self._held[:] = 0.0
        self._flags[0] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def step(self) -> None:
        if self.motors is not None:  # the rotor speeds follow their commands over this step
            self._speed += self._lag * (self._speed_command - self._speed)
            effect = self._effectiveness or (1.0, 1.0, 1.0, 1.0)
            self._ctrl[:] = self.motors.thrust_coefficient * self._speed**2 * np.array(effect)
        if MJ_STEP is not None:
            code = _physics(self._arrays, MJ_STEP)
        else:  # no shared library to call from numba: the same step through the Python bindings
            if self._flags[1] == 1.0 and self._flags[0] == 0.0:
                write_body_wrench(self._held, self._scale, self._pose, self._wrench)
            self._flags[0] = 0.0
            _mj_step(self.model, self.data)
            self._clock[0] += 1.0
            code = reset_code(self.data.warning.number)
        if code:
            raise self.physics_error(code)

    def sensor_readout(self) -> np.ndarray:
        """The view of ``data.sensordata`` of the model's IMU and mocap sensors (:mod:`quadctl.plant.sensors`)."""
        if self._readout is None:
            return super().sensor_readout()
        return self._readout

    def physics_error(self, code: int) -> SimulationError:
        """MuJoCo reset itself in the last step (warning ``_RESET_WARNINGS[code - 1]``)."""
        return reset_error(code, float(self._clock[0] - 1.0) * self.dt)

    # --- read-outs --------------------------------------------------------------------------
    def time(self) -> float:
        return self._clock[0] * self.dt

    def position(self) -> Vec3:
        q = self._qadr
        return tuple(self._qpos[q : q + 3].tolist())

    def velocity(self) -> Vec3:
        v = self._vadr
        return tuple(self._qvel[v : v + 3].tolist())

    def quaternion(self) -> Quat:
        q = self._qadr
        return tuple(self._qpos[q + 3 : q + 7].tolist())

    def euler(self) -> Vec3:
        return quat_to_euler(*self.quaternion())

    def body_rates(self) -> Vec3:
        """(p, q, r): MuJoCo's free-joint angular velocity is already in the body frame."""
        v = self._vadr
        return tuple(self._qvel[v + 3 : v + 6].tolist())

    def state(self) -> State:
        mujoco_measure(self._pose, self._twist, self._state)
        return _new_tuple(State, self._state.tolist())

    # --- inputs -----------------------------------------------------------------------------
    def _write_command(self, u1: float, u2: float, u3: float, u4: float) -> None:
        if self.motors is not None:  # the speed each rotor is asked for; the thrust comes in step()
            t_max, b = self.mixer.rotor_thrust_max, self.motors.thrust_coefficient
            lo, hi = self._speed_limits
            for i, t in enumerate(self.mixer.thrusts(u1, u2, u3, u4)):
                self._speed_command[i] = min(max(math.sqrt(min(max(t, 0.0), t_max) / b), lo), hi)
            return
        if self.mixer is None:
            self._ctrl[:] = (u1, u2, u3, u4)
        elif self._effectiveness is None:  # MuJoCo clamps each rotor to its ctrlrange: what eq. (5) cannot give is lost there
            self._ctrl[:] = self.mixer.thrusts(u1, u2, u3, u4)
        else:  # a faulty rotor delivers a fraction of the thrust it is asked for (after its own limit)
            t_max = self.mixer.rotor_thrust_max
            self._ctrl[:] = [min(max(t, 0.0), t_max) * e for t, e in zip(self.mixer.thrusts(u1, u2, u3, u4), self._effectiveness)]

    def set_rotor_effectiveness(self, rotor: int, fraction: float) -> None:
        """Fault injection: rotor ``rotor`` (1..4) delivers ``fraction`` (0 = lost) of its commanded thrust."""
        from quadctl.errors import ConfigError

        if self.mixer is None:
            raise ConfigError("rotor faults need the 'rotors' plant (models/quadrotor_rotors.xml)")
        if rotor not in (1, 2, 3, 4):
            raise ConfigError(f"rotor must be in 1..4, got {rotor!r}")
        if not 0.0 <= fraction <= 1.0:
            raise ConfigError(f"rotor effectiveness must be in [0, 1], got {fraction!r}")
        eff = list(self._effectiveness or (1.0, 1.0, 1.0, 1.0))
        eff[rotor - 1] = float(fraction)
        self._effectiveness = tuple(eff)

    def applied_command(self) -> Command:
        forces = self._force.tolist()
        if self.mixer is None:
            return _new_tuple(Command, forces)
        return Command(*self.mixer.inputs(*forces))

    def rotor_speeds(self) -> tuple[float, ...]:
        """Rotor speeds Omega_1..4, rad/s, of a plant with motors."""
        if self.motors is None:
            raise ConfigError("rotor speeds need motors: MujocoPlant('rotors', motors=MotorModel())")
        return tuple(self._speed.tolist())

    def rotor_thrusts(self) -> tuple[float, ...]:
        """Applied rotor thrusts T1..T4 (N) of the "rotors" variant."""
        return tuple(self._force.tolist())

    def set_disturbance(self, d_p: Vec3, d_a: Vec3) -> None:
        """Hold d_p (world) and d_a (body) from now on; on the xfrc path the world torque is refreshed
        from the body's attitude before every step."""
        self._disturbance[:3], self._disturbance[3:] = d_p, d_a
        if self.wrench == "generalized":
            write_wrench(self._disturbance, self._scale, self._wrench)
        else:
            _disturb_xfrc(self._arrays, self._disturbance)

    def compiled_kernels(self) -> PlantKernels | None:
        """The "body" variant's kernels (U1..U4 straight into ``ctrl``); the "rotors" variant mixes in Python."""
        if self.mixer is not None:
            return None
        disturb = _disturb if self.wrench == "generalized" else _disturb_xfrc
        physics = _physics if MJ_STEP is not None else None
        return PlantKernels(_measure, _actuate, disturb, _applied, self._arrays, physics, MJ_STEP)
