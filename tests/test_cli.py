"""The CLI: one line and exit 2 for user errors; the documented JSON keys; list shows the registries."""

from __future__ import annotations

import json

import pytest

from quadctl.cli import main
from quadctl.controllers import controller_names
from quadctl.errors import UnknownNameError
from quadctl.metrics import ESI_STATES, INPUTS


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["fly", "--controller", "bogus"], "unknown controller 'bogus'; valid:"),
        (["fly", "--scenario", "9"], "unknown scenario '9'; valid: 1, 2"),
        (["fly", "--plant", "gazebo"], "unknown plant 'gazebo'; valid: mujoco"),
        (["fly", "--start", "moon"], "unknown start 'moon'; valid: origin, reference"),
        (["fly", "--inertia-variation", "1.5"], "inertia_variation must be in [0, 1), got 1.5"),
        (["fly", "--physics-dt", "-1"], "physics_dt must be in [1e-06, 0.1] s, got -1.0"),
        (["fly", "--control-dt", "0.01"], "control_dt must be a whole multiple of physics_dt = 0.009 s, got 0.01"),
        (["fly", "--fault", "meteor"], "unknown fault case 'meteor'; valid:"),
        (["fly", "--size", "big"], "--size must be WIDTHxHEIGHT, got 'big'"),
        (["fly", "--seed", "x"], "invalid int value: 'x'"),
        (["fly", "--bogus"], "unrecognized arguments: --bogus"),
        (["bench", "--repeats", "0"], "--repeats must be in [1, 100], got 0"),
    ],
)
def test_user_errors_print_one_line_and_exit_2(args, fragment, capsys):
    with pytest.raises(SystemExit) if args[-1] in ("--bogus", "x") else _no_raise():
        code = main(args)
        assert code == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err


class _no_raise:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:  # what `python -m quadctl` exits with
        main(["fly", "--bogus"])
    assert info.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_debug_shows_traceback(capsys):
    """Without --debug a user error is one line; with it the error itself propagates, so the interpreter
    prints its traceback."""
    assert main(["fly", "--controller", "bogus"]) == 2
    assert "Traceback" not in capsys.readouterr().err
    with pytest.raises(UnknownNameError, match="bogus"):
        main(["--debug", "fly", "--controller", "bogus"])


