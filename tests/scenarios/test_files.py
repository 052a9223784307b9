"""Scenario files (TOML): the paper's two as files, validation with file:line errors, a flight."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from quadctl.controllers import BUILTIN_CONTROLLERS
from quadctl.errors import ConfigError
from quadctl.runner import fly
from quadctl.scenarios import get_scenario, load_scenario_file
from quadctl.scenarios.files import loads_scenario, parse_expression
from quadctl.trajectories import Circle, FigureEight, Helix, Lissajous, MinimumSnap, SmoothStep

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("number", ["1", "2"])
def test_paper_files_equal_builtin(number):
    path = ROOT / "scenarios" / f"paper-{number}.toml"
    from_file = load_scenario_file(path)
    builtin = get_scenario(number)
    assert from_file.duration == builtin.duration
    assert from_file.transient == builtin.transient
    t = np.concatenate([np.linspace(0.0, builtin.duration, 7919), np.array(builtin.stages), np.array(builtin.stages) - 1e-9])
    t = t[(t >= 0.0) & (t <= builtin.duration)]
    np.testing.assert_allclose(from_file.reference(t), builtin.reference(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(from_file.disturbances(t), builtin.disturbances(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(from_file.stages, builtin.stages, rtol=0, atol=1e-12)
    assert len(from_file.steady_windows()) == len(builtin.steady_windows())
    np.testing.assert_allclose(from_file.steady_windows(), builtin.steady_windows(), rtol=0, atol=1e-12)


def test_get_scenario_accepts_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert get_scenario("scenarios/paper-2.toml").name == "paper-2"
    assert get_scenario(ROOT / "scenarios" / "paper-1.toml").name == "paper-1"
    plain = tmp_path / "hover"  # an existing file without the suffix
    plain.write_text("duration = 5\n[[waypoint]]\nt = 0\nx = 0\ny = 0\nz = 1\n")
    assert get_scenario(str(plain)).name == "hover"
    with pytest.raises(ConfigError, match="not found"):
        get_scenario(str(tmp_path / "missing.toml"))
    with pytest.raises(ConfigError, match="unknown scenario"):
        get_scenario("no-such-scenario")


def test_expressions_and_shorthands():
    assert parse_expression("2*pi") == 2.0 * math.pi
    assert parse_expression("-10 * pi") == -10.0 * math.pi
    assert parse_expression("5/7") == 5.0 / 7.0
    for bad in ("pi/0", "__import__('os')", "sin(1)", "1 +", "e"):
        with pytest.raises(ValueError):
            parse_expression(bad)
    text = """
