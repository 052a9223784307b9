"""quadctl.FlightSpec: one description of a flight, checked once, the same refusal everywhere.

Every consumer (fly, the environment, the viewer, every command) builds its flight through the spec,
so a hostile value gets one answer: the same ConfigError line, naming the parameter, the bound and
the value, from the library and from each command line (exit 2, before any flight or display)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import quadctl
import quadctl.env as qe
from quadctl.cli import main
from quadctl.errors import ConfigError
from quadctl.spec import DivergenceLimits, FlightSpec

# (field, flag, value as Python, value as typed, the refusal): each bound of quadctl.bounds and the names
HOSTILE = [
    ("physics_dt", "--physics-dt", 1e-9, "1e-9", "physics_dt must be in [1e-06, 0.1] s, got 1e-09"),
    ("physics_dt", "--physics-dt", 10.0, "10", "physics_dt must be in [1e-06, 0.1] s, got 10"),
    ("physics_dt", "--physics-dt", math.nan, "nan", "physics_dt must be in [1e-06, 0.1] s, got nan"),
    ("control_dt", "--control-dt", math.nan, "nan", "control_dt must be in [physics_dt = 0.009 s, 1 s], got nan"),
    ("control_dt", "--control-dt", 0.01, "0.01", "control_dt must be a whole multiple of physics_dt = 0.009 s, got 0.01"),
    ("seed", "--seed", -1, "-1", "seed must be an integer in [0, 2**63 - 1], got -1"),
    ("seed", "--seed", 2**70, str(2**70), f"seed must be an integer in [0, 2**63 - 1], got {2**70}"),
    ("inertia_variation", "--inertia-variation", 1.5, "1.5", "inertia_variation must be in [0, 1), got 1.5"),
    ("mass_variation", "--mass-variation", -0.1, "-0.1", "mass_variation must be in [0, 1), got -0.1"),
    ("duration", "--duration", 1e9, "1e9", "duration must be in (the scenario's transient = 2, 86400] s, got 1000000000.0"),
    ("disturbance_scale", "--disturbance-scale", -1.0, "-1", "disturbance_scale must be >= 0 and finite, got -1.0"),
    ("start", "--start", "sideways", "sideways", "unknown start 'sideways'"),
    ("vehicle", "--vehicle", "nosuch", "nosuch", "unknown vehicle 'nosuch'"),
]
#: The commands that fly a flight of the spec's options (montecarlo's --seed is the sweep's own).
COMMANDS = ("fly", "compare", "explain", "view", "montecarlo")


def _refusal(fn) -> str:  # noqa: ANN001
    with pytest.raises(ConfigError) as info:
        fn()
    return str(info.value)


@pytest.mark.parametrize("field, flag, value, typed, message", HOSTILE, ids=[f"{h[0]}={h[3]}" for h in HOSTILE])
def test_a_hostile_value_gets_the_same_refusal_from_the_spec_the_environment_and_every_command(field, flag, value, typed, message, capsys):
    assert message in _refusal(lambda: FlightSpec(**{field: value}))
    assert message in _refusal(lambda: qe.load("2", **{field: value}))
    assert message in _refusal(lambda: quadctl.fly("pid", "1", **{field: value}))
    for command in COMMANDS:
        if command == "montecarlo" and field in ("seed", "inertia_variation", "mass_variation", "duration", "disturbance_scale"):
            continue  # the sweep draws these: its own options (quadctl montecarlo --help)
        argv = [command, flag, typed] + (["--runs", "1", "--scheduler", "serial"] if command == "montecarlo" else [])
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], (argv, err)


def test_the_gymnasium_reset_refuses_a_seed_out_of_range():
    import gymnasium

    env = gymnasium.make("quadctl/Track-v0", scenario="2", duration=3.0)
    assert "seed must be an integer in [0, 2**63 - 1], got 18446744073709551616" in _refusal(lambda: env.reset(seed=2**64))
    env.reset(seed=2**63 - 1)  # the bound itself flies


def test_the_view_command_refuses_before_it_looks_for_a_display(monkeypatch, capsys):
    """No display and a bad value: the value's line (the display is looked at only for a valid flight)."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--physics-dt", "1e-9"]) == 2
    assert capsys.readouterr().err.strip() == "quadctl: error: physics_dt must be in [1e-06, 0.1] s, got 1e-09"


def test_fly_of_a_spec_equals_the_keyword_form_exactly():
    kwargs = dict(plant="analytic", seed=4, duration=4.0, start="reference", disturbance_scale=0.5, start_offset=(0.01, 0, 0, 0, 0, 0.02))
    by_name = quadctl.fly("tsmc", "2", **kwargs)
    by_spec = quadctl.fly(FlightSpec(controller="tsmc", scenario="2", **kwargs))
    for name in ("time", "states", "commands", "applied", "signals", "references", "disturbances"):
        np.testing.assert_array_equal(getattr(by_spec, name), getattr(by_name, name), err_msg=name)
    assert by_spec.metrics().to_dict() == by_name.metrics().to_dict()


def test_a_saved_flight_flies_again_from_its_spec(tmp_path):
    spec = FlightSpec(controller="pid", scenario="1", plant="analytic", seed=3, duration=3.0, set_gains={"kp_position": [2.0, 2.0, 2.0]},
                      stages=(quadctl.stages.make_stage("sensor-noise", {"position": 0.01}),), limits=DivergenceLimits(max_tilt=1.2))  # fmt: skip
    first = quadctl.fly(spec)
    first.save(tmp_path / "f.npz")
    loaded = quadctl.FlightResult.load(tmp_path / "f.npz")
    again = quadctl.fly(FlightSpec.from_dict(loaded.info["spec"]))
    np.testing.assert_array_equal(again.states, first.states)
    np.testing.assert_array_equal(again.measured, first.measured)


