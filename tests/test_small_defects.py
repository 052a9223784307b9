"""The smaller defects of reliability round 3, one test each, named after it: messages that say what is
wrong with what the user typed, checks that come before the flight, loaders that say what they found."""

from __future__ import annotations

import os

import numpy as np
import pytest

import quadctl.runner
from quadctl.cli import main
from quadctl.errors import ConfigError
from quadctl.result import FlightResult
from quadctl.scenarios.files import load_scenario_file, loads_scenario

WAYPOINT = "[[waypoint]]\nt = 0\nx = 0\ny = 0\nz = 1\n"


@pytest.fixture
def no_flight(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the flight started before the bad input was refused")

    monkeypatch.setattr(quadctl.runner, "make_plant", refuse)
    monkeypatch.setattr(quadctl.runner, "run_pipeline", refuse)


def one_line(argv, capsys) -> str:
    capsys.readouterr()
    code = main(argv)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and not ln.startswith("quadctl: compiling")]
    assert code == 2 and len(err) == 1 and err[0].startswith("quadctl: error: "), (code, err)
    return err[0]


def test_stage_without_a_value_names_the_stage_option_not_set(no_flight, capsys):
    line = one_line(["fly", "--stage", "sensor-noise:position", "--duration", "3"], capsys)
    assert "--stage 'sensor-noise'" in line and "NAME:param=value" in line and "--set" not in line


def test_video_avi_is_refused_before_the_flight(tmp_path, no_flight, capsys):
    line = one_line(["fly", "--duration", "3", "--video", str(tmp_path / "x.avi")], capsys)
    assert "--video must end in one of .mp4, .mkv, .mov" in line


def test_over_long_save_name_is_refused_before_the_flight(tmp_path, no_flight, capsys):
    line = one_line(["fly", "--duration", "3", "--save", str(tmp_path / ("f" * 260 + ".npz"))], capsys)
    assert "--save" in line and "longer than its file system allows (255 bytes)" in line


def test_save_name_at_the_file_system_limit_is_written(tmp_path, capsys):
    target = tmp_path / ("f" * 251 + ".npz")  # 255 bytes: the temporary name beside it must fit too
    assert main(["fly", "--duration", "3", "--save", str(target)]) == 0
    assert len(FlightResult.load(target)) > 0 and [p.name for p in tmp_path.iterdir()] == [target.name]


def test_sensor_rate_error_in_a_scenario_file_names_its_file_and_line(tmp_path, capsys):
    path = tmp_path / "rate.toml"
    path.write_text("duration = 4.0\ntransient = 1.0\n" + WAYPOINT + '\n[[stage]]\ntype = "sensor-rate"\nperiod = 0.01\n')
    line = one_line(["fly", "--scenario", str(path), "--duration", "3"], capsys)
    assert f"{path}:9: sensor period must be a whole multiple of control_dt" in line


@pytest.mark.parametrize("load", [FlightResult.load, load_scenario_file])
def test_loaders_say_is_a_directory_not_does_not_exist(load, tmp_path):
    with pytest.raises(ConfigError, match="is a directory") as info:
        load(tmp_path)
    assert "does not exist" not in str(info.value)


def test_gains_loader_says_is_a_directory(tmp_path, no_flight, capsys):
    assert "is a directory" in one_line(["fly", "--duration", "3", "--gains", str(tmp_path)], capsys)


def test_scenario_file_that_is_a_fifo_is_refused_without_blocking(tmp_path, no_flight, capsys):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    assert "is a FIFO, not a file" in one_line(["fly", "--scenario", str(fifo), "--duration", "3"], capsys)


@pytest.mark.parametrize("name", ["evil\x1b[2J", "bell\x07", "rtl\u202eexe.toml", "new\nline"])
def test_control_characters_in_a_scenario_name_are_refused_escaped(name):
    text = f"name = {name!r}\nduration = 4\ntransient = 1\n".replace("'", '"') + WAYPOINT
    text = text.replace(repr(name).strip("'"), name.encode("unicode_escape").decode().replace("\\x", "\\u00"))
    with pytest.raises(ConfigError) as info:
        loads_scenario(text, "s.toml")
    message = str(info.value)
    assert message.startswith("s.toml:1: name must be printable text") and not any(c in message for c in "\x1b\x07\u202e\n")