duration = 10
trajectory.x = 1.0
trajectory.y = "pi"
trajectory.z = [{ start = 0, constant = 2 }, { start = 5, constant = 3, cosines = [{ amplitude = 1, frequency = 2 }] }]
yaw = [{ constant = 90 }]
[disturbance]
d_z = 0.5
"""
    s = loads_scenario(text)
    r = s.reference(np.array([1.0, 6.0]))
    assert r[0, 0] == 1.0 and r[0, 1] == math.pi and r[0, 2] == 2.0
    assert r[1, 2] == pytest.approx(3.0 + math.cos(12.0))
    assert r[0, 9] == pytest.approx(0.5 * math.pi)
    assert s.stages == (0.0, 5.0)
    np.testing.assert_array_equal(s.disturbances(np.array([3.0]))[0], [0, 0, 0.5, 0, 0, 0])


# (id, file text, expected line, parameter named in the message, another fragment of the message)
GOOD = """\
name = "square"
duration = 20
psi_d = 10
[[waypoint]]
t = 0
x = 0
y = 0
z = 1
[[waypoint]]
t = 5
x = 1
y = 0
z = 1
"""

NAMED = """\
duration = 30
[trajectory]
type = "circle"
center = [0, 0, 2]
radius = 1.5
period = 10
"""

SNAP = """\
duration = 30
[trajectory]
type = "minimum-snap"
[[trajectory.waypoint]]
t = 0
x = 0
y = 0
z = 1
[[trajectory.waypoint]]
t = 10
x = 1
y = 1
z = 2
"""

BAD = [
    ("syntax", 'name = "a"\nduration = 10 10\n', 2, "TOML syntax error", "column"),
    ("duplicate-key", GOOD.replace("psi_d = 10", "psi_d = 10\nduration = 30"), 4, "TOML syntax error", "overwrite"),
    ("unterminated-string", 'name = "a\nduration = 1\n', 1, "TOML syntax error", "Illegal character"),
    ("unknown-top-key", GOOD.replace("psi_d = 10", "psi = 10"), 3, "'psi'", "valid keys: name, description, duration"),
    ("unknown-waypoint-key", GOOD + "w = 2\n", 14, "waypoint[2].w", "valid keys: t, x, y, z"),
    ("missing-duration", GOOD.replace("duration = 20\n", ""), 1, "duration", "missing required key"),
    ("missing-waypoint-z", GOOD[: GOOD.rindex("z = 1")], 9, "waypoint[2].z", "missing required key"),
    ("duration-wrong-type", GOOD.replace("duration = 20", "duration = true"), 2, "duration", "must be a number (s), got boolean"),
    ("duration-bad-expression", GOOD.replace("duration = 20", 'duration = "twenty"'), 2, "duration", "'twenty'"),
    ("duration-inf", GOOD.replace("duration = 20", "duration = inf"), 2, "duration", "must be finite"),
    ("duration-negative", GOOD.replace("duration = 20", "duration = -4"), 2, "duration", "must be in (0, 86400] s, got -4.0"),
    ("transient-too-long", GOOD.replace("psi_d = 10", "psi_d = 10\ntransient = 20"), 4, "transient", "in [0, duration = 20 s)"),
    ("short-flight-default-transient", GOOD.replace("duration = 20", "duration = 1.5").replace("t = 5", "t = 1"), 2, "duration", "transient"),
    ("waypoint-x-nan", GOOD.replace("x = 1", "x = nan"), 11, "waypoint[2].x", "must be finite (m), got nan"),
    ("waypoint-first-not-zero", GOOD.replace("t = 0", "t = 1"), 5, "waypoint[1].t", "must be 0 s"),
    ("waypoint-not-increasing", GOOD + "[[waypoint]]\nt = 3\nx = 0\ny = 0\nz = 1\n", 15, "waypoint[3].t", "must be > 5 s"),
    ("waypoint-after-end", GOOD.replace("t = 5", "t = 20"), 10, "waypoint[2].t", "must be < duration = 20 s, got 20.0"),
    ("waypoint-date", GOOD.replace("t = 5", "t = 1979-05-27"), 10, "waypoint[2].t", "date-time"),
    ("waypoint-table-not-array", "duration = 5\n[waypoint]\nt = 0\nx = 0\ny = 0\nz = 1\n", 2, "waypoint", "[[waypoint]]"),
    ("no-trajectory", "duration = 5\npsi_d = 3\n", 1, "trajectory", "missing"),
    ("both-trajectories", GOOD + "[trajectory]\nx = 1\ny = 1\nz = 1\n", 14, "trajectory", "not both"),
    ("both-yaws", GOOD + "[[yaw]]\nconstant = 4\n", 14, "yaw", "psi_d"),
    ("trajectory-missing-z", "duration = 5\n[trajectory]\nx = 1\ny = 1\n", 2, "trajectory.z", "missing required key"),
    (
        "piece-starts-decrease",
        'duration = 9\ntrajectory.y = 0\ntrajectory.z = 1\n[[trajectory.x]]\nstart = 0\n[[trajectory.x]]\nstart = 4\n[[trajectory.x]]\nconstant = 1\nstart = "2 - 1"\n',
        10,
        "trajectory.x[3].start",
        "must be > 4 s",
    ),
    (
        "piece-default-start-twice",
        "duration = 9\ntrajectory.y = 0\ntrajectory.z = 1\ntrajectory.x = [\n  {constant = 1},\n  {constant = 2},\n]\n",
        6,
        "trajectory.x[2].start",
        "got 0.0",
    ),
    ("disturbance-first-start", GOOD + "[[disturbance.d_y]]\nstart = 1\nconstant = 0.5\n", 15, "disturbance.d_y[1].start", "must be 0 s"),
    ("unknown-disturbance", GOOD + "[disturbance]\nd_x = 0.1\nd_w = 0.2\n", 16, "disturbance.d_w", "valid keys: d_x, d_y, d_z, d_phi, d_theta, d_psi"),
    ("disturbance-single-table", GOOD + "[disturbance.d_x]\nconstant = 0.2\n", 14, "disturbance.d_x", "[[disturbance.d_x]]"),
    (
        "sinusoid-unknown-key",
        GOOD + "[[disturbance.d_x]]\nsinusoids = [\n  { amplitude = 1, frequency = 1 },\n  { amplitude = 1, freq = 2 },\n]\n",
        17,
        "disturbance.d_x[1].sinusoids[2].freq",
        "valid keys: amplitude, frequency, phase",
    ),
    (
        "cosine-missing-frequency",
        GOOD + "[[disturbance.d_phi]]\nstart = 0\ncosines = [{ amplitude = 0.5 }]\n",
        16,
        "disturbance.d_phi[1].cosines[1].frequency",
        "rad/s",
    ),
    (
        "phase-division-by-zero",
        GOOD + '[[disturbance.d_z]]\nsinusoids = [{ amplitude = 1, frequency = 1, phase = "pi/0" }]\n',
        15,
        "disturbance.d_z[1].sinusoids[1].phase",
        "'pi/0'",
    ),
    ("sinusoids-not-array", GOOD + "[[disturbance.d_z]]\nsinusoids = 0.5\n", 15, "disturbance.d_z[1].sinusoids", "must be an array"),
    ("cosine-entry-number", GOOD + "[[disturbance.d_z]]\ncosines = [0.5]\n", 15, "disturbance.d_z[1].cosines[1]", "must be a table"),
    (
        "yaw-amplitude-nan",
        GOOD.replace("psi_d = 10\n", "") + "[[yaw]]\nsinusoids = [{amplitude = -nan, frequency = 1}]\n",
        14,
        "yaw[1].sinusoids[1].amplitude",
        "finite (deg)",
    ),
    ("typo-suggestion", GOOD.replace("psi_d = 10", "psid = 10"), 3, "'psid'", "did you mean 'psi_d'?"),
    (
        "locator-comments-quotes-headers",
        '# [not a table]\nname = "it\'s" # [[waypoint]]\ndescription = "a \\" [[waypoint]] # b"\nduration = 5\n'
        '[[ waypoint ]]   # spaced header\nt = 0\nx = 0\ny = "0" # \'\n\'z\' = 1\n[[waypoint]]\n"t" = 1\nx = [0]\n',
        12,
        "waypoint[2].x",
        "must be a number (m), got array",
    ),
    ("name-not-string", GOOD.replace('name = "square"', "name = 3"), 1, "name", "non-empty string"),
    ("quoted-key-multiline-string", 'description = """\nline one\n"""\n"d" = 1\n' + GOOD, 4, "'d'", "valid keys"),
    # named trajectories ([trajectory] type = ...)
    ("type-unknown", NAMED.replace('"circle"', '"circel"'), 3, "trajectory.type", "did you mean 'circle'?"),
    ("type-not-string", NAMED.replace('"circle"', "3"), 3, "trajectory.type", "must be a string, one of circle, helix, lissajous"),
    ("named-missing-radius", NAMED.replace("radius = 1.5\n", ""), 2, "trajectory.radius", "missing required key"),
    ("named-radius-negative", NAMED.replace("radius = 1.5", "radius = -1.5"), 5, "trajectory.radius", "must be > 0 m, got -1.5"),
    ("named-center-short", NAMED.replace("[0, 0, 2]", "[0, 0]"), 4, "trajectory.center", "must be an array of 3 numbers (m), got 2"),
    ("named-center-number", NAMED.replace("[0, 0, 2]", "2.0"), 4, "trajectory.center", "got float 2.0"),
    ("named-center-element", NAMED.replace("center = [0, 0, 2]", "center = [\n  0,\n  0,\n  nan,\n]"), 7, "trajectory.center[3]", "must be finite (m)"),
    ("named-unknown-key", NAMED + "climb_rate = 0.1\n", 7, "trajectory.climb_rate", "valid keys: type, center, radius, period, phase, clockwise, start"),
    ("named-axis-key", NAMED + "x = 1\n", 7, "trajectory.x", "unknown key 'trajectory.x' of type = 'circle'; valid keys: type, center"),
    ("named-start-after-end", NAMED + "start = 30\n", 7, "trajectory.start", "in [0, duration = 30 s)"),
    ("named-clockwise-number", NAMED + "clockwise = 1\n", 7, "trajectory.clockwise", "must be true or false, got integer 1"),
    ("named-period-expression", NAMED.replace("period = 10", 'period = "2*p"'), 6, "trajectory.period", "'2*p'"),
    ("pieces-key-without-type", "duration = 5\n[trajectory]\nradius = 1\n", 3, "trajectory.radius", "valid keys: type, x, y, z"),
    ("named-and-waypoints", GOOD + '[trajectory]\ntype = "circle"\n', 14, "trajectory", "not both"),
    (
        "lissajous-frequency-short",
        'duration = 5\n[trajectory]\ntype = "lissajous"\ncenter = [0, 0, 1]\namplitude = [1, 1, 0]\nfrequency = [1, 2]\n',
        6,
        "trajectory.frequency",
        "3 numbers (rad/s)",
    ),
    (
        "smooth-step-missing-duration",
        'duration = 5\n[trajectory]\ntype = "smooth-step"\nfrom = [0, 0, 1]\nto = [1, 0, 1]\n',
        2,
        "trajectory.duration",
        "missing required key",
    ),
    ("snap-no-waypoints", 'duration = 5\n[trajectory]\ntype = "minimum-snap"\n', 2, "trajectory.waypoint", "missing required key"),
    (
        "snap-waypoint-single-table",
        'duration = 5\n[trajectory]\ntype = "minimum-snap"\n[trajectory.waypoint]\nt = 0\nx = 0\ny = 0\nz = 1\n',
        4,
        "trajectory.waypoint",
        "[[trajectory.waypoint]]",
    ),
    ("snap-one-waypoint", SNAP[: SNAP.index("[[trajectory.waypoint]]\nt = 10")], 4, "trajectory.waypoint", "at least 2 tables"),
    ("snap-not-increasing", SNAP.replace("t = 10", "t = 0"), 10, "trajectory.waypoint[2].t", "must be > 0 s"),
    ("snap-after-end", SNAP.replace("t = 10", "t = 31"), 10, "trajectory.waypoint[2].t", "must be <= duration = 30 s, got 31.0"),
    ("snap-negative-time", SNAP.replace("t = 0\n", "t = -1\n"), 5, "trajectory.waypoint[1].t", "must be >= 0 s"),
    ("snap-missing-z", SNAP[: SNAP.rindex("z = 2")], 9, "trajectory.waypoint[2].z", "missing required key"),
    ("snap-unknown-key", SNAP + "w = 1\n", 14, "trajectory.waypoint[2].w", "valid keys: t, x, y, z"),
]


@pytest.mark.parametrize("text, line, parameter, fragment", [case[1:] for case in BAD], ids=[case[0] for case in BAD])
def test_bad_file(tmp_path, text, line, parameter, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_scenario_file(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}: "), message
    assert parameter in message, message
    assert fragment in message, message
    assert "\n" not in message


def test_bad_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'duration = 5\nname = "caf\xe9"\n')
    with pytest.raises(ConfigError, match=re.escape(f"{path}:2: ") + ".*UTF-8"):
        load_scenario_file(path)


def test_good_base_loads():
    s = loads_scenario(GOOD)
    assert s.name == "square" and s.stages == (0.0, 5.0) and s.yaw.evaluate(np.array([0.0]))[0] == math.radians(10)


def test_waypoint_file_flies(tmp_path):
    path = tmp_path / "hop.toml"
    path.write_text(
        """\
