"""Dryden turbulence (MIL-F-8785C §3.7, MIL-HDBK-1797): seeded white noise through the Dryden
shaping filters, discretised exactly at the grid step.

**Spectra.** Turbulence is a frozen spatial field met at the mean airspeed V (Taylor's hypothesis), so the
spatial spectra Phi(Omega), Omega in rad/m, become temporal ones through omega = V Omega,
Phi(omega) = Phi(Omega = omega/V) / V. With the convention of the specification (one-sided in omega,
integral over [0, inf) equal to sigma^2):

    Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)
    Phi_v(omega) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2
    Phi_w(omega) = the same as Phi_v with L_w, sigma_w

and the shaping filters with |H(j omega)|^2 = Phi(omega):

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + L_u/V s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) L_v/V s) / (1 + L_v/V s)^2,   H_w likewise.

In Hz, as :func:`scipy.signal.welch` estimates it, the one-sided PSD is G(f) = 2 pi Phi(2 pi f)
(m/s)^2/Hz (:meth:`DrydenTurbulence.psd`).

**Scales and intensities** (h the altitude above ground in ft; W20 the mean wind speed at 20 ft):

* low altitude, h <= 1000 ft: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
  sigma_u/sigma_w = sigma_v/sigma_w = 1 / (0.177 + 0.000823 h)^0.4. Intensity: light W20 = 15 kt,
  moderate 30 kt, severe 45 kt, or any W20 >= 0 (m/s).
* medium/high altitude, h >= 2000 ft: L_u = L_v = L_w = 1750 ft, sigma_u = sigma_v = sigma_w from
  MIL-F-8785C Figure 7 (intensity against altitude by probability of exceedance: light 1e-2, moderate
  1e-3, severe 1e-5; the curves as JSBSim's FGWinds tabulates them, linear in altitude between the
  points); a named intensity is required there.
* 1000 ft < h < 2000 ft: each L and sigma linear in h between its values at 1000 and 2000 ft.

MIL-HDBK-1797 writes the same low-altitude spectra with half-length scales (L_v, L_w halved, 2 L_v and
2 L_w in the formulas): the spectra, and so the turbulence, are the same as these.

**Axes.** The low-altitude turbulence axes are those of the mean wind (MIL-F-8785C): u horizontal along
the mean relative wind / flight path, v horizontal to its left, w vertical. In world coordinates (z up)
u = (cos a, sin a, 0), v = (-sin a, cos a, 0), w = (0, 0, 1) with a = ``direction`` (rad, from +x
toward +y). The specification's w is positive down in aircraft axes; a zero-mean Gaussian process is
unchanged by the sign, so w is taken positive up here.

**Discretisation, exact.** Each filter is a linear state-space system x' = A x + B n driven by white
noise n of intensity pi (E[n(t) n(t')] = pi delta(t - t'), which makes the output variance
C P C^T = sigma^2 with P the stationary covariance, A P + P A^T + pi B B^T = 0). On a grid of step dt it is
sampled exactly: x_{k+1} = Phi x_k + w_k, Phi = e^{A dt}, w_k ~ N(0, Q), Q = int_0^dt e^{A s} pi B B^T
e^{A^T s} ds (Van Loan's matrix exponential), and x_0 is drawn from N(0, P): the sequence y_k = C x_k
is stationary from the first sample and has exactly the autocovariance of the continuous process at
lags k dt, for any dt. There is no discretisation error in the second-order statistics; the PSD of the
samples is the continuous one plus its aliases (:meth:`DrydenTurbulence.sampled_psd` gives it exactly),
a few percent below fs/10 (docs/world.md).

**Draws.** One call draws ``rng.standard_normal((N, 5))`` (row 0 the initial states, row k the noise
of step k; columns u, v1, v2, w1, w2), whatever the intensity: the same generator state gives the same
array, a prefix of the grid gives a prefix of the array, and at a fixed altitude below 1000 ft the
turbulence scales exactly with W20 (common random numbers across intensities).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from quadctl.njit import njit

from quadctl.bounds import MAX_DURATION, MAX_WAVE_FREQUENCY
from quadctl.errors import require
from quadctl.wind.models import FOOT, KNOT, describe, real, times, uniform_step

#: W20, the mean wind speed at 20 ft, of MIL-F-8785C's named low-altitude intensities (m/s)
INTENSITY_W20 = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}

LOW_ALTITUDE_FT = 1000.0  # at or below: the low-altitude model
HIGH_ALTITUDE_FT = 2000.0  # at or above: the medium/high-altitude model
HIGH_ALTITUDE_SCALE_FT = 1750.0  # L_u = L_v = L_w above 2000 ft
MAX_ALTITUDE_FT = 80000.0  # the end of Figure 7

# MIL-F-8785C Figure 7: sigma (ft/s) against altitude (ft), for the probabilities of exceedance of the
# named intensities (light 1e-2, moderate 1e-3, severe 1e-5), as tabulated in JSBSim's FGWinds.cpp
# (rows 3, 4 and 6 of its POE_Table).
FIGURE7_ALTITUDE_FT = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0, 75000.0, 80000.0)
FIGURE7_SIGMA_FTPS = {
    "light": (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    "moderate": (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    "severe": (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
}

NOISE_INTENSITY = math.pi  # of the white noise into the filters: output variance sigma^2 (module docstring)
SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class DrydenScales:
    """Length scales (m) and intensities (m/s) of the three turbulence axes u, v, w."""

    length: tuple[float, float, float]  # L_u, L_v, L_w, m
    sigma: tuple[float, float, float]  # sigma_u, sigma_v, sigma_w, m/s


def low_altitude_scales(altitude_ft: float, w20: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """MIL-F-8785C low-altitude L (ft) and sigma (units of ``w20``) at ``altitude_ft`` (h <= 1000 ft)."""
    h = altitude_ft
    base = 0.177 + 0.000823 * h
    l_uv = h / base**1.2
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / base**0.4
    return (l_uv, l_uv, h), (sigma_uv, sigma_uv, sigma_w)


def high_altitude_sigma(altitude_ft: float, intensity: str) -> float:
    """Figure 7's sigma (ft/s) of a named intensity at ``altitude_ft`` (linear between the points)."""
    return float(np.interp(altitude_ft, FIGURE7_ALTITUDE_FT, FIGURE7_SIGMA_FTPS[intensity]))


