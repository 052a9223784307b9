"""Monte Carlo sweeps: validated perturbations, per-sample streams, serial = Dask, replay by id,
failures recorded without stopping the sweep, resume after an interruption, statistics and plots.

Small sweeps of scenario 1 (40 s, ~0.3 s a flight); one test starts a 2-worker LocalCluster. The
command line (``quadctl montecarlo``, ``quadctl montecarlo --sample``) is tested in-process through main().
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import quadctl.montecarlo as mc
from quadctl.bounds import WORKERS_PER_CORE, usable_cores
from quadctl.cli import main
from quadctl.errors import ConfigError
from quadctl.montecarlo import (
    COLUMNS,
    METRIC_COLUMNS,
    NONDETERMINISTIC_COLUMNS,
    Perturbations,
    draw_sample,
    fly_sample,
    metric_columns,
    run_montecarlo,
    summarize,
)
from quadctl.runner import SensorNoise

SEED = 3
RUNS = 6
WORKER_LIMIT = WORKERS_PER_CORE * usable_cores()  # the one worker bound of every command
CONTROLLERS = ["ndob-afntsm", "tsmc"]  # the divergence pattern below was checked for these two
# disturbances scaled by U(0, 12): on seed 3 some samples fly through, some diverge (> 50 m)
MIXED = Perturbations(
    inertia_variation=0.3,
    disturbance_scale=(0.0, 12.0),
    disturbance_time_shift=(0.0, 2.0 * math.pi),
    start_offset=0.2,
    attitude_offset=0.05,
    sensor_noise=SensorNoise(position=1e-3, attitude=1e-3, velocity=1e-3, rate=1e-3),
)
DETERMINISTIC = [c for c in COLUMNS if c not in NONDETERMINISTIC_COLUMNS]


@pytest.fixture(autouse=True)
def notices_to_the_current_stderr(monkeypatch):
    """quadctl.cli's notice handler keeps the stderr of the first main() of the process; under
    pytest's capture that stream is closed by a later test: point it at this test's stderr."""
    import logging

    for handler in logging.getLogger("quadctl").handlers:
        if getattr(handler, "quadctl_cli", False):
            monkeypatch.setattr(handler, "stream", sys.stderr)


@pytest.fixture(scope="module")
def serial_table() -> pd.DataFrame:
    return run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="serial", progress=False)


def same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Bitwise-equal tables (NaN = NaN), the wall time aside."""
    pd.testing.assert_frame_equal(a[DETERMINISTIC], b[DETERMINISTIC], check_exact=True)


# --- perturbations ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, parameter, value",
    [
        ({"inertia_variation": 1.0}, "inertia_variation", "1.0"),
        ({"inertia_variation": -0.1}, "inertia_variation", "-0.1"),
        ({"mass_variation": 1.5}, "mass_variation", "1.5"),
        ({"disturbance_scale": (2.0, 1.0)}, "disturbance_scale", "(2.0, 1.0)"),
        ({"disturbance_scale": (-1.0, 1.0)}, "disturbance_scale", "(-1.0, 1.0)"),
        ({"disturbance_scale": (0.0, math.inf)}, "disturbance_scale", "inf"),
        ({"disturbance_time_shift": (7.0, 1.0)}, "disturbance_time_shift", "(7.0, 1.0)"),
        ({"start_offset": -0.5}, "start_offset", "-0.5"),
        ({"attitude_offset": 2.0}, "attitude_offset", "2.0"),
        ({"sensor_noise": (-1.0, 0.0, 0.0, 0.0)}, "sensor_noise.position", "-1.0"),
        ({"sensor_noise": (0.1, 0.2)}, "sensor_noise", "(0.1, 0.2)"),
        ({"sensor_noise": {"pos": 0.1}}, "sensor_noise", "pos"),
    ],
)
def test_bad_ranges_are_rejected_with_parameter_and_value(kwargs, parameter, value):
    with pytest.raises(ConfigError) as info:
        Perturbations(**kwargs)
    message = str(info.value)
    assert parameter in message and value in message, message


