"""Ensembles (quadctl.studies.ensemble): starts 1 nm apart, medians and ranges; the plants agree in
distribution at the paper's 0.009 s step and flight for flight at 0.0009 s."""

from __future__ import annotations

import numpy as np
import pytest

from quadctl.montecarlo.table import metric_columns
from quadctl.runner import fly
from quadctl.studies.ensemble import MEMBER_SPACING, fly_ensemble, fly_ensembles, member_offset, overlap

PLANTS = ("mujoco", "newton-euler", "analytic")


def test_member_zero_is_the_flight_itself_and_serial_equals_parallel():
    job = dict(controller="ndob-afntsm", scenario="2", duration=6.0)
    serial = fly_ensemble(members=4, processes=1, keep_first=True, **job)
    parallel = fly_ensemble(members=4, processes=2, **job)
    assert serial.members == parallel.members  # every metric of every member, bit for bit
    assert serial.members[0].metrics == metric_columns(fly(**job))
    assert serial.first.info["start_offset"] == [0.0] * 6
    assert [m.offset for m in serial.members] == [k * MEMBER_SPACING for k in range(4)]
    assert member_offset(3) == (3 * MEMBER_SPACING, 0.0, 0.0, 0.0, 0.0, 0.0) and MEMBER_SPACING == 1e-9
    assert serial.label.controller == "ndob-afntsm" and serial.label.eq15 == "continuous"
    lo, hi = serial.range("esi_x")
    assert lo <= serial.median("esi_x") <= hi


def test_zoh_loop_is_chaotic_and_the_plants_agree_in_distribution():
    """Scenario 2, NDOB-AFNTSM, 0.009 s, 16 starts 1 nm apart on each plant. A nanometre of start moves
    ESI x by percents (the loop is chaotic: the range is wider than 1 % of the median), and each plant's
    median of ESI x and y lies inside every other plant's range (measured: x 0.0310 / 0.0308 / 0.0301
    in ranges 0.026-0.035, y 0.0413 / 0.0407 / 0.0405 in 0.036-0.046)."""
    ens = dict(zip(PLANTS, fly_ensembles([dict(controller="ndob-afntsm", scenario="2", plant=p) for p in PLANTS], 16, processes=2)))
    for p, e in ens.items():
        lo, hi = e.range("esi_x")
        print(f"[zoh {p}] ESI x median {e.median('esi_x'):.4f} [{lo:.4f}, {hi:.4f}]; y {e.median('esi_y'):.4f} {e.range('esi_y')}")
        assert e.diverged == 0
        assert e.spread("esi_x") > 0.01
    assert overlap(ens.values(), "esi_x") and overlap(ens.values(), "esi_y")


def test_fast_timing_plants_agree_flight_for_flight():
    """At 0.0009 s the loop is not chaotic: MuJoCo and Newton-Euler give the same ESI member for member
    within 1e-3 (relative), and a nanometre of start moves ESI x by less than 1e-4 of itself."""
    jobs = [dict(controller="ndob-afntsm", scenario="2", plant=p, physics_dt=0.0009, duration=25.0) for p in PLANTS[:2]]
    mujoco, newton = fly_ensembles(jobs, 3, processes=2)
    for a, b in zip(mujoco.members, newton.members):
        for s in "xyz":
            assert a.metrics[f"esi_{s}"] == pytest.approx(b.metrics[f"esi_{s}"], rel=1e-3)
    for e in (mujoco, newton):
        assert e.spread("esi_x") < 1e-4
    assert np.isfinite(mujoco.median("iadu_u4"))


def test_compare_flies_chosen_controllers_as_ensembles(capsys):
    import json

    from quadctl.cli import main

    assert main(["compare", "--controllers", "ndob-afntsm", "--ensemble", "3", "--duration", "3", "--plant", "analytic", "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["ndob-afntsm"]
    ens = out["ndob-afntsm"]
    assert ens["members"] == 3 and len(ens["metrics"]["esi_x"]["values"]) == 3 and ens["law"]["eq15"] == "continuous"
    assert ens["metrics"]["esi_x"]["min"] <= ens["metrics"]["esi_x"]["median"] <= ens["metrics"]["esi_x"]["max"]
    assert main(["compare", "--ensemble", "0", "--duration", "3"]) == 2
    assert "--ensemble must be an integer in [1, 1000]" in capsys.readouterr().err
    assert main(["compare", "--controllers", "pid,nosuch", "--duration", "3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown controller 'nosuch'; valid:" in err
    with pytest.raises(SystemExit) as exited:  # fly flies one flight: argparse refuses the option
        main(["fly", "--ensemble", "2", "--duration", "3"])
    assert exited.value.code == 2 and "unrecognized arguments: --ensemble 2" in capsys.readouterr().err
    assert main(["compare", "--ensemble", "2", "--duration", "3", "--plant", "analytic", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "median over 2 starts" in text and "TSMC: tsmc, shipped law, Man & Yu 1994" in text
    assert max(len(line) for line in text.splitlines()) <= 120
