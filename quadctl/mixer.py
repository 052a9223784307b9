"""The rotor mixer of eq. (5) of Wei & Jiang (2023): inputs (U1..U4) <-> rotor thrusts T_i = b*Omega_i^2.

Two layouts, named by :attr:`RotorMixer.layout` and read from the rotor sites of the compiled model:

Layout "+" (eq. (5) as printed; models/quadrotor_rotors.xml): rotor 1 at +x, 2 at +y, 3 at -x, 4 at -y,
arm l.
    U1 = T1 + T2 + T3 + T4
    U2 = l (T2 - T4)
    U3 = l (T3 - T1)
    U4 = kappa (-T1 + T2 - T3 + T4),  kappa = nu / b
Layout "x" (eq. (5) written for rotors at 45 deg; models/crazyflie_rotors.xml): rotor 1 at (+a, -a),
2 at (-a, -a), 3 at (-a, +a), 4 at (+a, +a), a = l / sqrt 2 (the Crazyflie's M1..M4, front right then
clockwise seen from above, as Bitcraze's firmware numbers them; its powerDistributionForceTorque
inverts the same matrix). The torque of a thrust T at (x, y) along body z is (y T, -x T), so
    U1 = T1 + T2 + T3 + T4
    U2 = a (-T1 - T2 + T3 + T4)
    U3 = a (-T1 + T2 + T3 - T4)
    U4 = kappa (-T1 + T2 - T3 + T4)
In both the yaw row alternates sign between the diagonal pairs (1, 3) and (2, 4); otherwise the matrix
loses rank and the vehicle cannot yaw without rolling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from quadctl.errors import ConfigError, require, require_positive

ROTOR_SITES = ("rotor_1", "rotor_2", "rotor_3", "rotor_4")
ROTOR_ACTUATORS = ("T1", "T2", "T3", "T4")
#: Directions (x, y) of rotors 1..4 from the centre, per layout (module docstring), not normalised.
LAYOUTS = {"+": ((1, 0), (0, 1), (-1, 0), (0, -1)), "x": ((1, -1), (-1, -1), (-1, 1), (1, 1))}
YAW_SIGNS = (-1.0, 1.0, -1.0, 1.0)  # sign of kappa in each rotor's gear, both layouts: diagonal pairs (1, 3), (2, 4)


@dataclass(frozen=True)
class RotorMixer:
    """Eq. (5) of Wei & Jiang (2023) for one ``layout`` ("+" as printed, or "x": module docstring) of four
    rotors at ``arm_length`` from the centre; build it from a rotor model with :meth:`from_model`."""

    arm_length: float = 0.225  # l, m, centre to rotor axis ("Simulation results")
    yaw_coefficient: float = 0.016  # kappa = nu / b, m (reaction torque per newton of thrust)
    rotor_thrust_max: float = 26.55 / 4.0  # T_max per rotor, N, so that sum T_i <= U1 max of eq. (76)
    layout: str = "+"  # "+" or "x" (module docstring)

    def __post_init__(self) -> None:
        require_positive("arm_length", self.arm_length)
        require_positive("yaw_coefficient", self.yaw_coefficient)
        require_positive("rotor_thrust_max", self.rotor_thrust_max)
        require(self.layout in LAYOUTS, "layout", " or ".join(repr(k) for k in LAYOUTS), self.layout)

    @property
    def moment_arm(self) -> float:
        """The lever of one rotor's thrust about the roll and pitch axes: l ("+"), a = l / sqrt 2 ("x")."""
        return self.arm_length if self.layout == "+" else self.arm_length / math.sqrt(2.0)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> RotorMixer:
        """Read l, kappa, T_max and the layout from the compiled rotor model: the rotor sites must sit at
        one arm length in the "+" or the "x" layout, each T_i on its site with gear (0 0 1 0 0 +-kappa),
        the yaw signs alternating by diagonal pair, and ctrlrange [0, T_max] (ctrllimited), all alike."""
        xy = [tuple(float(v) for v in model.site(site).pos[:2]) for site in ROTOR_SITES]
        arms = [math.hypot(x, y) for x, y in xy]
        require(max(arms) - min(arms) < 1e-12, "rotor arm lengths", "equal", tuple(arms))
        layout = _layout(xy, arms[0])
        kappa = abs(float(model.actuator(ROTOR_ACTUATORS[0]).gear[5]))
        t_max = float(model.actuator(ROTOR_ACTUATORS[0]).ctrlrange[1])
        for site, act, sign in zip(ROTOR_SITES, ROTOR_ACTUATORS, YAW_SIGNS):
            a = model.actuator(act)
            if int(a.trntype[0]) != int(mujoco.mjtTrn.mjTRN_SITE) or int(a.trnid[0]) != model.site(site).id:
                raise ConfigError(f"rotor actuator {act} must act at site {site}")
            gear, ctrlrange = tuple(float(v) for v in a.gear), tuple(float(v) for v in a.ctrlrange)
            expected = (0.0, 0.0, 1.0, 0.0, 0.0, sign * kappa)
            if any(abs(g - e) > 1e-12 for g, e in zip(gear, expected)):
                raise ConfigError(f"rotor actuator {act} gear must be (0 0 1 0 0 {'+' if sign > 0 else '-'}kappa), kappa = {kappa:g} as T1's, got {gear}")
            # Unlimited, a rotor would pull down or give any thrust (MuJoCo's autolimits make a reversed
            # ctrlrange with ctrllimited "auto" unlimited, silently).
            require(bool(a.ctrllimited[0]), f"rotor actuator {act} ctrllimited", "true", bool(a.ctrllimited[0]))
            require(ctrlrange == (0.0, t_max), f"rotor actuator {act} ctrlrange", f"[0, T_max] with T_max = {t_max:g} N as T1's", ctrlrange)
        return cls(arm_length=arms[0], yaw_coefficient=kappa, rotor_thrust_max=t_max, layout=layout)

    def matrix(self) -> np.ndarray:
        """M with U = M T (eq. (5) in terms of thrusts, for this layout)."""
        k = self.yaw_coefficient
        yaw = [-k, k, -k, k]
        if self.layout == "+":
            l = self.arm_length
            return np.array([[1.0, 1.0, 1.0, 1.0], [0.0, l, 0.0, -l], [-l, 0.0, l, 0.0], yaw])
        a = self.moment_arm
        return np.array([[1.0, 1.0, 1.0, 1.0], [-a, -a, a, a], [-a, a, a, -a], yaw])

    def thrusts(self, u1: float, u2: float, u3: float, u4: float) -> tuple[float, float, float, float]:
        """T = M^-1 U (closed form of the inverse), before any rotor limit. The rows of M are orthogonal,
        so M^-1 = M^T diag(1 / |row|^2): |row|^2 = 4, 2 l^2 (4 a^2 for "x") twice, 4 kappa^2."""
        a = 0.25 * u1
        y = 0.25 * u4 / self.yaw_coefficient
        if self.layout == "+":
            r = 0.5 * u2 / self.arm_length
            p = 0.5 * u3 / self.arm_length
            return a - p - y, a + r + y, a + p - y, a - r + y
        r = 0.25 * u2 / self.moment_arm
        p = 0.25 * u3 / self.moment_arm
        return a - r - p - y, a - r + p + y, a + r + p - y, a + r - p + y

    def inputs(self, t1: float, t2: float, t3: float, t4: float) -> tuple[float, float, float, float]:
        """U = M T, eq. (5)."""
        k = self.yaw_coefficient
        if self.layout == "+":
            l = self.arm_length
            return t1 + t2 + t3 + t4, l * (t2 - t4), l * (t3 - t1), k * (t2 + t4 - t1 - t3)
        a = self.moment_arm
        return t1 + t2 + t3 + t4, a * (t3 + t4 - t1 - t2), a * (t2 + t3 - t1 - t4), k * (t2 + t4 - t1 - t3)

    def authority(self) -> dict[str, float]:
        """What four rotors of thrust in [0, T_max] can give (the corners of U = M T): U1 up to 4 T_max,
        |U4| up to 2 kappa T_max, and |U2|, |U3| up to l T_max ("+": one rotor each side of the axis)
        or 2 a T_max = sqrt 2 l T_max ("x": two rotors each side) (docs/paper-notes.md #5)."""
        t = self.rotor_thrust_max
        tilt = self.arm_length * t if self.layout == "+" else 2.0 * self.moment_arm * t
        return {"u1_max": 4.0 * t, "u2_max": tilt, "u3_max": tilt, "u4_max": 2.0 * self.yaw_coefficient * t}

    def rotor_speeds(self, thrusts: tuple[float, ...], b: float) -> tuple[float, ...]:
        """Omega_i = sqrt(T_i / b), rad/s, for the record (eq. (5))."""
        return tuple(math.sqrt(max(t, 0.0) / b) for t in thrusts)