def test_ranges_and_noise_are_normalised():
    p = Perturbations(disturbance_scale=2, disturbance_time_shift=[0, 1], sensor_noise={"rate": 0.01})
    assert p.disturbance_scale == (2.0, 2.0) and p.disturbance_time_shift == (0.0, 1.0)
    assert p.sensor_noise == SensorNoise(rate=0.01)
    assert Perturbations.from_dict(p.to_dict()) == p
    with pytest.raises(ConfigError, match="sample_id"):
        draw_sample(p, 0, -1)


def test_each_sample_draws_from_its_own_stream():
    a = draw_sample(MIXED, SEED, 4)
    assert draw_sample(MIXED, SEED, 4) == a  # replays alone
    assert draw_sample(MIXED, SEED, 5)["flight_seed"] != a["flight_seed"]
    assert draw_sample(MIXED, SEED + 1, 4)["flight_seed"] != a["flight_seed"]
    lo, hi = MIXED.disturbance_scale
    assert lo <= a["disturbance_scale"] <= hi and abs(a["start_dx"]) <= 0.2 and abs(a["start_dpsi"]) <= 0.05
    for axis, nominal in zip(("J_xx", "J_yy", "J_zz"), (0.0211, 0.0212, 0.0366)):
        assert 0.7 * nominal - 1e-12 <= a[axis] <= 1.3 * nominal + 1e-12
    # every draw is always made, in a fixed order: a narrower scale range leaves the rest alone
    b = draw_sample(Perturbations(**{**MIXED.to_dict(), "disturbance_scale": (1.0, 1.0)}), SEED, 4)
    assert b["disturbance_scale"] == 1.0
    assert {k: v for k, v in b.items() if k != "disturbance_scale"} == {k: v for k, v in a.items() if k != "disturbance_scale"}


# --- the sweep ----------------------------------------------------------------------------------------
def test_table_has_one_row_per_flight_and_failures_do_not_stop_it(serial_table):
    df = serial_table
    assert list(df.columns) == list(COLUMNS)
    assert len(df) == RUNS * len(CONTROLLERS)
    assert list(zip(df.controller, df.sample_id)) == sorted((c, i) for c in CONTROLLERS for i in range(RUNS))
    statuses = set(df.status)
    assert {"ok", "diverged"} <= statuses, df[["controller", "sample_id", "disturbance_scale", "status"]]
    div = df[df.status == "diverged"]
    assert div.failure_time.gt(0).all() and (div.failure_quantity != "").all() and (div.message != "").all()
    assert div[list(METRIC_COLUMNS)].isna().all().all()  # metrics only for complete flights
    ok = df[df.status == "ok"]
    assert np.isfinite(ok[[f"esi_{s}" for s in ("x", "y", "z", "phi", "theta", "psi")]].to_numpy()).all()
    assert ok.failure_time.isna().all() and (ok.message == "").all()


def test_an_absurd_disturbance_diverges_with_time_and_quantity_and_the_rest_fly_on(serial_table):
    # in MIXED the disturbance scale is drawn from U(0, 12): the samples drawing large scales diverge
    for controller, g in serial_table.groupby("controller"):
        div, ok = g[g.status == "diverged"], g[g.status == "ok"]
        assert len(div) and len(ok), g[["sample_id", "disturbance_scale", "status"]]
        assert div.sample_id.min() < ok.sample_id.max()  # flights after a divergence were flown
        assert div.disturbance_scale.min() > ok.disturbance_scale.min()
        assert div.failure_time.between(0.0, 40.0, inclusive="neither").all()
        assert set(div.failure_quantity) <= {"position", "attitude", "state"}
    # an absurd scale on every sample: each is recorded as diverged early, none stops the sweep
    absurd = Perturbations(inertia_variation=0.3, disturbance_scale=(1e4, 1e5))
    df = run_montecarlo(CONTROLLERS, "1", 3, SEED, absurd, scheduler="serial", progress=False)
    assert (df.status == "diverged").all() and len(df) == 3 * len(CONTROLLERS)
    assert df.failure_time.lt(5.0).all() and (df.message.str.startswith("t = ")).all()