def test_a_spec_round_trips_through_a_dict_and_toml(tmp_path):
    spec = FlightSpec(controller="ndob-afntsm", scenario="2", vehicle="paper", start="reference", seed=11, physics_dt=0.0009, control_dt=0.0045,
                      duration=5.0, mass_variation=0.1, set_gains={"observer_bandwidth": 7.5}, record_every=3, record_signals=("sigma_x",),
                      stages=(quadctl.stages.make_stage("torque-limit", {"channel": "u4", "limit": 0.05, "start": 1.0}),))  # fmt: skip
    assert FlightSpec.from_dict(spec.to_dict()) == spec
    path = tmp_path / "flight.toml"
    path.write_text(spec.to_toml())
    assert FlightSpec.from_toml(path) == spec


def test_a_spec_with_stages_left_at_a_default_of_none_round_trips_through_toml(tmp_path):
    stages = tuple(quadctl.stages.make_stage(name, {}) for name in ("imu", "mocap", "ekf"))
    spec = FlightSpec(scenario="2", duration=3.0, stages=stages)
    assert any(getattr(s, f.name) is None for s in stages for f in dataclasses.fields(s))  # what TOML cannot hold
    path = tmp_path / "flight.toml"
    path.write_text(spec.to_toml())
    assert FlightSpec.from_toml(path) == spec


def test_a_flight_file_error_names_its_file_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('controller = "pid"\nseed = [1, \n')
    assert str(path) in _refusal(lambda: FlightSpec.from_toml(path))
    path.write_text('controller = "pid"\nwind = 3\n')
    assert "unknown field(s) wind" in _refusal(lambda: FlightSpec.from_toml(path))


def test_the_fly_command_flies_a_flight_file_with_options_changing_its_fields(tmp_path, capsys):
    import json

    path = tmp_path / "flight.toml"
    path.write_text(FlightSpec(controller="pid", scenario="2", plant="analytic", duration=3.0, seed=2).to_toml())
    assert main(["fly", "--flight", str(path), "--seed", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["controller"], out["plant"], out["seed"]) == ("pid", "analytic", 5)
    expected = quadctl.fly("pid", "2", plant="analytic", duration=3.0, seed=5).metrics().to_dict()
    assert out["metrics"]["esi"] == expected["esi"]


def test_the_environment_takes_a_spec_and_refuses_what_a_policy_replaces():
    spec = FlightSpec(scenario="2", seed=3, duration=3.0)
    env = qe.load(spec)
    assert env.spec == spec and env.options["seed"] == 3
    assert env.reset().observation["time"][0] == 0.0
    assert "set_gains do not apply" in _refusal(lambda: qe.load(spec.replace(set_gains={"observer_bandwidth": 3.0})))
    assert "unknown plant 'rotors'; valid: mujoco, mujoco-generalized, analytic" in _refusal(lambda: qe.load(spec.replace(plant="rotors")))


def test_explain_names_each_part_and_why_it_runs_where_it_does():
    from quadctl.runner import Flight

    compiled = Flight(FlightSpec(controller="pid", scenario="1", duration=3.0)).explain()
    assert compiled.whole_flight and [row[:3] for row in compiled.parts] == [("plant", "MujocoPlant", True), ("controller", "pid", True)]
    assert "def flight_loop(" in compiled.source and "def control_step(" in compiled.source
    python = Flight(FlightSpec(controller="pid", scenario="1", duration=3.0, python_loop=True)).explain()
    assert not python.compiled and not python.whole_flight


def test_the_explain_command_writes_a_gains_file_that_flies_the_same_gains(tmp_path, capsys):
    gains = tmp_path / "my-pid.toml"
    assert main(["explain", "--controller", "pid", "--duration", "3", "--no-source", "--write-gains", str(gains)]) == 0
    capsys.readouterr()
    from quadctl.controllers import make_gains
    from quadctl.gains import load_gains_file

    assert make_gains("pid", **load_gains_file(gains, "pid", make_gains("pid"))) == make_gains("pid")


def test_a_spec_is_frozen_and_replace_checks_again():
    spec = FlightSpec()
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.seed = 3  # type: ignore[misc]
    assert "seed must be an integer" in _refusal(lambda: spec.replace(seed=-2))
    assert spec.replace(seed=2).seed == 2


def test_env_and_view_refuse_what_fly_refuses():
    import quadctl.env as env

    for kwargs, parameter in ((dict(physics_dt=1e-12), "physics_dt"), (dict(seed=-1), "seed"), (dict(seed=2**70), "seed"),
                              (dict(physics_dt=10.0), "physics_dt"), (dict(inertia_variation="0.3"), "inertia_variation"),
                              (dict(start_offset="abcdef"), "start_offset")):  # fmt: skip
        with pytest.raises(ConfigError, match=parameter):
            env.load(**kwargs)


def test_view_bounds_come_before_the_display(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":99")  # a display said to be there: the bound is still the first line
    for argv, fragment in (
        (["view", "--physics-dt", "1e-9"], "physics_dt must be in [1e-06, 0.1] s, got 1e-09"),
        (["view", "--seed", "-5"], "seed must be an integer"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("quadctl: error: ") and fragment in err[0], err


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