def test_fly_json_has_the_documented_keys(capfd):
    """stdout at its file descriptor (where C libraries write too) holds the JSON and nothing else."""
    assert main(["fly", "--controller", "ndob-afntsm", "--scenario", "1", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert {"controller", "scenario", "plant", "status", "metrics", "wall_s"} <= set(out)
    assert (out["controller"], out["scenario"], out["plant"], out["status"]) == ("ndob-afntsm", "1", "mujoco", "ok")
    assert list(out["metrics"]["esi"]) == list(ESI_STATES)
    assert list(out["metrics"]["iau"]) == list(INPUTS) and list(out["metrics"]["iadu"]) == list(INPUTS)
    assert all(v >= 0 for v in out["metrics"]["esi"].values())
    assert 0 < out["wall_s"] < 60


def test_compare_json_keys_every_controller(capsys):
    assert main(["compare", "--scenario", "1", "--json", "--processes", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == set(controller_names())
    for entry in out.values():
        assert set(entry["metrics"]["esi"]) == set(ESI_STATES)


def test_list_names_every_registry(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in controller_names():
        assert name in out
    assert "mujoco" in out and "analytic" in out and "rotor2-loss" in out


def test_fly_lists_what_it_wrote_and_writes_vector_figures(tmp_path, capsys):
    from quadctl.cli import main

    code = main(["fly", "--scenario", "1", "--plant", "analytic", "--duration", "4", "--plot", str(tmp_path / "figs"),
                 "--figure-format", "pdf", "--save", str(tmp_path / "f.npz")])  # fmt: skip
    assert code == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("quadctl: wrote ")]
    assert err[0] == f"quadctl: wrote {tmp_path / 'f.npz'} ({(tmp_path / 'f.npz').stat().st_size / 2**10:.1f} kB)"
    pdfs = sorted((tmp_path / "figs").glob("*.pdf"))
    assert len(err) == 1 + len(pdfs) and pdfs and all(p.read_bytes()[:4] == b"%PDF" for p in pdfs)
    assert not list((tmp_path / "figs").glob(".*.tmp"))  # written atomically: no temporary left
    assert main(["fly", "--scenario", "1", "--dpi", "5", "--plot", str(tmp_path / "x")]) == 2


def test_notices_go_to_the_stderr_of_the_moment_not_the_first_one(capsys):
    """The CLI's notice handler follows sys.stderr (a closed earlier stream gave 'Logging error')."""
    import io
    import logging
    import sys

    from quadctl.cli import _notices_to_stderr

    _notices_to_stderr()
    first = io.StringIO()
    old, sys.stderr = sys.stderr, first
    try:
        logging.getLogger("quadctl").info("one")
        first.close()  # as pytest closes a test's captured stream
        second = io.StringIO()
        sys.stderr = second
        logging.getLogger("quadctl").info("two")
        assert second.getvalue() == "quadctl: two\n"
    finally:
        sys.stderr = old


def test_view_takes_the_vehicle_and_passes_it_to_the_viewer(monkeypatch, capsys):
    import quadctl.env.viewer as viewer

    seen = {}
    monkeypatch.setattr(viewer, "check_display", lambda: None)
    monkeypatch.setattr(viewer, "view", lambda spec, **kw: seen.update(kw, spec=spec))
    assert main(["view", "--vehicle", "crazyflie", "--controller", "pid", "--scenario", "crazyflie-2"]) == 0
    spec = seen["spec"]
    assert spec.vehicle == "crazyflie" and (spec.controller, spec.scenario) == ("pid", "crazyflie-2")
    assert main(["view", "--vehicle", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert "unknown vehicle 'nosuch'" in err and len(err.strip().splitlines()) == 1


def test_reproduce_takes_the_vehicle_and_refuses_the_paper_vehicles_studies_for_another(monkeypatch, tmp_path, capsys):
    import quadctl.reproduce as reproduce

    seen = {}

    def fake(out, **kw):
        seen.update(kw)
        raise SystemExit(0)

    monkeypatch.setattr(reproduce, "write_reproduction", fake)
    with pytest.raises(SystemExit):
        main(["reproduce", "--vehicle", "crazyflie", "--no-video", "--out", str(tmp_path)])
    assert seen["vehicle"] == "crazyflie"
    seen.clear()
    with pytest.raises(SystemExit):
        main(["reproduce", "--no-video", "--out", str(tmp_path)])
    assert "vehicle" not in seen  # the paper vehicle's reproduction is called as before
    for extra, flag in ((["--rate-study"], "--rate-study"), (["--decomposition"], "--decomposition"), ([], None)):
        if flag is None:
            assert main(["reproduce", "--vehicle", "nosuch", "--no-video", "--out", str(tmp_path)]) == 2
            assert "unknown vehicle 'nosuch'" in capsys.readouterr().err
            continue
        assert main(["reproduce", "--vehicle", "crazyflie", "--no-video", *extra, "--out", str(tmp_path)]) == 2
        err = capsys.readouterr().err
        assert f"{flag} must be flown with --vehicle paper" in err and len(err.strip().splitlines()) == 1


def test_a_crazyflie_reproduction_flies_its_own_scenarios_with_no_paper_numbers():
    from quadctl.reproduce import controllers_in_paper_order, run_reproduction

    rep = run_reproduction(
        vehicle="crazyflie", scenarios=("crazyflie-1",), timings=("zoh",), starts=("origin",), processes=1, members=2, plants=("mujoco",), duration=6.0
    )
    assert {k[0] for k in rep.results} == {"crazyflie-1"} and not rep.variant  # no paper-matched variant: no paper numbers to match
    assert all(r.info["nominal"]["name"] == "crazyflie" and r.info["nominal"]["mass"] < 0.1 for r in rep.results.values())
    assert "Vehicle `crazyflie`" in rep.markdown and "## Scenario crazyflie-1" in rep.markdown
    table2 = rep.markdown.split("Table 2: ESI")[1].split("Ranking")[0]
    rows = [line for line in table2.splitlines() if line.startswith("| ") and not line.startswith("| row ")]
    flown = len(controllers_in_paper_order())  # the five, and any registered (test_registry flies it with one more)
    assert len(rows) >= flown and "(p " not in table2 and "None" not in table2  # ours beside no paper value, for each row


def test_a_vehicle_without_a_scenario_flies_its_own_scaled_scenario(capsys):
    """fly and compare default to the vehicle's scenario 1 (view to its 2): the Crazyflie's scaled flight,
    not the 1.5 kg frame's, which it could not fly."""
    from quadctl.cli import build_parser
    from quadctl.commands.options import spec_from_args

    for argv, expected in ((["fly"], "1"), (["fly", "--vehicle", "crazyflie"], "crazyflie-1"), (["compare", "--vehicle", "crazyflie"], "crazyflie-1"),
                           (["view", "--vehicle", "crazyflie"], "crazyflie-2"), (["fly", "--vehicle", "crazyflie", "--scenario", "2"], "2")):  # fmt: skip
        args = build_parser().parse_args(argv)
        assert spec_from_args(args, argv[0]).scenario == expected, argv
    assert main(["fly", "--vehicle", "crazyflie", "--duration", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"] == "crazyflie-1"
    assert main(["fly", "--vehicle", "no-such-frame"]) == 2
    assert "no-such-frame" in capsys.readouterr().err