def test_an_exception_is_recorded_as_error_and_the_sweep_goes_on(monkeypatch):
    real_fly = mc.table.fly

    def fly(controller, scenario, **kwargs):
        if kwargs["seed"] == draw_sample(MIXED, SEED, 1)["flight_seed"]:
            raise RuntimeError("boom")
        return real_fly(controller, scenario, **kwargs)

    monkeypatch.setattr(mc.table, "fly", fly)
    df = run_montecarlo(CONTROLLERS[0], "1", 3, SEED, MIXED, scheduler="serial", progress=False)
    assert df.status.tolist()[1] == "error" and df.message[1] == "RuntimeError: boom"
    assert df.status[0] != "error" and df.status[2] != "error"
    assert df.flight_seed[1] == draw_sample(MIXED, SEED, 1)["flight_seed"]  # the draw is still recorded


def test_sample_replays_by_id(serial_table):
    row = serial_table[serial_table.status == "ok"].iloc[0]
    result = fly_sample(row.controller, "1", MIXED, SEED, int(row.sample_id))
    assert result.ok
    assert metric_columns(result) == {m: row[m] for m in METRIC_COLUMNS}  # exact
    # the same sample flown on its own inside a sweep of one
    alone = run_montecarlo(row.controller, "1", 0, SEED, MIXED, scheduler="serial", progress=False, sample_ids=[int(row.sample_id)])
    same(alone, serial_table[(serial_table.controller == row.controller) & (serial_table.sample_id == row.sample_id)].reset_index(drop=True))


def rows_on_disk(out_dir) -> int:
    return sum(len(pd.read_parquet(f)) for f in (out_dir / "parts").glob("*.parquet"))


def count_flights(monkeypatch) -> list:
    """Record (controller, sample id) of every flight flown in this process from now on."""
    real_row, flown = mc.table.flight_row, []

    def counting(controller, scenario, p, seed, sample_id, options):
        flown.append((controller, sample_id))
        return real_row(controller, scenario, p, seed, sample_id, options)

    monkeypatch.setattr(mc.table, "flight_row", counting)
    return flown


