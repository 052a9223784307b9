"""The double closed loop shared by every controller here (paper, Figure 2):

    position law -> U*_x, U*_y, U*_z -> saturation (12)-(13) -> eq. (8) -> phi_d, theta_d, U1
    -> command filter -> attitude law -> U*_2, U*_3, U*_4 -> saturation -> (U1..U4)

Each controller is one compiled kernel ``update(mem, par, s, r, u)`` on float64 arrays: ``mem`` its
internal state, ``par`` its folded gains, ``s`` the measured :class:`State`, ``r`` the
:class:`Reference`, ``u`` the command written in place. The kernel runs its own position law, then
:func:`loop_attitude_command` (saturation, eq. (8), command filter), its attitude law, then
:func:`loop_torques` and :func:`loop_advance`; the saturation errors delta = U - U* of eq. (14) are
read back from ``mem``. Every ``mem`` starts with :data:`LOOP` (filter states, then the loop's signals)
and every ``par`` with :data:`LOOP_PARAMS`; the controller's own slots follow. The signals a flight
records are the slots from :data:`SIGNALS_START` on, in ``signal_names`` order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np
from quadctl.njit import njit

from quadctl.controllers.base import CompiledController
from quadctl.controllers.filters import CommandFilterGains, command_filter_coefficients, limited_filter_advance, limited_filter_constants, limited_filter_output
from quadctl.controllers.functions import clip, saturate
from quadctl.controllers.saturation import VirtualLimits
from quadctl.layout import index_layout, names_of, pack
from quadctl.params import VehicleParams
from quadctl.signals import Signal
from quadctl.state import REFERENCE


class AttitudeReference(NamedTuple):
    """Desired attitude with rates and accelerations, as eqs. (54)/(60) need them."""

    phi: float
    theta: float
    psi: float
    dphi: float
    dtheta: float
    dpsi: float
    ddphi: float
    ddtheta: float
    ddpsi: float


@njit(cache=True)
def attitude_from_virtual_inputs(ux, uy, uz, psi_d, mass, g):
    """eq. (8): (phi_d, theta_d, U1) from the virtual inputs of eq. (7) and the desired yaw.

    Exact inverse of eq. (7) for U_z + g > 0, which the limits of eq. (76) guarantee (Remark 2).
    """
    c, s = math.cos(psi_d), math.sin(psi_d)
    w = uz + g
    theta_d = math.atan((c * ux + s * uy) / w)
    phi_d = math.atan(-(c * uy - s * ux) / w * math.cos(theta_d))
    u1 = mass * math.sqrt(w * w + ux * ux + uy * uy)
    return phi_d, theta_d, u1


@njit(cache=True)
def virtual_inputs_from_attitude(phi, theta, psi, u1, mass, g):
    """eq. (7): the accelerations (U_x, U_y, U_z) that thrust U1 at attitude (phi, theta, psi) gives."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cs, ss = math.cos(psi), math.sin(psi)
    a = u1 / mass
    return (sf * ss + st * cf * cs) * a, (-cs * sf + cf * st * ss) * a, cf * ct * a - g