@njit(cache=True)
def _shape(phi, g, c, x0, z):
    """y_k = c . x_k with x_0 = x0, x_{k+1} = phi x_k + g z_{k+1}: the sampled filter (z row 0 unused)."""
    n = x0.shape[0]
    steps = z.shape[0]
    y = np.empty(steps)
    x = x0.copy()
    new = np.empty(n)
    for k in range(steps):
        if k > 0:
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += phi[i, j] * x[j] + g[i, j] * z[k, j]
                new[i] = acc
            for i in range(n):
                x[i] = new[i]
        acc = 0.0
        for i in range(n):
            acc += c[i] * x[i]
        y[k] = acc
    return y


def _factor(cov: np.ndarray) -> np.ndarray:
    """G with G G^T = cov for a symmetric positive semi-definite cov (eigenvalues below 0 from rounding
    clipped to 0; the near-singular noise covariance of a short step is not Cholesky-safe)."""
    cov = 0.5 * (cov + cov.T)
    values, vectors = np.linalg.eigh(cov)
    return vectors * np.sqrt(np.clip(values, 0.0, None))[None, :]


_VAN_LOAN_MAX_EXPONENT = 1.0  # |pole| x dt above which exp(-A dt) in Van Loan's block (e^1 and up) costs Q digits the identity keeps