def test_serial_and_dask_give_identical_tables(serial_table, tmp_path, monkeypatch):
    # the first half on a 2-worker LocalCluster, then the rest in this process: only the new pairs are flown
    first = run_montecarlo(CONTROLLERS, "1", RUNS // 2, SEED, MIXED, scheduler="local", n_workers=2, out_dir=tmp_path, progress=False)
    same(first, serial_table[serial_table.sample_id < RUNS // 2].reset_index(drop=True))
    flown = count_flights(monkeypatch)
    df = run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="serial", out_dir=tmp_path, progress=False)
    assert sorted(flown) == sorted((c, i) for c in CONTROLLERS for i in range(RUNS // 2, RUNS))
    same(df, serial_table)
    same(pd.read_parquet(tmp_path / "results.parquet"), serial_table)
    assert len(list((tmp_path / "parts").glob("*.parquet"))) == 1 and rows_on_disk(tmp_path) == len(serial_table)  # compacted
    # all on the cluster at once: the same table, bitwise
    same(run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="local", n_workers=2, progress=False), serial_table)


def test_threads_give_the_serial_table_bitwise_and_their_loops_release_the_gil(serial_table, tmp_path):
    # the default scheduler: flights on threads of this process, the compiled loop without the GIL
    df = run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="threads", n_workers=3, out_dir=tmp_path, progress=False)
    same(df, serial_table)
    same(pd.read_parquet(tmp_path / "results.parquet"), serial_table)
    # what lets the threads fly at once: every compiled flight loop of this process was built without the GIL
    from quadctl.flight import step

    loops = [loop for _, loop in step._COMPILED.values() if loop is not None]
    assert loops and all(loop.targetoptions.get("nogil") is True for loop in loops), [loop.targetoptions for loop in loops]


def test_a_sweep_whose_flights_run_a_python_loop_is_not_flown_on_threads():
    from quadctl.executor import Executor
    from quadctl.montecarlo.sweep import _compiled
    from quadctl.montecarlo.table import SweepJob
    from quadctl.scenarios import get_scenario

    job = SweepJob(get_scenario("1"), MIXED, SEED, {"plant": "newton-euler"})  # a plant with no physics kernel
    assert _compiled(["pid"], job) is False
    assert _compiled(["pid"], SweepJob(get_scenario("1"), MIXED, SEED, {"plant": "analytic"})) is True
    executor = Executor("threads", 2)
    executor.require_compiled(lambda: _compiled(["pid"], job), "quadctl montecarlo")
    assert executor.info["scheduler"] == "processes" and "holds the GIL" in executor.info["reason"]


def test_worker_processes_give_the_serial_table_bitwise(serial_table):
    df = run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="processes", n_workers=2, progress=False)
    same(df, serial_table)
    assert df.attrs["executor"]["scheduler"] == "processes" and df.attrs["executor"]["workers"] == 2


def test_resume_after_an_interruption_gives_the_uninterrupted_table(serial_table, tmp_path, monkeypatch):
    real_row = mc.table.flight_row
    flown = []

    def interrupted(controller, scenario, p, seed, sample_id, options):
        if len(flown) == 5:
            raise KeyboardInterrupt  # as Ctrl-C mid-sweep
        flown.append((controller, sample_id))
        return real_row(controller, scenario, p, seed, sample_id, options)

    monkeypatch.setattr(mc.table, "flight_row", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="serial", out_dir=tmp_path, progress=False)
    assert rows_on_disk(tmp_path) == 5  # every finished flight is kept
    assert not (tmp_path / "results.parquet").exists()
    (tmp_path / "parts" / "0123456789ab-000099.parquet").write_bytes(b"not parquet")  # a damaged part of ours: flown again
    (tmp_path / "parts" / ".0123456789ab-000001.parquet.0badcafe.tmp").write_bytes(b"half")  # a write cut short is dropped
    (tmp_path / "parts" / "notes.txt").write_text("mine")  # not the sweep's: left alone

    def counting(controller, scenario, p, seed, sample_id, options):
        flown.append((controller, sample_id))
        return real_row(controller, scenario, p, seed, sample_id, options)

    monkeypatch.setattr(mc.table, "flight_row", counting)
    df = run_montecarlo(CONTROLLERS, "1", RUNS, SEED, MIXED, scheduler="serial", out_dir=tmp_path, progress=False)
    assert len(flown) == len(serial_table)  # each flight flown once over both calls
    same(df, serial_table)
    same(pd.read_parquet(tmp_path / "results.parquet"), serial_table)
    csv = pd.read_csv(tmp_path / "results.csv", keep_default_na=False, na_values=[""])
    np.testing.assert_array_equal(csv.esi_x.to_numpy(), serial_table.esi_x.to_numpy())
    assert (tmp_path / "parts" / "notes.txt").read_text() == "mine" and not list((tmp_path / "parts").glob(".*.tmp"))

    # other settings in the same directory are refused; resume=False starts over
    with pytest.raises(ConfigError, match="seed"):
        run_montecarlo(CONTROLLERS, "1", RUNS, SEED + 1, MIXED, scheduler="serial", out_dir=tmp_path, progress=False)
    flown.clear()
    run_montecarlo(CONTROLLERS[0], "1", 2, SEED + 1, MIXED, scheduler="serial", out_dir=tmp_path, progress=False, resume=False)
    assert len(flown) == 2 and rows_on_disk(tmp_path) == 2
    assert (tmp_path / "parts" / "notes.txt").read_text() == "mine"
    # fly options at fly()'s defaults are the same settings: resumed, nothing flown again
    flown.clear()
    run_montecarlo(CONTROLLERS[0], "1", 2, SEED + 1, MIXED, scheduler="serial", out_dir=tmp_path, progress=False, plant="mujoco", start="origin")
    assert flown == []
    # a retuned controller cannot resume onto flights of its old gains; another controller may join
    import quadctl.montecarlo.fingerprint as fingerprint

    real = fingerprint.controller_record
    monkeypatch.setattr(fingerprint, "controller_record", lambda c, o: "retuned" if c == CONTROLLERS[0] else real(c, o))
    with pytest.raises(ConfigError, match=rf"flights of {CONTROLLERS[0]} flown with other gains"):
        run_montecarlo(CONTROLLERS[0], "1", 2, SEED + 1, MIXED, scheduler="serial", out_dir=tmp_path, progress=False)
    monkeypatch.setattr(fingerprint, "controller_record", real)
    run_montecarlo(CONTROLLERS, "1", 2, SEED + 1, MIXED, scheduler="serial", out_dir=tmp_path, progress=False)
    assert len(flown) == 2 and {f[0] for f in flown} == {CONTROLLERS[1]}


def test_sweep_arguments_are_validated():
    with pytest.raises(ConfigError, match="no-such-controller"):
        run_montecarlo("no-such-controller", "1", 2, 0, scheduler="serial")
    with pytest.raises(ConfigError, match="scheduler"):
        run_montecarlo("ndob-afntsm", "1", 2, 0, scheduler="everywhere")
    with pytest.raises(ConfigError, match="runs"):
        run_montecarlo("ndob-afntsm", "1", 0, 0, scheduler="serial")
    with pytest.raises(ConfigError, match="disturbance_scale"):
        run_montecarlo("ndob-afntsm", "1", 2, 0, scheduler="serial", disturbance_scale=3.0)


# --- statistics, plots, command line ------------------------------------------------------------------
def test_summary_statistics(serial_table):
    s = summarize(serial_table)
    assert len(s) == len(CONTROLLERS) * len(METRIC_COLUMNS)
    for c in CONTROLLERS:
        g = serial_table[serial_table.controller == c]
        ok = g[g.status == "ok"].esi_x
        r = s[(s.controller == c) & (s.metric == "esi_x")].iloc[0]
        assert r.n_flights == RUNS and r.n_ok == len(ok)
        assert r.failure_rate == pytest.approx((g.status != "ok").mean())
        assert r["mean"] == pytest.approx(ok.mean()) and r["median"] == pytest.approx(ok.median())
        if len(ok) >= 2:
            assert r["std"] == pytest.approx(ok.std(ddof=1))
            assert r.ci_low < r["mean"] < r.ci_high
    b = summarize(serial_table, ci="bootstrap", n_boot=500)
    assert b.equals(summarize(serial_table, ci="bootstrap", n_boot=500))  # seeded
    assert re.search(r"\| ESI x +\| m² s +\|", mc.summary_markdown(s))  # titled, with its unit


def test_plots_are_written(serial_table, tmp_path):
    paths = mc.plot_montecarlo(serial_table, tmp_path, metrics=("esi_x", "iau_u1"))
    assert [p.name for p in paths] == ["montecarlo_esi_x.png", "montecarlo_iau_u1.png", "montecarlo_overview.png"]
    assert all(p.stat().st_size > 1000 and p.read_bytes()[:4] == b"\x89PNG" for p in paths)


MIXED_FLAGS = [
    "--inertia-variation",
    "0.3",
    "--disturbance-scale",
    "0:12",
    "--disturbance-shift",
    "0:2pi",
    "--start-offset",
    "0.2",
    "--attitude-offset",
    "0.05",
    "--sensor-noise",
    "0.001,0.001,0.001,0.001",
]  # fmt: skip  (= MIXED)


def test_option_parsing():
    assert mc.parse_range("0:2pi") == (0.0, 2.0 * math.pi) and mc.parse_range("1.5") == (1.5, 1.5)
    assert mc.parse_sensor_noise("0.01,0,0,0.002") == SensorNoise(0.01, 0.0, 0.0, 0.002)
    assert mc.parse_sensor_noise("rate=0.002") == SensorNoise(rate=0.002)
    from quadctl.commands.montecarlo import add_arguments

    args = add_arguments(__import__("argparse").ArgumentParser()).parse_args(MIXED_FLAGS)
    assert mc.perturbations_from_args(args) == MIXED


def test_quadctl_montecarlo_writes_tables_and_prints_the_summary(tmp_path, capsys):
    args = ["montecarlo", "--controllers", "ndob-afntsm", "--scenario", "1", "--runs", "2", "--seed", "5", "--disturbance-scale", "0.5:1.5",
            "--disturbance-shift", "0:2pi", "--start-offset", "0.1", "--scheduler", "serial", "--out", str(tmp_path), "--no-progress", "--no-plots"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert re.search(r"^ndob-afntsm +2 / 2 +0\.0 ", out, re.M) and "[m² s]" in out and "2 flights in" in out
    df = pd.read_parquet(tmp_path / "results.parquet")
    assert len(df) == 2 and df.disturbance_scale.between(0.5, 1.5).all() and (df.seed == 5).all()
    assert (tmp_path / "summary.md").is_file() and (tmp_path / "summary.csv").is_file() and (tmp_path / "results.csv").is_file()
    label = "ndob-afntsm: ndob-afntsm, paper law, eq. (15) continuous"  # which law flew, printed and in summary.md
    assert f"laws flown:\n  {label}" in out and label in (tmp_path / "summary.md").read_text()


def test_montecarlo_sample_prints_the_row_of_the_sweep(serial_table, capsys):
    for status in ("ok", "diverged"):
        row = serial_table[serial_table.status == status].iloc[-1]
        code = main(
            ["montecarlo", "--controllers", row.controller, "--scenario", "1", "--sample", str(row.sample_id), "--seed", str(SEED), *MIXED_FLAGS, "--json"]
        )
        assert code == (0 if status == "ok" else 1)
        got = json.loads(capsys.readouterr().out)
        assert got["status"] == status and got["sample"]["flight_seed"] == row.flight_seed
        assert {k: got["sample"][k] for k in mc.PERTURBATION_COLUMNS} == {k: row[k] for k in mc.PERTURBATION_COLUMNS}
        if status == "ok":
            m = got["metrics"]
            flat = {**{f"esi_{k}": v for k, v in m["esi"].items()}, **{f"iau_{k}": v for k, v in m["iau"].items()},
                    **{f"iadu_{k}": v for k, v in m["iadu"].items()}, "max_position_error": m["max_position_error"],
                    "saturated_fraction": m["saturated_fraction"]}  # fmt: skip
            assert flat == {k: row[k] for k in METRIC_COLUMNS}  # exact: JSON floats round-trip
        else:
            assert got["failure"]["time"] == row.failure_time and got["failure"]["quantity"] == row.failure_quantity
    # the table form names the sample
    main(["montecarlo", "--scenario", "1", "--sample", "0", "--seed", str(SEED)])
    assert f"sample 0 of seed {SEED}: flight_seed" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["montecarlo", "--runs", "0"], "runs must be >= 1, got 0"),
        (["montecarlo", "--seed", "-3"], "seed must be an integer >= 0, got -3"),
        (["montecarlo", "--controllers", "pid,bogus"], "unknown controller 'bogus'; valid:"),
        (["montecarlo", "--scenario", "9"], "unknown scenario '9'; valid: 1, 2"),
        (["montecarlo", "--inertia-variation", "1.2"], "inertia_variation must be in [0, 1), got 1.2"),
        (["montecarlo", "--mass-variation", "-0.1"], "mass_variation must be in [0, 1), got -0.1"),
        (["montecarlo", "--disturbance-scale", "2:1"], "disturbance_scale must be a range (lo, hi) with 0 <= lo <= hi, got (2.0, 1.0)"),
        (["montecarlo", "--disturbance-scale", "lots"], "disturbance_scale must be numbers, got 'lots'"),
        (["montecarlo", "--disturbance-shift", "1:2:3"], "disturbance_time_shift must be \"LO:HI\" or one value, got '1:2:3'"),
        (["montecarlo", "--start-offset", "-1"], "start_offset must be >= 0 m"),
        (["montecarlo", "--attitude-offset", "2"], "attitude_offset must be in [0, pi/2) rad, got 2.0"),
        (["montecarlo", "--sensor-noise", "0.1,0.2"], "sensor_noise must be a SensorNoise, a mapping or 4 values"),
        (["montecarlo", "--sensor-noise", "rate=-1"], "sensor_noise.rate must be in [0, 1e+06] (a sensor's noise figure in its SI unit), got -1.0"),
        (["montecarlo", "--scheduler", "everywhere"], 'scheduler must be "serial", "threads", "processes", "local" or an address'),
        (["montecarlo", "--workers", "0"], f"--workers must be an integer in [1, {WORKER_LIMIT}] ({WORKERS_PER_CORE} x the {usable_cores()} usable cores"),
        (["montecarlo", "--workers", "100000"], f"--workers must be an integer in [1, {WORKER_LIMIT}]"),
        (["montecarlo", "--sample", "-1"], "--sample must be an integer >= 0, got -1"),
        (["montecarlo", "--controllers", "pid,tsmc", "--sample", "1"], "--controllers must be one controller with --sample, got 'pid,tsmc'"),
    ],
)
def test_command_line_errors_print_one_line_and_exit_2(args, fragment, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err


def test_ctrl_c_keeps_finished_flights_and_exits_non_zero(tmp_path, monkeypatch, capsys):
    real_row, flown = mc.table.flight_row, []

    def interrupted(*args):
        if len(flown) == 3:
            raise KeyboardInterrupt
        flown.append(args)
        return real_row(*args)

    monkeypatch.setattr(mc.table, "flight_row", interrupted)
    args = ["montecarlo", "--controllers", "pid", "--runs", "6", "--scheduler", "serial", "--out", str(tmp_path), "--no-progress"]
    assert main(args) == 130
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith("quadctl: compiling")]  # notices aside
    assert err == [f"quadctl: interrupted; 3 finished flight(s) kept in {tmp_path}, run the same command again to resume"]
    assert rows_on_disk(tmp_path) == 3