name = "hop"
description = "a 1 m hop and a side step"
duration = 1.5   # s
transient = 0.5  # s
psi_d = 5        # deg

[[waypoint]]
t = 0
x = 0.0
y = 0.0
z = 1.0

[[waypoint]]
t = 1.0
x = 0.2
y = 0.0
z = 1.0

[[disturbance.d_z]]
constant = 0.1
"""
    )
    scenario = get_scenario(str(path))
    result = fly("ndob-afntsm", str(path), start="reference", inertia_variation=0.0)
    assert result.status == "ok"
    assert result.scenario == "hop"
    assert result.time[-1] == pytest.approx(1.5, abs=0.01)
    np.testing.assert_allclose(result.references, scenario.reference(result.time), atol=1e-12)
    assert result.info["steady_windows"] == [[0.5, 1.0]]  # stages 0 and 1 s, each minus 0.5 s; 1.5 s is the end


# --------------------------------------------------------------------------------------------------
# named trajectories ([trajectory] type = ...) and the example files that use them

NAMED_CASES = [
    (
        'type = "circle"\ncenter = [1, 2, 3]\nradius = 1.5\nperiod = "2*pi"\nphase = 0.3\nclockwise = true\nstart = 4',
        Circle((1.0, 2.0, 3.0), 1.5, 2 * math.pi, 0.3, True, 4.0),
    ),
    ('type = "helix"\ncenter = [0, 0, 1]\nradius = 1\nperiod = 8\nclimb_rate = 0.05', Helix((0.0, 0.0, 1.0), 1.0, 8.0, 0.05)),
    (
        'type = "lissajous"\ncenter = [0, 0, 2]\namplitude = [1, 0.5, 0.2]\nfrequency = [0.5, 1.0, 0.25]\nphase = [0, "pi/2", 0]',
        Lissajous((0.0, 0.0, 2.0), (1.0, 0.5, 0.2), (0.5, 1.0, 0.25), (0.0, math.pi / 2, 0.0)),
    ),
    ('type = "figure-eight"\ncenter = [0, 0, 2]\namplitude = [1.5, 0.75]\nperiod = 20\nstart = 6', FigureEight((0.0, 0.0, 2.0), (1.5, 0.75), 20.0, 6.0)),
    ('type = "smooth-step"\nfrom = [0, 0, 1]\nto = [1, -1, 2]\nstart = 2\nduration = 3', SmoothStep((0.0, 0.0, 1.0), (1.0, -1.0, 2.0), 2.0, 3.0)),
    (
        'type = "minimum-snap"\n[[trajectory.waypoint]]\nt = 1\nx = 0\ny = 0\nz = 1\n[[trajectory.waypoint]]\nt = 4\nx = 1\ny = 2\nz = 2\n'
        "[[trajectory.waypoint]]\nt = 9\nx = 0\ny = 1\nz = 1.5",
        MinimumSnap([(0.0, 0.0, 1.0), (1.0, 2.0, 2.0), (0.0, 1.0, 1.5)], [1.0, 4.0, 9.0]),
    ),
]


@pytest.mark.parametrize("table, trajectory", NAMED_CASES, ids=[type(c[1]).__name__ for c in NAMED_CASES])
def test_named_trajectory_equals_python(table, trajectory):
    """Each named type reads into the same trajectory as the Python class: the reference equals it exactly,
    and its stages are the trajectory's (the start of a periodic curve after a hold)."""
    scenario = loads_scenario(f"duration = 20\npsi_d = 5\n[trajectory]\n{table}\n")
    t = np.linspace(0.0, 20.0, 2001)
    for d in (0, 1, 2):
        np.testing.assert_array_equal(scenario.reference(t)[:, 3 * d : 3 * d + 3], trajectory.evaluate(t, d))
    assert scenario.stages == trajectory.starts
    assert scenario.yaw.evaluate(np.array([3.0]))[0] == math.radians(5)