@dataclass(frozen=True)
class ShapingFilter:
    """One axis's Dryden filter with unit sigma, in state space: x' = A x + B n, y = C x, n of intensity pi."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray

    @classmethod
    def dryden(cls, axis: int, length: float, airspeed: float) -> ShapingFilter:
        """H_u (axis 0) or H_v/H_w (1, 2) with sigma = 1, for scale ``length`` (m) at ``airspeed`` (m/s).

        u: x' = (n - x)/tau, y = sqrt(2L/(pi V)) x                             (tau = L/V)
        v, w: x1' = (n - x1)/tau, x2' = (x1 - x2)/tau, y = sqrt(L/(pi V)) (sqrt(3) x1 + (1 - sqrt(3)) x2)
        (x2 = n/(1 + tau s)^2 and x1 = (1 + tau s) x2, so y = K (1 + sqrt(3) tau s)/(1 + tau s)^2 n)."""
        tau = length / airspeed
        if axis == 0:
            return cls(np.array([[-1.0 / tau]]), np.array([1.0 / tau]), np.array([math.sqrt(2.0 * length / (math.pi * airspeed))]))
        gain = math.sqrt(length / (math.pi * airspeed))
        return cls(np.array([[-1.0, 0.0], [1.0, -1.0]]) / tau, np.array([1.0 / tau, 0.0]), gain * np.array([SQRT3, 1.0 - SQRT3]))

    @property
    def order(self) -> int:
        return len(self.b)

    def stationary_covariance(self) -> np.ndarray:
        """P with A P + P A^T + pi B B^T = 0."""
        return scipy.linalg.solve_continuous_lyapunov(self.a, -NOISE_INTENSITY * np.outer(self.b, self.b))

    def discretise(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Q) of the exact sampled system at step ``dt`` (Van Loan 1978). Van Loan's block holds
        exp(-A dt), which overflows once the poles V / L times dt pass ~700 (a fast wind on a slow
        step); there Phi = exp(A dt) and Q = P - Phi P Phi^T from the stationary covariance P, the
        same system, with no cancellation to fear since Phi is next to nothing."""
        n = self.order
        if float(np.max(np.abs(np.diag(self.a)))) * dt > _VAN_LOAN_MAX_EXPONENT:
            phi = scipy.linalg.expm(self.a * dt)
            p = self.stationary_covariance()
            q = p - phi @ p @ phi.T
            return phi, 0.5 * (q + q.T)
        block = np.zeros((2 * n, 2 * n))
        block[:n, :n] = -self.a
        block[:n, n:] = NOISE_INTENSITY * np.outer(self.b, self.b)
        block[n:, n:] = self.a.T
        f = scipy.linalg.expm(block * dt)
        phi = f[n:, n:].T
        q = phi @ f[:n, n:]
        return phi, 0.5 * (q + q.T)

    def response(self, omega: np.ndarray) -> np.ndarray:
        """H(j omega) = C (j omega I - A)^-1 B of the state-space system (for checks against the closed forms)."""
        omega = np.asarray(omega, dtype=float)
        s = 1j * omega.reshape(-1, 1, 1)
        x = np.linalg.solve(s * np.eye(self.order) - self.a, np.broadcast_to(self.b[:, None], (s.shape[0], self.order, 1)))
        return (x[:, :, 0] @ self.c).reshape(omega.shape)

    def sampled_psd(self, frequency: np.ndarray, dt: float) -> np.ndarray:
        """One-sided PSD ((unit)^2/Hz) of the samples y_k at step dt: 2 dt H(z) Q H(z)^H with
        H(z) = C (zI - Phi)^-1, z = exp(j 2 pi f dt): the continuous spectrum with its aliases."""
        phi, q = self.discretise(dt)
        frequency = np.asarray(frequency, dtype=float)
        z = np.exp(2j * math.pi * frequency.reshape(-1, 1, 1) * dt)
        rhs = np.broadcast_to(self.c[:, None], (z.shape[0], self.order, 1))
        h = np.linalg.solve(np.swapaxes(z * np.eye(self.order) - phi, 1, 2), rhs)[:, :, 0]  # rows: C (zI - Phi)^-1
        return (2.0 * dt * np.real(np.einsum("ki,ij,kj->k", h, q, np.conj(h)))).reshape(frequency.shape)


