"""Stage parameters drawn per flight (quadctl.stages.draws): the distributions, the flight's draws and
the refusals of a scenario file at its line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadctl.errors import ConfigError
from quadctl.runner import fly
from quadctl.scenarios.files import load_scenario_file
from quadctl.stages.draws import Distribution, DrawnStage, draw_stages, drawn_stage

SCENARIO = """name = "drawn-sensors"
duration = 4.0
transient = 1.0

[[waypoint]]
t = 0.0
x = 0.0
y = 0.0
z = 1.0
"""
DRAWN = """
[[stage]]
type = "imu"
accel_density = { uniform = [1.2e-3, 2.4e-3] }
gyro_walk = { loguniform = [1.0e-6, 1.0e-5] }

[[stage]]
type = "mocap"
position_noise = { uniform = [0.5e-3, 2.0e-3] }
latency = { choice = [0.0, 0.009, 0.018] }

[[stage]]
type = "ekf"
"""
SUPPORT = {"imu.accel_density": (1.2e-3, 2.4e-3), "imu.gyro_walk": (1.0e-6, 1.0e-5), "mocap.position_noise": (0.5e-3, 2.0e-3)}


def drawn_scenario(tmp_path: Path, stages: str = DRAWN) -> Path:
    path = tmp_path / "drawn.toml"
    path.write_text(SCENARIO + stages, encoding="utf-8")
    return path


def test_each_distribution_draws_inside_its_support_and_covers_it():
    """10,000 draws each: inside the support; the uniform's mean within 4 standard errors of (lo + hi)/2;
    the log-uniform's log mean at the logs' midpoint; every choice drawn, each about a third of the time."""
    rng = np.random.default_rng(1)
    n = 10_000
    uniform = np.array([Distribution("uniform", (2.0, 5.0)).draw(rng) for _ in range(n)])
    assert uniform.min() >= 2.0 and uniform.max() <= 5.0
    assert abs(uniform.mean() - 3.5) < 4 * 3.0 / math.sqrt(12 * n)
    logu = np.array([Distribution("loguniform", (1e-6, 1e-4)).draw(rng) for _ in range(n)])
    assert logu.min() >= 1e-6 and logu.max() <= 1e-4
    assert abs(np.log(logu).mean() - math.log(1e-5)) < 4 * math.log(100.0) / math.sqrt(12 * n)
    choice = np.array([Distribution("choice", (0.0, 0.009, 0.018)).draw(rng) for _ in range(n)])
    counts = np.array([(choice == v).sum() for v in (0.0, 0.009, 0.018)])
    assert counts.sum() == n and (np.abs(counts / n - 1 / 3) < 4 * math.sqrt(2 / 9 / n)).all()


def test_a_flight_draws_from_its_seed_inside_the_support_and_records_the_draws(tmp_path):
    """The same seed flies the same sensors (and the same bits); another seed others; every drawn value
    in its distribution's support, and the flown stages' parameters are the draws (info["sensors"])."""
    path = str(drawn_scenario(tmp_path))
    a, b, c = (fly("pid", path, seed=seed) for seed in (3, 3, 4))
    assert a.ok and b.ok and c.ok
    assert a.info["draws"] == b.info["draws"] and np.array_equal(a.measured, b.measured)
    assert a.info["draws"] != c.info["draws"]
    for r in (a, c):
        draws = r.info["draws"]
        assert set(draws) == {*SUPPORT, "mocap.latency"}
        for key, (lo, hi) in SUPPORT.items():
            assert lo <= draws[key] <= hi, (key, draws[key])
        assert draws["mocap.latency"] in (0.0, 0.009, 0.018)
        assert r.info["sensors"]["imu_accel_density"] == draws["imu.accel_density"]
        assert r.info["sensors"]["mocap_latency"] == draws["mocap.latency"]
        assert any(draws["imu.accel_density"] == float(s.split("accel_density=")[1].split(",")[0]) for s in r.info["stages"]["sensor"] if s.startswith("Imu("))


def test_draws_are_each_stages_own_stream():
    """The j-th drawn stage draws from default_rng([seed, DRAW_STREAM, j]): its values do not depend on
    what else the flight draws, and a stage without distributions is left as it is."""
    imu = drawn_stage("imu", {"accel_density": {"uniform": [1e-3, 2e-3]}})
    mocap = drawn_stage("mocap", {"latency": {"choice": [0.0, 0.009]}, "dropout": 0.0})
    plain = drawn_stage("ekf", {})
    assert isinstance(imu, DrawnStage) and not isinstance(plain, DrawnStage)
    alone, draws_alone = draw_stages([imu], seed=7)
    both, draws_both = draw_stages([imu, plain, mocap], seed=7)
    assert draws_alone["imu.accel_density"] == draws_both["imu.accel_density"] and both[1] is plain
    assert both[2].dropout == 0.0 and both[2].latency == draws_both["mocap.latency"]


@pytest.mark.parametrize("line, text, message", [
    (4, 'accel_density = { uniform = [-1.0e-3, 2.0e-3] }', "imu.accel_density = uniform(-0.001, 0.002) reaches -0.001: imu.accel_density must be in [0, 1e+06]"),
    (4, 'gyro_walk = { loguniform = [0.0, 1.0e-5] }', "loguniform must be [lo, hi] with 0 < lo <= hi"),
    (4, 'gyro_density = { uniform = [2.0e-3, 1.0e-3] }', "uniform must be [lo, hi] with lo <= hi"),
    (4, 'accel_walk = { choice = [] }', "choice must be a non-empty array"),
    (4, 'accel_bias = { choice = [0.0, -0.1] }', "reaches -0.1: imu.accel_bias must be in [0, 1e+06]"),
    (4, 'rate = { uniform = [0.0, 1000.0] }', "imu.rate must be > 0"),
    (4, 'gyro_walk = { uniform = "1e-6" }', "uniform must be [lo, hi]"),
    (4, 'gyro_walk = { uniform = [1.0e-6, "a"] }', "uniform must be [lo, hi] with lo <= hi of finite numbers"),
    (4, 'gyro_walk = { choice = [true] }', "choice must be a non-empty array"),
    (4, 'gyro_walk = { uniform = [1.0e-6, nan] }', "uniform must be [lo, hi] with lo <= hi of finite numbers"),
])  # fmt: skip
def test_a_distribution_the_stage_refuses_is_refused_at_its_line(tmp_path, line, text, message):
    path = drawn_scenario(tmp_path, f'\n[[stage]]\ntype = "imu"\n{text}\n')
    first = len(SCENARIO.splitlines())
    with pytest.raises(ConfigError) as err:
        load_scenario_file(str(path))
    assert str(err.value).startswith(f"{path}:{first + line}: ") and message in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


def test_a_drawn_latency_off_the_control_steps_is_refused_at_the_stage_line(tmp_path):
    path = drawn_scenario(tmp_path, '\n[[stage]]\ntype = "imu"\n\n[[stage]]\ntype = "mocap"\nlatency = { choice = [0.005] }\n')
    with pytest.raises(ConfigError, match=r"drawn.toml:\d+: mocap.latency must be a whole number of control steps"):
        fly("pid", str(path))
