"""Vehicle parameters, read once from the compiled MuJoCo model.

:class:`VehicleParams` is the single copy of the numbers (mass, inertia, drag, actuator limits) that the
plants, the analytic models and the controllers use. Nothing else parses the MJCF for them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from quadctl.errors import ConfigError, require, require_finite, require_positive

#: Names in the MJCF <custom> section holding eq. (6)'s drag coefficients.
DRAG_LINEAR_FIELD = "quadctl_drag_linear"
DRAG_ANGULAR_FIELD = "quadctl_drag_angular"
#: A rotor model's <numeric> of the input limits the plant clamps to: U1 min, U1 max, |U2|, |U3|, |U4| max.
INPUT_LIMITS_FIELD = "quadctl_input_limits"
VEHICLE_BODY = "quadrotor"
#: Name in the MJCF <custom> section of the <text> naming the vehicle (quadctl.vehicles); absent: "paper".
VEHICLE_NAME_FIELD = "quadctl_vehicle"
PAPER_VEHICLE = "paper"


@dataclass(frozen=True)
class ActuatorLimits:
    """Limits on the inputs of eq. (5)/(76) as applied at the vehicle."""

    thrust_min: float = 0.0  # U1 lower bound, N (rotors cannot push)
    thrust_max: float = 26.55  # U1 upper bound, N, eq. (76) (Remark 5: DJI maximum thrust)
    torque_max: tuple[float, float, float] = (1.0, 1.0, 1.0)  # |U2|,|U3|,|U4| bounds, N m, eq. (76)

    def __post_init__(self) -> None:
        require_finite("thrust_min", self.thrust_min)
        require_positive("thrust_max", self.thrust_max)
        require(self.thrust_min < self.thrust_max, "thrust_min", f"< thrust_max = {self.thrust_max:g} N", self.thrust_min)
        require(len(self.torque_max) == 3, "torque_max", "3 values (U2, U3, U4)", self.torque_max)
        for name, value in zip(("U2", "U3", "U4"), self.torque_max):
            require_positive(f"torque_max[{name}]", value)

    def lower(self) -> tuple[float, float, float, float]:
        return (self.thrust_min, -self.torque_max[0], -self.torque_max[1], -self.torque_max[2])

    def upper(self) -> tuple[float, float, float, float]:
        return (self.thrust_max, *self.torque_max)


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body and drag parameters of the quadrotor (paper, "Simulation results")."""

    mass: float = 1.5  # m, kg
    inertia: tuple[float, float, float] = (0.0211, 0.0212, 0.0366)  # Jxx, Jyy, Jzz, kg m^2
    gravity: float = 9.8  # g, m/s^2
    drag_linear: tuple[float, float, float] = (0.01, 0.01, 0.01)  # k1, k2, k3, 1/s: eq. (6) writes -k1*xdot
    drag_angular: tuple[float, float, float] = (0.01, 0.01, 0.01)  # k4, k5, k6, N m s/rad, eq. (6)
    limits: ActuatorLimits = ActuatorLimits()
    name: str = PAPER_VEHICLE  # the vehicle (quadctl.vehicles) whose MJCF the MuJoCo plants compile for these numbers

    def __post_init__(self) -> None:
        require(isinstance(self.name, str) and bool(self.name), "vehicle name", "a non-empty string", self.name)
        require_positive("mass", self.mass)
        require_positive("gravity", self.gravity)
        require(len(self.inertia) == 3, "inertia", "3 principal moments (Jxx, Jyy, Jzz)", self.inertia)
        for name, value in zip(("Jxx", "Jyy", "Jzz"), self.inertia):
            require_positive(f"inertia {name}", value)
        check_triangle_inequality(self.inertia)
        for field_name in ("drag_linear", "drag_angular"):
            values = getattr(self, field_name)
            require(len(values) == 3, field_name, "3 values", values)
            for i, value in enumerate(values):
                value = require_finite(f"{field_name}[{i}]", value)
                require(value >= 0.0, f"{field_name}[{i}]", ">= 0", value)
        weight = self.mass * self.gravity
        require(
            self.limits.thrust_max > weight,
            "thrust_max",
            f"> m*g = {weight:.4g} N (the vehicle must be able to lift itself)",
            self.limits.thrust_max,
        )

    @property
    def weight(self) -> float:
        return self.mass * self.gravity

    @property
    def hover_thrust(self) -> float:
        return self.mass * self.gravity

    def replace(self, **changes: object) -> VehicleParams:
        from dataclasses import replace

        return replace(self, **changes)


