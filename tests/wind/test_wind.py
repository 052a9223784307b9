"""Wind models (quadctl.wind): exact shapes, the Dryden filters against MIL-F-8785C, the generated
turbulence's PSD and variance, seeding, parameter errors. The measured numbers are in docs/world.md."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from scipy.signal import welch

from quadctl.errors import ConfigError
from quadctl.wind import FOOT, KNOT, ConstantWind, DiscreteGust, DrydenTurbulence, WindModel, WindSum
from quadctl.wind.dryden import FIGURE7_SIGMA_FTPS, low_altitude_scales

DT = 0.009  # s, the default physics step (quadctl.model.PAPER_TIMESTEP)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# --------------------------------------------------------------------------------------------------
# constant wind and the discrete gust: exact


def test_constant_wind_exact():
    t = np.arange(1000) * DT
    wind = ConstantWind((3.0, -1.5, 0.25))
    v = wind.velocity(t, rng())
    assert v.shape == (1000, 3)
    assert np.array_equal(v, np.tile([3.0, -1.5, 0.25], (1000, 1)))
    assert isinstance(wind, WindModel)
    assert wind.describe() == "ConstantWind(velocity_world=(3.0, -1.5, 0.25))"


def test_gust_shape_exact():
    """v = A/2 (1 - cos(pi (t - t0)/d)) on [t0, t0 + d], 0 before, A after: at the quarter points of
    the rise the profile is exactly 0, 1/4 (t0 + d/3), 1/2, 3/4 (t0 + 2d/3), 1."""
    amplitude = np.array([4.0, -2.0, 1.0])
    gust = DiscreteGust(tuple(amplitude), start=3.0, duration=1.5)
    t = np.array([0.0, 2.999, 3.0, 3.5, 3.75, 4.0, 4.5, 4.5000001, 10.0])
    expected = np.array([0.0, 0.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0])[:, None] * amplitude
    np.testing.assert_allclose(gust.velocity(t, rng()), expected, rtol=0, atol=1e-12)
    grid = np.arange(2000) * DT  # against the formula on the flight grid
    s = (grid - 3.0) / 1.5
    formula = np.where(s < 0, 0.0, np.where(s > 1, 1.0, 0.5 * (1 - np.cos(np.pi * s))))[:, None] * amplitude
    np.testing.assert_allclose(gust.velocity(grid, rng()), formula, rtol=0, atol=1e-12)
    slope = np.diff(gust.shape(np.array([3.0, 3.0 + 1e-7, 4.5 - 1e-7, 4.5]))) / 1e-7  # C^1: zero slope at both ends
    assert abs(slope[0]) < 1e-5 and abs(slope[2]) < 1e-5


def test_gust_from_length_and_sum():
    gust = DiscreteGust.from_length((0.0, 5.0, 0.0), start=1.0, length=30.0, airspeed=10.0)  # d_m = 30 m at 10 m/s: 3 s
    assert gust.duration == 3.0
    back = WindSum((gust, DiscreteGust((0.0, -5.0, 0.0), start=6.0, duration=3.0)))  # rise, hold 2 s, fall
    v = back.velocity(np.array([0.0, 2.5, 4.0, 5.0, 7.5, 9.0, 12.0]), rng())[:, 1]
    np.testing.assert_allclose(v, [0.0, 2.5, 5.0, 5.0, 2.5, 0.0, 0.0], rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------------
# Dryden: the scales, the filters and the discretisation, exact


def test_low_altitude_scales_match_mil_f_8785c():
    """h = 50 ft: L_w = 50 ft, L_u = L_v = 50 / (0.177 + 0.000823 * 50)^1.2 ft, sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 * 50)^0.4; W20 of "moderate" is 30 kt."""
    turb = DrydenTurbulence(airspeed=10.0, altitude=50 * FOOT, intensity="moderate")
    base = 0.177 + 0.000823 * 50.0
    np.testing.assert_allclose(turb.scales.length, np.array([50 / base**1.2, 50 / base**1.2, 50.0]) * FOOT, rtol=1e-13)
    sigma_w = 0.1 * 30 * 1852 / 3600
    np.testing.assert_allclose(turb.scales.sigma, [sigma_w / base**0.4, sigma_w / base**0.4, sigma_w], rtol=1e-13)
    assert KNOT == 1852 / 3600 and FOOT == 0.3048
    numeric = DrydenTurbulence(airspeed=10.0, altitude=50 * FOOT, intensity=30 * KNOT)
    assert numeric.scales == turb.scales


def test_medium_high_altitude_and_transition():
    """Above 2000 ft: L = 1750 ft on every axis and sigma from MIL-F-8785C Figure 7; between 1000 and
    2000 ft each L and sigma linear in altitude; continuous at both ends."""
    high = DrydenTurbulence(airspeed=100.0, altitude=3750 * FOOT, intensity="severe")
    assert high.scales.length == pytest.approx((1750 * FOOT,) * 3, rel=1e-13)
    assert high.scales.sigma == pytest.approx((23.0 * FOOT,) * 3, rel=1e-13)  # a point of the table
    at = {h: DrydenTurbulence(airspeed=50.0, altitude=h * FOOT, intensity="light").scales for h in (1000.0, 1000.0 + 1e-6, 1500.0, 2000.0 - 1e-6, 2000.0)}
    np.testing.assert_allclose(at[1000.0 + 1e-6].length, at[1000.0].length, rtol=1e-8)
    np.testing.assert_allclose(at[2000.0 - 1e-6].sigma, at[2000.0].sigma, rtol=1e-8)
    low_l, low_s = low_altitude_scales(1000.0, 15 * KNOT)
    high_s = (6.9 + (7.4 - 6.9) * 250 / 2000) * FOOT  # Figure 7, light, at 2000 ft
    np.testing.assert_allclose(at[1500.0].length, [0.5 * (a + 1750) * FOOT for a in low_l], rtol=1e-12)
    np.testing.assert_allclose(at[1500.0].sigma, [0.5 * (a + high_s) for a in low_s], rtol=1e-12)
    assert set(FIGURE7_SIGMA_FTPS) == {"light", "moderate", "severe"}


@pytest.mark.parametrize("altitude", [2.0, 30.0, 1500 * FOOT, 5000.0])
def test_filters_are_the_dryden_spectra(altitude):
    """|H(j w)|^2 of the state-space filters equals Phi_u, Phi_v, Phi_w of the specification and the
    stationary output variance C P C^T is sigma^2, both to 1e-12."""
    turb = DrydenTurbulence(airspeed=8.0, altitude=altitude, intensity="severe")
    omega = np.logspace(-4, 3, 71)
    sigma = np.array(turb.scales.sigma)
    for axis, flt in enumerate(turb.filters()):
        gain = np.abs(flt.response(omega)) ** 2 * sigma[axis] ** 2
        np.testing.assert_allclose(2 * math.pi * gain, turb.psd(omega / (2 * math.pi))[:, axis], rtol=1e-12)
        assert flt.c @ flt.stationary_covariance() @ flt.c == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("dt", [DT, 0.05, 1.0])
def test_discretisation_is_exact(dt):
    """The sampled filters' autocovariance C Phi^k P C^T equals the continuous Dryden correlation at
    lag k dt (to 1e-12): R_u = sigma^2 exp(-V tau / L), R_v = R_w = sigma^2 (1 - V tau / (2 L)) exp(-V tau / L)."""
    turb = DrydenTurbulence(airspeed=12.0, altitude=10.0, intensity="light")
    v = turb.airspeed
    for axis, (flt, length) in enumerate(zip(turb.filters(), turb.scales.length)):
        phi, q = flt.discretise(dt)
        p = flt.stationary_covariance()
        np.testing.assert_allclose(phi @ p @ phi.T + q, p, rtol=0, atol=1e-14)  # stationary from the first sample
        lag = np.arange(0, 400, 7) * dt
        x = v * lag / length
        exact = np.exp(-x) if axis == 0 else (1 - x / 2) * np.exp(-x)
        sampled = [flt.c @ np.linalg.matrix_power(phi, k) @ p @ flt.c for k in range(0, 400, 7)]
        np.testing.assert_allclose(sampled, exact, rtol=0, atol=1e-12)


@pytest.mark.parametrize("pole_dt", [0.5, 5.0, 54.0, 700.0, 1e4])
@pytest.mark.parametrize("airspeed, altitude", [(12.0, 10.0), (3000.0, 0.5)])
def test_discretisation_of_a_fast_wind_on_a_slow_step_is_finite_and_exact(pole_dt, airspeed, altitude):
    """V dt / L large (a fast wind at low altitude): Van Loan's block holds exp(+V dt / L), which loses
    Q's digits long before it overflows (at ~700: a RuntimeWarning, then NaN turbulence). Phi against
    its closed form exp(-x) [[1, 0], [x, 1]] (x = V dt / L), Q against its defining integral
    int_0^dt e^(A s) pi B B^T e^(A^T s) ds by adaptive quadrature."""
    from scipy.integrate import quad_vec

    turb = DrydenTurbulence(airspeed=airspeed, altitude=altitude, intensity="light")
    for flt, length in zip(turb.filters(), turb.scales.length):
        tau = length / turb.airspeed
        dt = pole_dt * tau
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            phi, q = flt.discretise(dt)

        def transition(s):
            return np.array([[math.exp(-s / tau)]]) if flt.order == 1 else math.exp(-s / tau) * np.array([[1.0, 0.0], [s / tau, 1.0]])

        np.testing.assert_allclose(phi, transition(dt), rtol=1e-13, atol=1e-13)  # Phi <= 1
        noise = math.pi * np.outer(flt.b, flt.b)
        exact, _ = quad_vec(lambda s: transition(s) @ noise @ transition(s).T, 0.0, min(dt, 60.0 * tau), epsabs=0.0, epsrel=1e-13)
        np.testing.assert_allclose(q, exact, rtol=1e-11, atol=1e-13 * np.abs(exact).max())


def test_sampled_psd_is_the_aliased_dryden_psd():
    """The exact PSD of the samples (sampled_psd) is the Dryden PSD folded about the Nyquist frequency:
    sum over k of G(|f + k fs|) (truncated at |k| <= 4000; the tail is below 1e-4 of the sum)."""
    turb = DrydenTurbulence(airspeed=20.0, altitude=5.0, intensity="moderate")
    fs = 1 / DT
    f = np.array([0.01, 1.0, fs / 10, fs / 4, 0.49 * fs])
    k = np.arange(-4000, 4001)
    folded = np.array([turb.psd(np.abs(fi + k * fs)).sum(axis=0) for fi in f])
    np.testing.assert_allclose(turb.sampled_psd(f, DT), folded, rtol=1e-4)
    alias_db = 10 * np.log10(turb.sampled_psd(np.array([fs / 10]), DT) / turb.psd(np.array([fs / 10])))
    assert np.all((0 < alias_db) & (alias_db < 0.15))  # aliasing at fs/10: +0.14 dB


# --------------------------------------------------------------------------------------------------
# Dryden: the generated turbulence, statistically

SPECTRUM_CASE = {"airspeed": 20.0, "altitude": 5.0, "intensity": "moderate"}  # L_u = L_v = 36.6 m, L_w = 5 m
SPECTRUM_RUNS, SPECTRUM_SAMPLES = 4, 1_000_000  # 4 seeds x 1e6 steps of 0.009 s: T = 36000 s = 19700 L_u/V


@pytest.fixture(scope="module")
def long_runs():
    turb = DrydenTurbulence(**SPECTRUM_CASE)
    t = np.arange(SPECTRUM_SAMPLES) * DT
    return turb, [turb.turbulence_axes_velocity(t, rng(seed)) for seed in range(SPECTRUM_RUNS)]


def band_errors_db(turb, runs, axis, reference, high=0.1 / DT):
    """Welch PSD of axis ``axis`` averaged over the runs, against ``reference(f)`` in bands of 1/5
    decade from 0.05 V/L (rad/s, i.e. 0.05 V/(2 pi L) Hz) to ``high`` (default fs/10 = Nyquist/5):
    10 log10 of the ratio of the band means. Segments hold 4 cycles of the lowest frequency (Hann,
    50 % overlap)."""
    length = turb.scales.length[axis]
    low = 0.05 * turb.airspeed / length / (2 * math.pi)
    nperseg = 2 ** math.ceil(math.log2(4 / (low * DT)))
    psd = np.mean([welch(run[:, axis], fs=1 / DT, nperseg=nperseg)[1] for run in runs], axis=0)
    f = np.fft.rfftfreq(nperseg, DT)
    model = reference(f)
    edges = low * 10 ** np.arange(0.0, math.log10(high / low), 0.2)
    edges = np.append(edges, high)
    return np.array([10 * math.log10(psd[(f >= a) & (f < b)].mean() / model[(f >= a) & (f < b)].mean()) for a, b in zip(edges, edges[1:])])


def test_psd_matches_dryden_within_1_5_db(long_runs):
    """Each axis's Welch PSD is within +-1.5 dB of the Dryden form in every 1/5-decade band from
    0.05 V/L to Nyquist/5 (u, v: 0.0044-11.1 Hz, 19 bands; w: 0.032-11.1 Hz, 13 bands), on the
    default physics step 0.009 s at V = 20 m/s, h = 5 m (the samples depend on V dt / L only: this is
    also V = 10 m/s on a 0.018 s grid). Measured worst band: u 0.86 dB, v 0.31 dB, w 0.15 dB, each in
    its lowest bands, which hold ~100 degrees of freedom (0.5 dB standard deviation); the samples'
    aliases add +0.14 dB at fs/10, included. Against the samples' exact (aliased) PSD the check runs
    up to 0.45 fs (where aliasing adds +3.1 dB to the Dryden form): the same worst bands, 0.86, 0.31,
    0.15 dB."""
    turb, runs = long_runs
    worst, worst_sampled = [], []
    for axis in range(3):
        err = band_errors_db(turb, runs, axis, lambda f, a=axis: turb.psd(f)[:, a])
        worst.append(np.max(np.abs(err)))
        assert np.all(np.abs(err) < 1.5), (axis, err)
        sampled = band_errors_db(turb, runs, axis, lambda f, a=axis: turb.sampled_psd(f, DT)[:, a], high=0.45 / DT)
        worst_sampled.append(np.max(np.abs(sampled)))
        assert np.all(np.abs(sampled) < 1.5), (axis, sampled)
    print("worst band error (dB) u, v, w: against Dryden", np.round(worst, 2), "against the sampled PSD to 0.45 fs", np.round(worst_sampled, 2))


def test_variance_matches_sigma_squared(long_runs):
    """Sample variance / sigma^2 within 5 % on each axis over 4 x 1e6 steps (T = 36000 s). The standard
    error of the variance estimator of a correlated Gaussian process is sigma^2 sqrt(2 sum_k rho_k^2 / N)
    (rho_k the autocorrelation at lag k dt, from the exact sampled filters): 1.0 % for u (L_u/V = 1.8 s),
    0.8 % for v, 0.3 % for w (L_w/V = 0.25 s), so 5 % is at least 5 standard errors. Measured ratios:
    u 0.9921, v 0.9863, w 1.0038."""
    turb, runs = long_runs
    n = SPECTRUM_RUNS * SPECTRUM_SAMPLES
    sigma2 = np.array(turb.scales.sigma) ** 2
    ratio = np.mean([run.var(axis=0) for run in runs], axis=0) / sigma2
    for axis, flt in enumerate(turb.filters()):
        phi, _ = flt.discretise(DT)
        p = flt.stationary_covariance()
        rho, x = [], p @ flt.c
        for _ in range(20000):  # out to 36 L_u/V: rho below 1e-15
            rho.append(flt.c @ x)
            x = phi @ x
        rho = np.array(rho)
        se = math.sqrt(2 * (2 * np.sum(rho**2) - rho[0] ** 2) / n)
        assert 0.05 >= 4 * se, (axis, se)
        assert abs(ratio[axis] - 1) < 0.05, (axis, ratio)
    print("variance / sigma^2 u, v, w:", np.round(ratio, 4))


# --------------------------------------------------------------------------------------------------
# Dryden: seeding, axes, zero intensity, the grid


def test_seeding():
    turb = DrydenTurbulence(airspeed=5.0, altitude=3.0, intensity="light")
    t = np.arange(5000) * DT
    a, b = turb.velocity(t, rng(7)), turb.velocity(t, rng(7))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, turb.velocity(t, rng(8)))
    assert np.array_equal(turb.velocity(t[:1234], rng(7)), a[:1234])  # a prefix of the grid, a prefix of the array
    shifted = turb.velocity(t + 100.0, rng(7))  # stationary: the start time does not matter
    np.testing.assert_allclose(shifted, a, rtol=0, atol=1e-12)
    double = DrydenTurbulence(airspeed=5.0, altitude=3.0, intensity=2 * turb.w20).velocity(t, rng(7))
    np.testing.assert_allclose(double, 2 * a, rtol=1e-12, atol=1e-15)  # common random numbers across intensities


def test_zero_intensity_is_exactly_zero():
    t = np.arange(3000) * DT
    for altitude in (2.0, 1000.0):
        generator = rng(3)
        v = DrydenTurbulence(airspeed=4.0, altitude=altitude, intensity=0.0).velocity(t, generator)
        assert np.array_equal(v, np.zeros((3000, 3))) and not np.signbit(v).any()
        after = generator.standard_normal()
        generator = rng(3)
        generator.standard_normal((3000, 5))
        assert generator.standard_normal() == after  # the same draws as any intensity


def test_axes_to_world():
    """u along ``direction`` in the horizontal plane, v to its left, w up."""
    t = np.arange(2000) * DT
    base = DrydenTurbulence(airspeed=6.0, altitude=4.0, intensity="moderate")
    uvw = base.turbulence_axes_velocity(t, rng(1))
    np.testing.assert_allclose(base.velocity(t, rng(1)), uvw, rtol=0, atol=1e-15)
    turned = DrydenTurbulence(airspeed=6.0, altitude=4.0, intensity="moderate", direction=math.pi / 2).velocity(t, rng(1))
    np.testing.assert_allclose(turned, np.column_stack([-uvw[:, 1], uvw[:, 0], uvw[:, 2]]), rtol=0, atol=1e-14)


def test_grid_checks():
    turb = DrydenTurbulence(airspeed=5.0, altitude=3.0)
    assert turb.velocity(np.array([0.0]), rng()).shape == (1, 3)
    for model in (turb, ConstantWind(), DiscreteGust((1.0, 0.0, 0.0), 0.0, 1.0)):
        assert model.velocity(np.zeros(0), rng()).shape == (0, 3)
    with pytest.raises(ConfigError, match="t must be a uniform grid"):
        turb.velocity(np.array([0.0, 0.01, 0.03]), rng())
    with pytest.raises(ConfigError, match="t must be an increasing time grid"):
        turb.velocity(np.array([1.0, 0.0]), rng())
    with pytest.raises(ConfigError, match="t must be finite"):
        turb.velocity(np.array([0.0, np.nan]), rng())


# --------------------------------------------------------------------------------------------------
# parameter errors: one ConfigError naming the parameter

BAD = [
    (lambda: ConstantWind((1.0, 2.0)), "velocity_world must be 3 finite numbers (m/s)"),
    (lambda: ConstantWind((1.0, math.inf, 0.0)), "velocity_world must be 3 finite numbers"),
    (lambda: DiscreteGust((1.0, 0.0, 0.0), start=-1.0, duration=1.0), "start must be >= 0 s"),
    (lambda: DiscreteGust((1.0, 0.0, 0.0), start=0.0, duration=0.0), "duration must be > 0 s"),
    (lambda: DiscreteGust(("a", 0.0, 0.0), start=0.0, duration=1.0), "amplitude must be 3 finite numbers"),
    (lambda: DiscreteGust.from_length((1.0, 0.0, 0.0), 0.0, length=10.0, airspeed=0.0), "airspeed must be > 0 m/s"),
    (lambda: DrydenTurbulence(airspeed=0.0, altitude=3.0), "airspeed must be > 0 m/s"),
    (lambda: DrydenTurbulence(airspeed=5.0, altitude=-1.0), "altitude must be in (0, 24384] m"),
    (lambda: DrydenTurbulence(airspeed=5.0, altitude=3.0, intensity="strong"), "intensity must be one of 'light', 'moderate', 'severe'"),
    (lambda: DrydenTurbulence(airspeed=5.0, altitude=3.0, intensity=-2.0), "intensity must be one of"),
    (lambda: DrydenTurbulence(airspeed=5.0, altitude=500.0, intensity=10.0), "above 1000 ft"),
    (lambda: DrydenTurbulence(airspeed=5.0, altitude=3.0, direction=math.nan), "direction must be finite"),
    (lambda: DrydenTurbulence(airspeed=1e300, altitude=2.0, intensity="severe"), "airspeed must be in [0.0001784, 2e+06] m/s at this altitude"),
    (lambda: DrydenTurbulence(airspeed=1e-300, altitude=2.0, intensity=10.0), "airspeed must be in [0.0001784, 2e+06] m/s at this altitude"),
    (lambda: WindSum(()), "models must be a non-empty tuple"),
    (lambda: WindSum((ConstantWind(), 3.0)), "models[1] must be a wind model"),
]


@pytest.mark.parametrize("make, message", BAD, ids=[m.split(" must")[0] for _, m in BAD])
def test_parameter_errors(make, message):
    with pytest.raises(ConfigError, match=re.escape(message)) as info:
        make()
    assert "\n" not in str(info.value)
