"""Closed-loop flights: every registered controller on both paper scenarios and both plants.

Generic checks hold for any controller (status, finiteness, the eq. (76) limits). Accuracy and
plant-agreement bounds are for the paper's NDOB-AFNTSM; they were measured first (default seed 0 and
seeds 0-7, numbers in the comments) and set with margin, tight enough that a broken piece fails them:
e.g. the command filter's old sampled-acceleration bias gave 0.84 m in scenario 1's first window.
Run with ``-s`` to see the measured values next to their bounds.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from quadctl.controllers import BUILTIN_CONTROLLERS
from quadctl.result import FlightResult
from quadctl.runner import fly
from quadctl.scenarios import PiecewiseSignal, Scenario

SCENARIO_NAMES = ("1", "2")
PLANTS = ("mujoco", "analytic")
ARRAYS = ("time", "states", "references", "commands", "applied", "disturbances", "signals")
U1_MAX, TAU_MAX = 26.55, 1.0  # eq. (76)
VIRTUAL_MAX = {"ux": 2.0, "uy": 2.0, "uz": 7.0}  # eq. (76), m/s^2


@functools.lru_cache(maxsize=None)
def flight(controller: str, scenario: str, plant: str) -> FlightResult:
    return fly(controller, scenario, plant=plant)


def check(label: str, measured: float, tol: float) -> None:
    print(f"[{label}] measured {measured:.4g}  bound {tol:.3g}")
    assert measured <= tol, f"{label}: measured {measured:.4g} > bound {tol:.3g}"


CASES = [(c, s, p) for c in BUILTIN_CONTROLLERS for s in SCENARIO_NAMES for p in PLANTS]


@pytest.mark.parametrize(("controller", "scenario", "plant"), CASES)
def test_flight_is_ok_finite_and_inside_eq76(controller, scenario, plant):
    r = flight(controller, scenario, plant)
    assert r.status == "ok", r.failure
    assert len(r) == math.ceil(r.info["duration"] / r.dt - 1e-9)  # the whole flight was flown
    for name in ARRAYS:
        assert np.isfinite(getattr(r, name)).all(), name
    for label, u in (("commanded", r.commands), ("applied", r.applied)):
        assert u[:, 0].min() >= 0.0 and u[:, 0].max() <= U1_MAX, f"{label} U1"
        assert np.abs(u[:, 1:]).max() <= TAU_MAX, f"{label} U2..U4"
    for name, limit in VIRTUAL_MAX.items():
        if r.has_signal(name):
            assert np.abs(r.signal(name)).max() <= limit, name


# --- NDOB-AFNTSM accuracy after each transient (Remark 6 windows) -------------------------------
# Measured max |p - p_d| per steady window, seed 0 (MuJoCo / eq. (6)); worst over seeds 0-7:
#   scenario 1: [2, 2pi) 0.478 / 0.472 (0.503), [2pi+2, 40) 0.049 / 0.044 (0.058);
#               second half of each window 0.042 / 0.044 (0.045)
#   scenario 2: windows 0.22-0.27 / 0.07-0.25 (0.326); second halves <= 0.059 / 0.063 (0.068)
# The first window of scenario 1 still holds the end of the 3.5 m climb from the origin with |U_x|,
# |U_y| <= 2 m/s^2, and each scenario-2 window starts 2 s after a 2 m step: the bounds are ~1.4x the
# worst seed. The second halves show the settled accuracy.
WINDOW_BOUNDS = {"1": (0.70, 0.08), "2": (0.45, 0.45, 0.45, 0.45, 0.45)}
SETTLED_BOUND = {"1": 0.07, "2": 0.10}


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
def test_ndob_afntsm_position_error_after_each_transient(scenario, plant):
    r = flight("ndob-afntsm", scenario, plant)
    err = np.linalg.norm(r.position - r.reference_position, axis=1)
    windows = r.info["steady_windows"]
    assert len(windows) == len(WINDOW_BOUNDS[scenario])
    for (a, b), bound in zip(windows, WINDOW_BOUNDS[scenario]):
        in_window = (r.time >= a) & (r.time < b)
        check(f"s{scenario} {plant} max |e_p| on [{a:.3g}, {b:.3g})", err[in_window].max(), bound)
        settled = (r.time >= 0.5 * (a + b)) & (r.time < b)
        check(f"s{scenario} {plant} max |e_p| on [{0.5 * (a + b):.3g}, {b:.3g})", err[settled].max(), SETTLED_BOUND[scenario])


# --- the MuJoCo rigid body against eq. (6) --------------------------------------------------------
# Same controller, same disturbances; the plants differ by eq. (2)'s omega = dzeta/dt and the Euler-
# rate gyroscopic terms of eq. (6), so their gap scales with the attitude excursion. Measured max
# |p_mujoco - p_eq6| over the flight, seed 0: scenario 1 0.033 m (seeds 0-7: <= 0.037), scenario 2
# 0.118 m (the 2 m steps saturate |U2|, |U3|); the loop is contracting, so the gap does not build up.
PLANT_GAP = {"1": 0.06, "2": 0.20}


@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
def test_mujoco_and_eq6_plants_agree_under_ndob_afntsm(scenario):
    # the generalized-force path: the very wrench eq. (6) applies (xfrc_applied vs it: tests/plant/test_wrench.py)
    a, b = fly("ndob-afntsm", scenario, plant="mujoco-generalized"), flight("ndob-afntsm", scenario, "analytic")
    assert np.array_equal(a.time, b.time)
    gap = np.linalg.norm(a.position - b.position, axis=1)
    check(f"s{scenario} max |p_mujoco - p_eq6|", gap.max(), PLANT_GAP[scenario])
    # the gap is not growing at the end: the last 10 s stay under half the bound
    check(f"s{scenario} max gap, last 10 s", gap[a.time >= a.time[-1] - 10.0].max(), 0.5 * PLANT_GAP[scenario])


# --- determinism and seeds ------------------------------------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
def test_same_flight_twice_is_bitwise_identical(plant):
    first, second = flight("ndob-afntsm", "1", plant), fly("ndob-afntsm", "1", plant=plant)
    for name in ARRAYS:
        assert getattr(first, name).tobytes() == getattr(second, name).tobytes(), name
    assert first.info["vehicle"] == second.info["vehicle"]


def _short_scenario() -> Scenario:
    c = PiecewiseSignal.constant
    return Scenario(
        name="hop-0.9s", description="to (0.5, 0, 1) m at 0.3 rad yaw for 0.9 s", duration=0.9, transient=0.3,
        position=(c(0.5), c(0.0), c(1.0)), yaw=c(0.3), disturbance=(c(0.0),) * 6,
    )  # fmt: skip


def test_seed_draws_the_vehicle_inertia():
    """inertia_variation 0.3: each moment scaled by U(0.7, 1.3) from the seed ("30% random variation")."""
    short = _short_scenario()
    runs = {seed: fly("ndob-afntsm", short, plant="analytic", seed=seed) for seed in (0, 1)}
    again = fly("ndob-afntsm", short, plant="analytic", seed=1)
    inertia = {s: np.array(r.info["vehicle"]["inertia"]) for s, r in runs.items()}
    nominal = np.array(runs[0].info["nominal"]["inertia"])
    assert not np.array_equal(inertia[0], inertia[1])  # a different seed, a different vehicle
    assert np.array_equal(np.array(again.info["vehicle"]["inertia"]), inertia[1])  # same seed, same
    for s in (0, 1):
        ratio = inertia[s] / nominal
        assert (ratio >= 0.7).all() and (ratio <= 1.3).all()
        assert runs[s].info["vehicle"]["mass"] == runs[s].info["nominal"]["mass"]  # mass_variation 0
    # and the flight feels it: tilting and yawing with other moments gives other attitudes
    assert not np.array_equal(runs[0].euler, runs[1].euler)


# --- hover and a step, every controller, no disturbance -----------------------------------------------
CALM = tuple(PiecewiseSignal.constant(0.0) for _ in range(6))


def _hold_then_step(step: float) -> Scenario:
    """At rest on (1, -1, 2) m, yaw 10 deg; at t = 3 s x_d steps by ``step`` m; 12 s."""
    from quadctl.scenarios import Piece

    x = PiecewiseSignal((Piece(0.0, 1.0), Piece(3.0, 1.0 + step))) if step else PiecewiseSignal.constant(1.0)
    return Scenario(
        name="hover-step", description="hover, then a step in x", duration=12.0,
        position=(x, PiecewiseSignal.constant(-1.0), PiecewiseSignal.constant(2.0)),
        yaw=PiecewiseSignal.constant(math.radians(10.0)), disturbance=CALM,
    )  # fmt: skip


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
def test_every_controller_holds_hover_on_the_nominal_vehicle(controller, plant):
    """Started at rest on the reference with the desired yaw: it stays within 1 mm and 1 mrad."""
    r = fly(controller, _hold_then_step(0.0), plant=plant, start="reference", inertia_variation=0.0)
    assert r.ok, r.failure
    e = r.tracking_errors()
    check(f"hover {controller}/{plant} position", float(np.max(np.abs(r.position - r.reference_position))), 1e-3)
    check(f"hover {controller}/{plant} yaw", float(np.max(np.abs(e["psi"]))), 1e-3)


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
def test_every_controller_tracks_a_one_metre_step(controller, plant):
    """A 1 m step in x at 3 s (30 % inertia variation): settled to 5 cm by 9 s, overshoot under 10 cm, y and z
    held to 2 cm. Measured: settled 4e-5 (fgtsmc) to 0.019 m (pid), overshoot <= 0.021 m, cross-axis <= 0.0045 m."""
    r = fly(controller, _hold_then_step(1.0), plant=plant, start="reference")
    assert r.ok, r.failure
    err = r.position - r.reference_position
    late = r.time >= 9.0
    check(f"step {controller}/{plant} settled |e_x|", float(np.max(np.abs(err[late, 0]))), 0.05)
    check(f"step {controller}/{plant} overshoot", float(np.max(r.position[:, 0]) - 2.0), 0.10)
    check(f"step {controller}/{plant} cross-axis", float(np.max(np.abs(err[:, 1:]))), 0.02)
    assert np.all(np.abs(r.applied[:, 1:]) <= TAU_MAX + 1e-12) and np.all((r.applied[:, 0] >= 0) & (r.applied[:, 0] <= U1_MAX + 1e-12))


# --- plants agree under the continuous compensator (docs/paper-notes.md #8) ----------------
# Flights cut after the events where a saturation switches (scenario 1: the jump of x'_d at 2 pi; scenario
# 2: the x saturation ending at 10.13 s and the stage change at 40 s). At `fast` (controller and physics
# at 0.0009 s) MuJoCo's xfrc path and the Newton-Euler rigid body fly the same ESI to 4 digits and eq. (6)
# within 3 % (measured 1.8 %; its yaw kinematics differ: the replay test below); at `zoh` (0.009 s) the yaw loop's
# 2-step limit cycle (paper-notes #15) makes every flight sensitive to 1e-5 of the disturbance (2.5 cm
# on one plant alone), so the plants stay only within CROSS_ZOH of each other.
CROSS_DURATION = {"1": 12.0, "2": 42.0}
CROSS_FAST, CROSS_FAST_EQ6, CROSS_ZOH = 5e-4, 0.03, 0.25


@functools.cache
def _cross_esi(scenario: str, plant: str, dt: float) -> dict[str, float]:
    r = fly("ndob-afntsm", scenario, plant=plant, physics_dt=dt, duration=CROSS_DURATION[scenario])
    assert r.ok
    return {s: r.metrics().esi[s] for s in "xyz"}


@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
@pytest.mark.parametrize("dt", [0.0009, 0.009])
def test_plants_fly_the_same_esi_under_the_continuous_compensator(scenario, dt):
    ne = _cross_esi(scenario, "newton-euler", dt)
    for plant, tol in (("mujoco", CROSS_FAST if dt < 0.005 else CROSS_ZOH), ("analytic", CROSS_FAST_EQ6 if dt < 0.005 else CROSS_ZOH)):
        other = _cross_esi(scenario, plant, dt)
        for s in "xyz":
            check(f"s{scenario} dt={dt} ESI {s}: |{plant} / newton-euler - 1|", abs(other[s] / ne[s] - 1.0), tol)


def test_open_loop_replay_eq6_against_the_rigid_body():
    """The inputs and disturbances of a flight (scenario 2, 0.0009 s, from 10 s, the issue-15 state)
    replayed open-loop for 0.3 s from the same state: MuJoCo's generalized path and the Newton-Euler body
    agree to round-off; eq. (6) has the same roll/pitch rates within 1e-3 rad/s (measured 6e-4, 7e-4)
    but integrates the yaw rate as if it were the body rate r, so its psi' misses the kinematic part
    psi' - r/(c phi c theta) ~ sin(phi) theta' of the rigid body, whose change over the replay,
    int (sin phi theta'' + cos phi phi' theta') dt, is 0.043 rad/s; that term explains the yaw gap to 2e-4."""
    from quadctl.frames import body_rates_from_euler_rates
    from quadctl.plant import make_plant
    from quadctl.runner import nominal_params, vehicle_for_flight

    dt = 0.0009
    r = fly("ndob-afntsm", "2", physics_dt=dt, duration=10.5)
    vehicle = vehicle_for_flight(nominal_params(), inertia_variation=0.3, mass_variation=0.0, seed=0)
    k0, n = int(round(10.0 / dt)), int(round(0.3 / dt))
    s = r.states[k0]
    out = {}
    for name in ("analytic", "newton-euler", "mujoco-generalized"):
        plant = make_plant(name, params=vehicle, timestep=dt)
        plant.reset(position=s[0:3], euler=s[3:6], velocity=s[6:9], body_rates=body_rates_from_euler_rates(s[3], s[4], *s[9:12]))
        rates, angles = [], []
        for k in range(k0, k0 + n):
            d = r.disturbances[k]
            plant.set_disturbance(tuple(d[0:3]), tuple(d[3:6]))
            plant.apply_command(*r.applied[k])
            plant.step()
            rates.append(plant.euler_rates())
            angles.append(plant.euler())
        out[name] = (np.array(rates), np.array(angles))
    (eq6, _), (body, body_angles) = out["analytic"], out["newton-euler"]
    check("replay: |MuJoCo (generalized) - Newton-Euler| Euler rates", np.abs(out["mujoco-generalized"][0] - body).max(), 1e-10)
    for i, axis in enumerate(("phi", "theta")):
        check(f"replay: |eq. (6) - rigid body| {axis}'", np.abs(eq6[:, i] - body[:, i]).max(), 1e-3)
    gap = body[:, 2] - eq6[:, 2]
    kinematic = np.sin(body_angles[:, 0]) * body[:, 1] - math.sin(s[3]) * s[10]
    assert np.abs(gap).max() > 0.02  # the yaw gap is real ...
    check("replay: |psi' gap - kinematic term|", np.abs(gap - kinematic).max(), 2e-4)  # ... and it is this term


# --- figure-eight-gusts: the compensator's capture in deep, long saturation (docs/paper-notes.md #8) -----
# A turbulence gust holds u_y at its 2 m/s^2 limit from 11.9 s to 17 s. The default flight's own sigma_y and
# delta_y, replayed through both forms from 11 s to 18 s: the continuous form is the flown delta_hat_y
# (bit for bit), and the printed form on the same inputs stays within 0.003 of it over the first second of
# the saturation (measured 0.0027, while delta_hat_y reaches -1.12) and within 0.036 wherever |delta| >= w;
# the two part only on the exit step through 0 < |delta| < w (0.15 at 16.97 s: the printed ratio term at
# |delta| = 0.06, the discontinuity the continuous form removes). The y ESI gap of this scenario (printed
# 0.135, continuous 3.69) is not the position loop's capture: it is decided by the attitude loop's form,
# and it is one branch of a chaotic flight (0.1 mm of start moves the printed form to 1.98): paper-notes #8.
GUSTS_FILE = "figure-eight-gusts.toml"
ONSET_CAPTURE, DEEP_CAPTURE = 0.01, 0.1


def test_continuous_compensator_captures_like_the_printed_one_in_figure_eight_gusts():
    from pathlib import Path

    from quadctl.controllers.compensator import SaturationCompensator
    from quadctl.controllers.ndob_afntsm import NdobAfntsmGains
    from quadctl.scenarios.files import load_scenario_file

    scenario = load_scenario_file(Path(__file__).resolve().parent.parent / "scenarios" / GUSTS_FILE)
    r = fly("ndob-afntsm", scenario)
    assert r.ok
    g = NdobAfntsmGains()
    w = g.compensator_width * g.loop.virtual_limits.uy_max
    sigma, delta, flown = r.signal("sigma_y"), r.signal("delta_y"), r.signal("delta_hat_y")
    k0, k1 = (int(np.searchsorted(r.time, t)) for t in (11.0, 18.0))
    forms = {f: SaturationCompensator(g.compensator_rate, g.compensator_threshold, f, w) for f in ("printed", "continuous")}
    replay = {f: np.empty(k1 - k0) for f in forms}
    for f, comp in forms.items():
        comp.value = flown[k0 - 1]  # the signal is delta_hat after the step's advance
        for j, k in enumerate(range(k0, k1)):
            comp.advance(sigma[k], delta[k], r.dt)  # p(h) = 1 on the position axes
            replay[f][j] = comp.value
    check("figure-eight-gusts: |continuous replay - flown delta_hat_y|", np.abs(replay["continuous"] - flown[k0:k1]).max(), 1e-12)
    saturated = np.abs(delta[k0:k1]) > 0.0
    t = r.time[k0:k1]
    onset = t[np.argmax(saturated)]
    assert 11.5 < onset < 12.5 and saturated.sum() * r.dt > 4.0  # a deep, long saturation
    gap = np.abs(replay["printed"] - replay["continuous"])
    first_second = (t >= onset) & (t < onset + 1.0)
    assert np.abs(replay["printed"][first_second]).max() > 1.0  # there is a large error to capture
    check("figure-eight-gusts onset (1 s): |printed - continuous| delta_hat_y", gap[first_second].max(), ONSET_CAPTURE)
    check("figure-eight-gusts |delta| >= w: |printed - continuous| delta_hat_y", gap[np.abs(delta[k0:k1]) >= w].max(), DEEP_CAPTURE)