def check_triangle_inequality(inertia: tuple[float, float, float]) -> None:
    """Principal moments of a real body satisfy J_a + J_b >= J_c for every permutation."""
    a, b, c = inertia
    for (p, q, r), label in (((a, b, c), "Jxx + Jyy >= Jzz"), ((a, c, b), "Jxx + Jzz >= Jyy"), ((b, c, a), "Jyy + Jzz >= Jxx")):
        if p + q < r:
            raise ConfigError(f"inertia must satisfy the triangle inequality {label}, got {inertia!r}")


def params_from_model(model: mujoco.MjModel) -> VehicleParams:
    """Read :class:`VehicleParams` from a compiled quadctl model (body, <numeric> drag, actuator ranges)."""
    body = model.body(VEHICLE_BODY)
    gravity = -float(model.opt.gravity[2])
    drag_linear = _numeric(model, DRAG_LINEAR_FIELD)
    drag_angular = _numeric(model, DRAG_ANGULAR_FIELD)
    limits = _limits_from_model(model)
    return VehicleParams(
        mass=float(body.mass[0]),
        inertia=tuple(float(v) for v in body.inertia),
        gravity=gravity,
        drag_linear=drag_linear,
        drag_angular=drag_angular,
        limits=limits,
        name=_vehicle_name(model),
    )


def _vehicle_name(model: mujoco.MjModel) -> str:
    """The vehicle a compiled model says it is (its <text name="quadctl_vehicle">), else the paper's."""
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, VEHICLE_NAME_FIELD)
    if index < 0:
        return PAPER_VEHICLE
    start, size = int(model.text_adr[index]), int(model.text_size[index])
    return bytes(model.text_data[start : start + size]).split(b"\0", 1)[0].decode()


def _numeric(model: mujoco.MjModel, name: str) -> tuple[float, float, float]:
    try:
        data = model.numeric(name).data
    except KeyError as exc:
        raise ConfigError(f"model has no <numeric name={name!r}> holding eq. (6) drag coefficients") from exc
    require(len(data) == 3, f"<numeric {name}>", "3 values", tuple(data))
    return tuple(float(v) for v in data)


def _limits_from_model(model: mujoco.MjModel) -> ActuatorLimits:
    names = [model.actuator(i).name for i in range(model.nu)]
    if names == ["U1", "U2", "U3", "U4"]:
        ranges = model.actuator_ctrlrange
        return ActuatorLimits(
            thrust_min=float(ranges[0, 0]),
            thrust_max=float(ranges[0, 1]),
            torque_max=tuple(_symmetric_bound(model, i) for i in (1, 2, 3)),
        )
    if names == ["T1", "T2", "T3", "T4"]:
        # Rotor model: its <numeric> states the vehicle's eq. (76) limits (those of its body model); the
        # plant clamps to them and the rotors clip what they can't do. The mixer checks the rotors.
        from quadctl.mixer import RotorMixer

        RotorMixer.from_model(model)
        try:
            data = tuple(float(v) for v in model.numeric(INPUT_LIMITS_FIELD).data)
        except KeyError:
            raise ConfigError(f"rotor model has no <numeric name={INPUT_LIMITS_FIELD!r}> holding U1 min, U1 max, |U2|, |U3|, |U4| max") from None
        require(len(data) == 5, f"<numeric {INPUT_LIMITS_FIELD}>", "5 values (U1 min, U1 max, |U2|, |U3|, |U4| max)", data)
        return ActuatorLimits(thrust_min=data[0], thrust_max=data[1], torque_max=data[2:])
    raise ConfigError(f"model actuators must be U1..U4 or T1..T4, got {names}")


def _symmetric_bound(model: mujoco.MjModel, index: int) -> float:
    low, high = (float(v) for v in model.actuator_ctrlrange[index])
    name = model.actuator(index).name
    require(bool(model.actuator_ctrllimited[index]), f"actuator {name} ctrllimited", "true", False)
    require(math.isclose(-low, high), f"actuator {name} ctrlrange", "symmetric (-a, a)", (low, high))
    return high