def _layout(xy: list[tuple[float, float]], arm: float) -> str:
    """The layout whose rotor directions the sites (x, y) lie on, at arm length ``arm``."""
    for name, directions in LAYOUTS.items():
        if all(math.hypot(x - arm * dx / math.hypot(dx, dy), y - arm * dy / math.hypot(dx, dy)) < 1e-12 for (x, y), (dx, dy) in zip(xy, directions)):
            return name
    raise ConfigError(f"rotor sites {', '.join(ROTOR_SITES)} must be at (l, 0), (0, l), (-l, 0), (0, -l) (layout '+') or at "
                      f"(a, -a), (-a, -a), (-a, a), (a, a), a = l/sqrt 2 (layout 'x'), got (x, y) = {tuple(xy)}")  # fmt: skip


@dataclass(frozen=True)
class MotorModel:
    """Rotor speed dynamics: each rotor's speed Omega follows its command with a first-order lag
    (time constant ``time_constant``), inside [``speed_min``, ``speed_max``] rad/s, and gives the
    thrust T = b Omega^2 (b = ``thrust_coefficient``, N s^2/rad^2) and the reaction torque
    kappa T (eq. (5)). The command is the speed of the thrust the mixer asks for; ``speed_max`` None is
    the speed of the rotor's T_max. Defaults: a 1.5 kg frame's 10-inch rotors, b = 1.1e-5 N s^2
    (T_max = 6.64 N at 777 rad/s, 7,400 rpm), 30 ms motor and ESC lag."""

    time_constant: float = 0.03  # s
    thrust_coefficient: float = 1.1e-5  # b, N s^2 / rad^2
    speed_min: float = 0.0  # rad/s, idle
    speed_max: float | None = None  # rad/s; None: sqrt(T_max / b)

    def __post_init__(self) -> None:
        require(math.isfinite(self.time_constant) and self.time_constant > 0.0, "motor time_constant", "> 0 s and finite", self.time_constant)
        require_positive("thrust_coefficient", self.thrust_coefficient)
        require(math.isfinite(self.speed_min) and self.speed_min >= 0.0, "speed_min", ">= 0 rad/s", self.speed_min)
        if self.speed_max is not None:
            require(math.isfinite(self.speed_max) and self.speed_max > self.speed_min, "speed_max", f"> speed_min = {self.speed_min:g} rad/s", self.speed_max)

    def limits(self, rotor_thrust_max: float) -> tuple[float, float]:
        """(speed_min, speed_max) in rad/s for a rotor of thrust up to ``rotor_thrust_max``."""
        top = self.speed_max if self.speed_max is not None else math.sqrt(rotor_thrust_max / self.thrust_coefficient)
        require(top > self.speed_min, "speed_max", f"> speed_min = {self.speed_min:g} rad/s", top)
        return self.speed_min, top