def test_fly_takes_no_sweep_option(capsys):
    """A sweep's perturbation ranges are montecarlo's options (fly a sample with montecarlo --sample)."""
    with pytest.raises(SystemExit) as info:
        main(["fly", "--start-offset", "0.1"])
    assert info.value.code == 2 and "unrecognized arguments: --start-offset 0.1" in capsys.readouterr().err


def test_fly_and_a_sample_alone_do_not_import_dask_or_pandas():
    code = ("import sys; from quadctl.cli import main; main(['fly', '--scenario', '1', '--duration', '3', '--json']); "
            "main(['montecarlo', '--scenario', '1', '--sample', '1', '--seed', '2', '--json']); "
            "print(sorted(m for m in ('dask', 'distributed', 'pandas', 'pyarrow', 'tqdm') if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120).stdout
    assert out.strip().splitlines()[-1] == "[]"


@pytest.mark.system  # the tier rule cannot see it (docs/testing.md)
def test_measure_sweep_throughput_runs_the_limit_and_the_sweep_in_one_run(tmp_path):
    short = tmp_path / "short.toml"
    short.write_text('name = "short"\ndescription = "a 1 s hold"\nduration = 1.0\ntransient = 0.5\n'
                     "[[trajectory.x]]\nconstant = 1.0\n[[trajectory.y]]\nconstant = 1.0\n[[trajectory.z]]\nconstant = 1.0\n")  # fmt: skip
    r = mc.measure_sweep_throughput(6, scenario=str(short), controller="pid", workers=1, small=2, limit_flights=2)
    assert r["steps_per_flight"] == 112  # ceil(1 s / 0.009 s)
    assert r["flights_per_s"] == pytest.approx(6 / r["sweep_s"]) and r["ratio"] == pytest.approx(r["flights_per_s"] / r["limit_flights_per_s"])
    assert r["limit_flights_per_s"] == pytest.approx(sum(r["limit_before_after"]) / 2) and min(r["limit_before_after"]) > 0
    per_flight = (r["sweep_s"] - r["small_sweep_s"]) / 4
    assert r["fixed_cost_s"] == pytest.approx(r["small_sweep_s"] - 2 * per_flight)
    assert len(r["load_average_before"]) == 3 and r["alone_flights_per_s"] > 0
    with pytest.raises(ConfigError, match="workers"):
        mc.measure_sweep_throughput(6, workers=10_000)