LOOP_STATE = ("phi_x1", "phi_x2", "phi_started", "theta_x1", "theta_x2", "theta_started")  # the two command filters
LOOP_SIGNAL_SPEC = (
    *(Signal(f"u{a}_star", "virtual_input_unsaturated", a, "m/s^2") for a in "xyz"),
    *(Signal(f"u{a}", "virtual_input", a, "m/s^2") for a in "xyz"),
    Signal("phi_d", "desired_attitude", "phi", "rad"), Signal("theta_d", "desired_attitude", "theta", "rad"),
    Signal("phi_c", "filtered_attitude", "phi", "rad"), Signal("theta_c", "filtered_attitude", "theta", "rad"),
    Signal("dphi_c", "filtered_attitude_rate", "phi", "rad/s"), Signal("dtheta_c", "filtered_attitude_rate", "theta", "rad/s"),
    Signal("ddphi_c", "filtered_attitude_acceleration", "phi", "rad/s^2"), Signal("ddtheta_c", "filtered_attitude_acceleration", "theta", "rad/s^2"),
    Signal("u1_star", "unsaturated_command", "u1", "N"),
    *(Signal(f"u{i}_star", "unsaturated_command", f"u{i}", "N m") for i in (2, 3, 4)),
)  # fmt: skip
LOOP_SIGNALS = tuple(s.name for s in LOOP_SIGNAL_SPEC)
LOOP = index_layout("LoopMemory", LOOP_STATE + LOOP_SIGNALS)
SIGNALS_START = len(LOOP_STATE)
FILTER = ("a11", "a12", "a21", "a22", "b1", "b2", "inv_dt")
FILTER_LIMIT = ("acc_max_phi", "acc_max_theta", "filter_k", "filter_decay")  # the acceleration-limited filter (filters.py)
LOOP_PARAMS = index_layout(
    "LoopParams",
    ("mass", "gravity", "dt", "thrust_min", "thrust_max", "torque_max_x", "torque_max_y", "torque_max_z", "ux_max", "uy_max", "uz_max", *FILTER, *FILTER_LIMIT),
)


def memory_layout(typename: str, signals: tuple[Signal, ...], hidden: tuple[str, ...] = ()) -> Any:
    """A controller's ``mem`` layout: :data:`LOOP`, its signals (recorded), then its hidden states."""
    return index_layout(typename, names_of(LOOP) + tuple(s.name for s in signals) + hidden)


def params_layout(typename: str, names: tuple[str, ...]) -> Any:
    return index_layout(typename, names_of(LOOP_PARAMS) + names)


@njit(cache=True, inline="always")
def _filter_output(m, i, u, p, a_max):
    """The command filter whose state starts at m[i]: (value, mean rate, mean acceleration) for input u
    (a_max: its acceleration limit, inf for the linear filter)."""
    if m[i + 2] == 0.0:  # starts at rest on its first input
        m[i], m[i + 1], m[i + 2] = u, 0.0, 1.0
    P = LOOP_PARAMS
    rate, acc = limited_filter_output(m[i], m[i + 1], u, p[P.a11], p[P.a12], p[P.a21], p[P.a22], p[P.b1], p[P.b2], p[P.inv_dt],
                                      a_max, p[P.filter_k], p[P.filter_decay])  # fmt: skip
    return m[i], rate, acc


@njit(cache=True, inline="always")
def loop_attitude_command(m, p, r):
    """From U*_x, U*_y, U*_z in ``m``: eqs. (12)-(13), eq. (8), U1 within eq. (76), the command filter.

    Writes the loop's signals into ``m`` and returns U1.
    """
    L, P = LOOP, LOOP_PARAMS
    uxs, uys, uzs = m[L.ux_star], m[L.uy_star], m[L.uz_star]
    ux, uy, uz = saturate(uxs, p[P.ux_max]), saturate(uys, p[P.uy_max]), saturate(uzs, p[P.uz_max])
    phi_d, theta_d, u1s = attitude_from_virtual_inputs(ux, uy, uz, r[REFERENCE.psi], p[P.mass], p[P.gravity])
    phi_c, dphi_c, ddphi_c = _filter_output(m, L.phi_x1, phi_d, p, p[P.acc_max_phi])
    theta_c, dtheta_c, ddtheta_c = _filter_output(m, L.theta_x1, theta_d, p, p[P.acc_max_theta])
    m[L.ux], m[L.uy], m[L.uz] = ux, uy, uz
    m[L.phi_d], m[L.theta_d], m[L.u1_star] = phi_d, theta_d, u1s
    m[L.phi_c], m[L.dphi_c], m[L.ddphi_c] = phi_c, dphi_c, ddphi_c
    m[L.theta_c], m[L.dtheta_c], m[L.ddtheta_c] = theta_c, dtheta_c, ddtheta_c
    return clip(u1s, p[P.thrust_min], p[P.thrust_max])