def test_record_signals_empty_blames_the_option_not_the_controller(capsys):
    assert main(["fly", "--duration", "3", "--record-signals", ""]) == 0
    out = capsys.readouterr().out
    assert "record_signals (--record-signals) left out the signals it is computed from (phi_d, theta_d)" in out
    assert "declares no signal" not in out


def test_env_and_view_refuse_what_fly_refuses():
    import quadctl.env as env

    for kwargs, parameter in ((dict(physics_dt=1e-12), "physics_dt"), (dict(seed=-1), "seed"), (dict(seed=2**70), "seed"),
                              (dict(physics_dt=10.0), "physics_dt"), (dict(inertia_variation="0.3"), "inertia_variation"),
                              (dict(start_offset="abcdef"), "start_offset")):  # fmt: skip
        with pytest.raises(ConfigError, match=parameter):
            env.load(**kwargs)


def test_view_bounds_come_before_the_display(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":99")  # a display said to be there: the bound is still the first line
    assert "physics_dt must be in [1e-06, 0.1] s, got 1e-09" in one_line(["view", "--physics-dt", "1e-9"], capsys)
    assert "seed must be an integer" in one_line(["view", "--seed", "-5"], capsys)


@pytest.mark.parametrize("command", [["fly"], ["compare", "--processes", "1"], ["montecarlo", "--runs", "2", "--scheduler", "serial"]])
def test_disturbance_scale_1e308_is_refused_naming_the_bound(command, tmp_path, no_flight, capsys):
    """1e308 x scenario 1's 0.8 m/s^2 is finite, so a finiteness check passes it and MuJoCo resets at
    the first step; the scaled disturbance is bounded by MAX_DISTURBANCE, from the scenario's peak."""
    line = one_line([*command, "--disturbance-scale", "1e308", *(["--out", str(tmp_path / "sweep")] if command[0] == "montecarlo" else [])], capsys)
    assert "disturbance_scale must be <= 1.25e+06 here (the scenario's disturbances reach 0.8 m/s^2" in line and line.endswith("got 1e+308")
    assert not (tmp_path / "sweep").exists()


def test_disturbance_scale_bound_holds_for_env_load_and_a_sweep_range():
    import quadctl.env as env
    from quadctl.montecarlo import Perturbations, run_montecarlo

    with pytest.raises(ConfigError, match=r"disturbance_scale must be <= 1\.25e\+06 here"):
        env.load("1", disturbance_scale=1e308)
    with pytest.raises(ConfigError, match=r"disturbance_scale must be <= 1\.21951e\+06 here .* reach 0\.82 m/s\^2"):
        run_montecarlo("pid", "2", 2, 0, Perturbations(disturbance_scale=(1.0, 1e300)), scheduler="serial", progress=False)


def test_disturbance_scale_at_the_bound_flies_and_the_peak_bounds_every_played_value():
    from quadctl.bounds import MAX_DISTURBANCE
    from quadctl.scenarios import get_scenario
    from quadctl.spec import FlightSpec

    for name in ("1", "2", "tuning"):
        scenario = get_scenario(name)
        t = np.arange(0.0, scenario.duration + 7.0, 1e-3)  # past the end: a time shift plays those pieces
        played = np.abs(scenario.disturbances(t)).max()
        assert played <= scenario.disturbance_peak and played > 0.99 * scenario.disturbance_peak
        scale = MAX_DISTURBANCE / scenario.disturbance_peak
        assert FlightSpec(scenario=name, disturbance_scale=scale).disturbance_scale == scale
        with pytest.raises(ConfigError, match="disturbance_scale"):
            FlightSpec(scenario=name, disturbance_scale=np.nextafter(scale, np.inf))


def test_scenario_disturbance_beyond_the_bound_names_the_signal_not_the_scale(tmp_path, no_flight, capsys):
    """A scenario's own disturbance of 1e300 m/s^2 flew (MuJoCo reset at once); bounded where it is
    declared, by the same MAX_DISTURBANCE, it is refused naming the signal, not disturbance_scale."""
    path = tmp_path / "pushy.toml"
    path.write_text("duration = 4.0\ntransient = 1.0\n" + WAYPOINT + "[[disturbance.d_x]]\nstart = 0\nconstant = 1e300\n")
    line = one_line(["fly", "--scenario", str(path)], capsys)
    assert "pushy.toml:1: scenario 'pushy': d_x must be at most 1e+06 m/s^2 or rad/s^2 in magnitude" in line and "disturbance_scale" not in line