def test_example_files_are_the_python_trajectories():
    eight = load_scenario_file(ROOT / "scenarios" / "figure-eight.toml")
    snap = load_scenario_file(ROOT / "scenarios" / "waypoints.toml")
    t = np.linspace(0.0, 46.0, 4601)
    np.testing.assert_array_equal(eight.reference(t)[:, :3], FigureEight((0.0, 0.0, 2.0), (1.5, 0.75), 20.0, 6.0).position(t))
    assert eight.stages == (0.0, 6.0) and eight.steady_windows() == [(2.0, 6.0), (8.0, 46.0)]
    points = [(0.0, 0.0, 2.0), (2.0, 0.0, 2.5), (2.0, 2.0, 3.0), (0.0, 2.0, 2.5), (0.0, 0.0, 2.0)]
    times = [5.0, 11.0, 17.0, 23.0, 29.0]
    np.testing.assert_allclose(snap.reference(np.array(times))[:, :3], points, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(snap.reference(t[t < 35])[:, :3], MinimumSnap(points, times).position(t[t < 35]))
    assert snap.stages == (0.0,)


@pytest.mark.parametrize("file", ["figure-eight.toml", "waypoints.toml"])
def test_example_files_fly_every_builtin_controller(file):
    """The five built-in controllers fly both example files to the end (analytic plant, the paper's 30 %
    inertia variation, from the origin). ESI (eq. (80), over the steady windows) recorded in docs/world.md."""
    path = ROOT / "scenarios" / file
    rows = []
    for name in BUILTIN_CONTROLLERS:
        result = fly(name, str(path), plant="analytic")
        assert result.status == "ok", (name, result.failure)
        esi = result.metrics().esi
        assert all(math.isfinite(esi[k]) for k in ("x", "y", "z", "psi"))
        rows.append(f"{name}: " + " ".join(f"{k}={v:.2e}" for k, v in esi.items()))
    print(f"\n{file} ESI:\n  " + "\n  ".join(rows))


def test_the_loader_says_is_a_directory_not_does_not_exist(tmp_path):
    with pytest.raises(ConfigError, match="is a directory") as info:
        load_scenario_file(tmp_path)
    assert "does not exist" not in str(info.value)


@pytest.mark.parametrize("name", ["evil\x1b[2J", "bell\x07", "rtl\u202eexe.toml", "new\nline"])
def test_control_characters_in_a_scenario_name_are_refused_escaped(name):
    text = f"name = {name!r}\nduration = 4\ntransient = 1\n".replace("'", '"') + "[[waypoint]]\nt = 0\nx = 0\ny = 0\nz = 1\n"
    text = text.replace(repr(name).strip("'"), name.encode("unicode_escape").decode().replace("\\x", "\\u00"))
    with pytest.raises(ConfigError) as info:
        loads_scenario(text, "s.toml")
    message = str(info.value)
    assert message.startswith("s.toml:1: name must be printable text") and not any(c in message for c in "\x1b\x07\u202e\n")
