"""Plugins are isolated (quadctl.registry): an installed entry point that fails — at import, by
sys.exit, in its factory, or naming something of the wrong kind — is reported in one line and left
out; it never ends `quadctl list`, and never keeps the built-ins from flying in compare or
``montecarlo --controllers all`` (asked for by name, it is an error). Vehicles name model files
inside the models folder."""

from __future__ import annotations

import dataclasses
import logging
from importlib import metadata

import pytest

from quadctl.cli import main
from quadctl.controllers import BUILTIN_CONTROLLERS, CONTROLLERS
from quadctl.errors import ConfigError
from quadctl.plant import PLANTS, make_plant
from quadctl.scenarios import SCENARIOS


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    """install(registry, name, module source, attribute): an entry point of a package on sys.path."""
    monkeypatch.syspath_prepend(str(tmp_path))

    def install(registry, name: str, source: str, attribute: str) -> None:
        module = f"quadctl_plugin_{name.replace('-', '_')}"
        (tmp_path / f"{module}.py").write_text(source)
        pending = dict(registry._entry_points())
        pending[name] = metadata.EntryPoint(name, f"{module}:{attribute}", registry.group)
        monkeypatch.setattr(registry, "_pending", pending)
        monkeypatch.setattr(registry, "problems", {})
        monkeypatch.setattr(registry, "_warned", set())

    return install


def test_list_survives_a_scenario_factory_that_raises(plugins, capsys):
    plugins(SCENARIOS, "boom", "def make():\n    raise RuntimeError('no such data file')\n", "make")
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "scenario boom" in out and "RuntimeError: no such data file" in out
    assert "ndob-afntsm" in out  # the rest is listed


def test_list_survives_a_plugin_calling_sys_exit_at_import(plugins, capsys):
    plugins(CONTROLLERS, "quitter", "import sys\nsys.exit(3)\n", "Nothing")
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "controller quitter" in out and "sys.exit(3)" in out and "fgtsmc" in out


def test_a_broken_controller_plugin_is_left_out_of_compare_and_montecarlo_all_with_one_warning(plugins, caplog):
    from quadctl.commands.options import controller_list
    from quadctl.reproduce import controllers_in_paper_order

    plugins(CONTROLLERS, "broken", "raise ImportError('needs torch')\n", "Broken")
    with caplog.at_level(logging.WARNING, logger="quadctl"):
        assert set(BUILTIN_CONTROLLERS) <= set(controllers_in_paper_order()) and "broken" not in controllers_in_paper_order()
        assert "broken" not in controller_list("all") and set(BUILTIN_CONTROLLERS) <= set(controller_list("all"))
    warnings = [r.getMessage() for r in caplog.records if "broken" in r.getMessage()]
    assert len(warnings) == 1 and "failed to load and is left out: ImportError: needs torch" in warnings[0]


def test_a_broken_controller_plugin_asked_for_by_name_is_one_line(plugins, capsys):
    plugins(CONTROLLERS, "broken", "raise ImportError('needs torch')\n", "Broken")
    assert main(["fly", "--controller", "broken", "--duration", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller 'broken'" in err[0] and "needs torch" in err[0]


def test_plant_entry_point_that_is_not_callable_is_refused(plugins):
    plugins(PLANTS, "number", "factory = 42\n", "factory")
    with pytest.raises(ConfigError, match="must name a callable factory"):
        make_plant("number")
    assert "number" in PLANTS.problems


def test_vehicle_model_path_outside_its_package_is_refused():
    from quadctl.vehicles import get_vehicle, register_vehicle

    paper = get_vehicle("paper")
    for name in ("../../etc/passwd", "/etc/passwd", "sub/quadrotor.xml", "..", ""):
        with pytest.raises(ConfigError, match="must be a file name in quadctl's models folder"):
            register_vehicle(dataclasses.replace(paper, name="escape", models={"body": name}))


def test_vehicle_model_file_missing_is_one_line(capsys):
    from quadctl.vehicles import VEHICLES, get_vehicle, register_vehicle

    paper = get_vehicle("paper")
    register_vehicle(dataclasses.replace(paper, name="ghost", models={"body": "no_such_model.xml"}))
    try:
        assert main(["fly", "--vehicle", "ghost", "--duration", "3"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no_such_model.xml" in err[0] and "does not exist" in err[0]
    finally:
        VEHICLES.unregister("ghost")