@dataclass(frozen=True)
class DrydenTurbulence:
    """Dryden turbulence at ``altitude`` (m above ground) met at mean ``airspeed`` V (m/s), see the module
    docstring. ``intensity``: "light", "moderate", "severe" or W20 in m/s (>= 0; a number only up to
    1000 ft, where the low-altitude model needs nothing else). ``direction`` (rad): the azimuth of the u
    axis (the mean relative wind / flight path) from world +x toward +y.

    V is the speed of the air past the vehicle: the flight speed, or for a vehicle holding station in a
    mean wind, that wind's speed. Taylor's hypothesis needs the turbulence small against V.
    """

    airspeed: float  # m/s
    altitude: float  # m above ground
    intensity: float | str = "light"  # W20 m/s, or a named intensity
    direction: float = 0.0  # rad

    def __post_init__(self) -> None:
        require(
            math.isfinite(real(self.airspeed)) and real(self.airspeed) > 0.0,
            "airspeed",
            "> 0 m/s and finite (Taylor's frozen turbulence needs a mean speed)",
            self.airspeed,
        )
        require(
            math.isfinite(real(self.altitude)) and 0.0 < real(self.altitude) <= MAX_ALTITUDE_FT * FOOT,
            "altitude", f"in (0, {MAX_ALTITUDE_FT * FOOT:g}] m (above ground; Figure 7 ends at {MAX_ALTITUDE_FT:g} ft)", self.altitude,
        )  # fmt: skip
        names = ", ".join(repr(k) for k in INTENSITY_W20)
        if isinstance(self.intensity, str):
            require(self.intensity in INTENSITY_W20, "intensity", f"one of {names} or W20 >= 0 m/s", self.intensity)
        else:
            w20 = real(self.intensity)
            require(math.isfinite(w20) and w20 >= 0.0, "intensity", f"one of {names} or W20 >= 0 m/s and finite", self.intensity)
            require(
                w20 == 0.0 or self.altitude_ft <= LOW_ALTITUDE_FT,
                "intensity", f"one of {names} above {LOW_ALTITUDE_FT:g} ft = {LOW_ALTITUDE_FT * FOOT:g} m (the medium/high-altitude "
                f"sigma is read from MIL-F-8785C Figure 7 by name; altitude {self.altitude:g} m)", self.intensity,
            )  # fmt: skip
        require(math.isfinite(real(self.direction)), "direction", "finite (rad)", self.direction)
        scales = self.scales
        if any(v > 0.0 for v in scales.sigma):  # the filters' poles V / L: bounded as a wave's frequency, their time constants by a flight
            short, long = min(scales.length), max(scales.length)
            low, high = long / MAX_DURATION, short * MAX_WAVE_FREQUENCY
            require(low <= real(self.airspeed) <= high, "airspeed",
                    f"in [{low:.4g}, {high:.4g}] m/s at this altitude (the shaping filters' bandwidths V / L, L = {short:.4g} .. {long:.4g} m, "
                    f"within [1 / {MAX_DURATION:g} s, {MAX_WAVE_FREQUENCY:g} rad/s])", self.airspeed)  # fmt: skip

    @property
    def altitude_ft(self) -> float:
        return float(self.altitude) / FOOT

    @property
    def w20(self) -> float:
        """The mean wind speed at 20 ft, m/s (the low-altitude intensity parameter)."""
        return INTENSITY_W20[self.intensity] if isinstance(self.intensity, str) else float(self.intensity)

    @property
    def scales(self) -> DrydenScales:
        """L_u, L_v, L_w (m) and sigma_u, sigma_v, sigma_w (m/s) at this altitude and intensity."""
        h = self.altitude_ft
        if h <= LOW_ALTITUDE_FT or self.w20 == 0.0:
            length_ft, sigma = low_altitude_scales(min(h, LOW_ALTITUDE_FT), self.w20)
            if h > LOW_ALTITUDE_FT:  # zero intensity above 1000 ft: no turbulence, any length
                length_ft = (HIGH_ALTITUDE_SCALE_FT,) * 3
        else:
            assert isinstance(self.intensity, str)
            high = high_altitude_sigma(max(h, HIGH_ALTITUDE_FT), self.intensity) * FOOT
            if h >= HIGH_ALTITUDE_FT:
                length_ft, sigma = (HIGH_ALTITUDE_SCALE_FT,) * 3, (high,) * 3
            else:
                low_length, low_sigma = low_altitude_scales(LOW_ALTITUDE_FT, self.w20)
                s = (h - LOW_ALTITUDE_FT) / (HIGH_ALTITUDE_FT - LOW_ALTITUDE_FT)
                length_ft = tuple(a + s * (HIGH_ALTITUDE_SCALE_FT - a) for a in low_length)
                sigma = tuple(a + s * (high - a) for a in low_sigma)
        return DrydenScales(tuple(v * FOOT for v in length_ft), tuple(float(v) for v in sigma))  # type: ignore[arg-type]

    def filters(self) -> tuple[ShapingFilter, ShapingFilter, ShapingFilter]:
        """The unit-sigma shaping filters of u, v, w."""
        length = self.scales.length
        return tuple(ShapingFilter.dryden(axis, length[axis], float(self.airspeed)) for axis in range(3))  # type: ignore[return-value]

    def axes(self) -> np.ndarray:
        """3x3 matrix whose columns are the u, v, w axes in world coordinates."""
        a = float(self.direction)
        return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])

    def turbulence_axes_velocity(self, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, 3) turbulence (u, v, w) in the turbulence axes, m/s, on the uniform grid ``t``."""
        t = times(t)
        dt = uniform_step(t)
        z = rng.standard_normal((len(t), 5))
        sigma = np.array(self.scales.sigma)
        out = np.zeros((len(t), 3))
        if len(t) == 0 or not np.any(sigma > 0.0):
            return out
        for axis, (flt, cols) in enumerate(zip(self.filters(), (slice(0, 1), slice(1, 3), slice(3, 5)))):
            if sigma[axis] == 0.0:
                continue
            zs = np.ascontiguousarray(z[:, cols])
            x0 = _factor(flt.stationary_covariance()) @ zs[0]
            if len(t) > 1:
                phi, q = flt.discretise(dt)
                g = _factor(q)
            else:
                phi = g = np.zeros((flt.order, flt.order))
            out[:, axis] = sigma[axis] * _shape(phi, g, flt.c, x0, zs)
        return out + 0.0  # -0.0 -> 0.0

    def velocity(self, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, 3) turbulence velocity, world frame (m/s), on the uniform grid ``t``."""
        return self.turbulence_axes_velocity(t, rng) @ self.axes().T

    def psd(self, frequency: np.ndarray) -> np.ndarray:
        """(N, 3) one-sided Dryden PSD of u, v, w in (m/s)^2/Hz at ``frequency`` (Hz): 2 pi Phi(2 pi f)."""
        f = np.asarray(frequency, dtype=float)
        v = float(self.airspeed)
        cols = []
        for axis, (length, sigma) in enumerate(zip(self.scales.length, self.scales.sigma)):
            x2 = (length * 2.0 * math.pi * f / v) ** 2
            if axis == 0:
                phi = sigma**2 * (2.0 * length / (math.pi * v)) / (1.0 + x2)
            else:
                phi = sigma**2 * (length / (math.pi * v)) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2
            cols.append(2.0 * math.pi * phi)
        return np.stack(cols, axis=-1)

    def sampled_psd(self, frequency: np.ndarray, dt: float) -> np.ndarray:
        """(N, 3) exact one-sided PSD of the samples at step ``dt`` (the Dryden PSD plus its aliases)."""
        sigma = self.scales.sigma
        return np.stack([s**2 * flt.sampled_psd(frequency, dt) for s, flt in zip(sigma, self.filters())], axis=-1)

    def describe(self) -> str:
        return describe(self)


__all__ = ["DrydenScales", "DrydenTurbulence", "INTENSITY_W20", "ShapingFilter", "high_altitude_sigma", "low_altitude_scales"]