@njit(cache=True, inline="always")
def loop_torques(m, p, u1, u):
    """The command (U1, sats(U*_2..U*_4)) into ``u`` from the attitude law's U* in ``m``."""
    L, P = LOOP, LOOP_PARAMS
    u[0] = u1
    u[1] = saturate(m[L.u2_star], p[P.torque_max_x])
    u[2] = saturate(m[L.u3_star], p[P.torque_max_y])
    u[3] = saturate(m[L.u4_star], p[P.torque_max_z])


@njit(cache=True, inline="always")
def loop_advance(m, p):
    """Both command filters one step on, driven by this step's phi_d, theta_d (a limited filter: by the
    mean rate and acceleration its output took for this step)."""
    L, P = LOOP, LOOP_PARAMS
    a11, a12, a21, a22, b1, b2, dt = p[P.a11], p[P.a12], p[P.a21], p[P.a22], p[P.b1], p[P.b2], p[P.dt]
    m[L.phi_x1], m[L.phi_x2] = limited_filter_advance(m[L.phi_x1], m[L.phi_x2], m[L.phi_d], a11, a12, a21, a22, b1, b2,
                                                      p[P.acc_max_phi], m[L.dphi_c], m[L.ddphi_c], dt)  # fmt: skip
    m[L.theta_x1], m[L.theta_x2] = limited_filter_advance(m[L.theta_x1], m[L.theta_x2], m[L.theta_d], a11, a12, a21, a22, b1, b2,
                                                          p[P.acc_max_theta], m[L.dtheta_c], m[L.ddtheta_c], dt)  # fmt: skip


@dataclass(frozen=True)
class LoopSettings:
    """What every double-loop controller shares: the eq. (76) virtual limits and the command filter."""

    virtual_limits: VirtualLimits = field(default_factory=VirtualLimits)
    attitude_filter: CommandFilterGains = field(default_factory=CommandFilterGains)


def loop_parameters(params: VehicleParams, dt: float, loop: LoopSettings) -> dict[str, float]:
    """The :data:`LOOP_PARAMS` slots by name."""
    lims, v = params.limits, loop.virtual_limits
    tx, ty, tz = lims.torque_max
    values = dict(mass=params.mass, gravity=params.gravity, dt=dt, thrust_min=lims.thrust_min, thrust_max=lims.thrust_max,
                  torque_max_x=tx, torque_max_y=ty, torque_max_z=tz, ux_max=v.ux_max, uy_max=v.uy_max, uz_max=v.uz_max)  # fmt: skip
    values.update(zip(FILTER, command_filter_coefficients(loop.attitude_filter, dt)))
    a_max = loop.attitude_filter.acceleration_limit
    values.update(zip(FILTER_LIMIT, (a_max, a_max, *limited_filter_constants(loop.attitude_filter, dt))))
    return values


class DoubleLoopController(CompiledController):
    """A controller whose whole update is one compiled kernel on (mem, par): see the module docstring.

    Subclasses set ``kernel`` (the ``@njit`` update), ``memory`` (:func:`memory_layout`), ``law_signals``
    (the :class:`Signal` entries of their own recorded slots), and pass their gains' slots to ``__init__``.
    """

    kernel: ClassVar[Any] = None
    memory: ClassVar[Any]
    parameters: ClassVar[Any]
    law_signals: ClassVar[tuple[Signal, ...]]

    def __init__(self, *, params: VehicleParams, dt: float, loop: LoopSettings, gains: dict[str, float], tail: np.ndarray | None = None) -> None:
        """``gains``: the controller's own ``parameters`` slots by name; ``tail``: values after them (a
        variable-length table the kernel finds past the named slots)."""
        self.params = params
        self.loop = loop
        spec = LOOP_SIGNAL_SPEC + tuple(self.law_signals)
        assert names_of(self.memory)[SIGNALS_START : SIGNALS_START + len(spec)] == tuple(s.name for s in spec)
        par = pack(self.parameters, {**loop_parameters(params, float(dt), loop), **gains})
        if tail is not None and len(tail):
            par = np.concatenate([par, tail])
        super().__init__(par=par, memory_size=len(self.memory), signal_start=SIGNALS_START, signal_spec=spec, dt=dt)

    def signal(self, name: str) -> float:
        return float(self.mem[getattr(self.memory, name)])
