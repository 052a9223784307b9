"""Sweep directories lose nothing and mix nothing: one test per promise of ``quadctl montecarlo``,
named after it, and the soak test (a sweep interrupted at random
moments by SIGINT, SIGTERM and SIGKILL ends with the table of the uninterrupted sweep).

Flights are of a 3 s scenario file (a hold against a constant push), ~0.05 s each.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import quadctl
import quadctl.montecarlo as mc
from quadctl.cli import main
from quadctl.errors import ConfigError
from quadctl.montecarlo import NONDETERMINISTIC_COLUMNS, COLUMNS, Perturbations, run_montecarlo
from quadctl.montecarlo.store import SweepDirectory
import quadctl.executor.cluster
from quadctl.executor import descendants

SHORT = """name = "short"
description = "hold (1, 1, 1) m for 3 s against a constant push"
duration = 3.0
transient = 1.0

[[trajectory.x]]
constant = 1.0

[[trajectory.y]]
constant = 1.0

[[trajectory.z]]
constant = 1.0

[[disturbance.d_x]]
constant = {push}
"""
P = Perturbations(inertia_variation=0.3, disturbance_scale=(0.5, 1.5), start_offset=0.1)
FLAGS = ["--inertia-variation", "0.3", "--disturbance-scale", "0.5:1.5", "--start-offset", "0.1"]  # = P
DETERMINISTIC = [c for c in COLUMNS if c not in NONDETERMINISTIC_COLUMNS]
REPO = Path(quadctl.__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def notices_to_the_current_stderr(monkeypatch):
    """quadctl.cli's notice handler keeps the stderr of the first main() of the process; under
    pytest's capture that stream is closed by a later test: point it at this test's stderr."""
    import logging

    for handler in logging.getLogger("quadctl").handlers:
        if getattr(handler, "quadctl_cli", False):
            monkeypatch.setattr(handler, "stream", sys.stderr)


@pytest.fixture
def scenario_file(tmp_path) -> Path:
    path = tmp_path / "mine.toml"
    path.write_text(SHORT.format(push=0.5))
    return path


def sweep(scenario, out, runs, **kwargs):
    return run_montecarlo(kwargs.pop("controllers", "pid"), str(scenario), runs, 0, P, scheduler="serial", out_dir=out, progress=False, **kwargs)


def same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a[DETERMINISTIC].reset_index(drop=True), b[DETERMINISTIC].reset_index(drop=True), check_exact=True)


def one_line_exit_2(args, capsys) -> str:
    assert main(args) == 2
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith("quadctl: compiling")]
    assert len(err) == 1, err
    return err[0]


def files_of(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def count_flights(monkeypatch) -> list:
    real, flown = mc.table.flight_row, []

    def counting(controller, scenario, p, seed, sample_id, options):
        flown.append((controller, sample_id))
        return real(controller, scenario, p, seed, sample_id, options)

    monkeypatch.setattr(mc.table, "flight_row", counting)
    return flown


# --- data loss or silently wrong results --------------------------------------------------------------
def test_resume_refuses_edited_scenario(scenario_file, tmp_path, capsys):
    out = tmp_path / "mc"
    sweep(scenario_file, out, 3)
    before = files_of(out)
    scenario_file.write_text(SHORT.format(push=0.9))  # another disturbance, the same name
    with pytest.raises(ConfigError, match=r"defined otherwise \(scenario\.[a-z_0-9]+"):
        sweep(scenario_file, out, 6)
    message = one_line_exit_2(
        ["montecarlo", "--controllers", "pid", "--scenario", str(scenario_file), "--runs", "6", "--scheduler", "serial", "--out", str(out), *FLAGS], capsys
    )
    assert "scenario.file_sha256" in message and "--no-resume" in message, message
    assert files_of(out) == before  # nothing written, nothing lost
    # the edited file starts over on request: all six rows of the new file, none of the old
    df = sweep(scenario_file, out, 6, resume=False)
    fresh = run_montecarlo("pid", str(scenario_file), 6, 0, P, scheduler="serial", progress=False)
    same(df, fresh)
    # a file edited back to the bytes it had is the same sweep again only if its content is: a comment changes the bytes
    scenario_file.write_text(SHORT.format(push=0.9) + "# a note\n")
    with pytest.raises(ConfigError, match="scenario.file_sha256"):
        sweep(scenario_file, out, 6)


def test_out_on_a_directory_that_is_not_a_sweep_changes_nothing(scenario_file, tmp_path, capsys):
    out = tmp_path / "mine"
    (out / "parts").mkdir(parents=True)
    (out / "parts" / "pid-000000.parquet").write_bytes(b"my own parquet")
    (out / "results.csv").write_text("my,results\n1,2\n")
    before = files_of(out)
    for extra in ([], ["--no-resume"]):
        message = one_line_exit_2(
            ["montecarlo", "--controllers", "pid", "--scenario", str(scenario_file), "--runs", "2", "--scheduler", "serial", "--out", str(out), *extra], capsys
        )
        assert "is not a sweep directory" in message and "nothing in it was changed" in message, message
        assert files_of(out) == before
    # a file where the directory should be, and a directory under a missing parent
    (tmp_path / "a-file").write_text("x")
    assert "is a file" in one_line_exit_2(
        ["montecarlo", "--scenario", str(scenario_file), "--runs", "1", "--scheduler", "serial", "--out", str(tmp_path / "a-file")], capsys
    )
    assert (tmp_path / "a-file").read_text() == "x"
    message = one_line_exit_2(
        ["montecarlo", "--scenario", str(scenario_file), "--runs", "1", "--scheduler", "serial", "--out", str(tmp_path / "a-file" / "sub" / "dir")], capsys
    )
    assert "'" + str(tmp_path / "a-file") + "' is a file, not a directory" in message, message
    assert (tmp_path / "a-file").read_text() == "x"
    # an empty directory is fine, and so is the sweep's own directory with --no-resume: only its own files go
    (tmp_path / "empty").mkdir()
    sweep(scenario_file, tmp_path / "empty", 2)
    (tmp_path / "empty" / "my-notes.txt").write_text("keep me")
    (tmp_path / "empty" / "plots").mkdir()
    (tmp_path / "empty" / "plots" / "my-figure.png").write_bytes(b"mine")
    sweep(scenario_file, tmp_path / "empty", 1, resume=False)
    assert (tmp_path / "empty" / "my-notes.txt").read_text() == "keep me"
    assert (tmp_path / "empty" / "plots" / "my-figure.png").read_bytes() == b"mine"
    assert len(pd.read_parquet(tmp_path / "empty" / "results.parquet")) == 1


def test_out_in_new_nested_directories_creates_them_as_reproduce_and_tune_do(scenario_file, tmp_path, monkeypatch, capsys):
    """`quadctl montecarlo --out new/deep/dir` (relative, none of it there) creates every missing parent
    and writes the sweep into it: the same table as a sweep into an existing directory."""
    monkeypatch.chdir(tmp_path)
    assert not (tmp_path / "new").exists()
    args = [
        "montecarlo",
        "--controllers",
        "pid",
        "--scenario",
        str(scenario_file),
        "--runs",
        "2",
        "--seed",
        "0",
        *FLAGS,
        "--scheduler",
        "serial",
        "--no-plots",
        "--no-progress",
    ]
    assert main([*args, "--out", "new/deep/dir"]) == 0
    capsys.readouterr()
    deep = tmp_path / "new" / "deep" / "dir"
    assert (deep / "results.parquet").is_file() and (deep / "summary.md").is_file()
    same(pd.read_parquet(deep / "results.parquet"), sweep(scenario_file, tmp_path / "flat", 2))


def test_a_locked_directory_and_parts_of_another_sweep_are_refused(scenario_file, tmp_path, capsys):
    out = tmp_path / "mc"
    sweep(scenario_file, out, 3)
    # a sweep running in that directory (here: its lock held by another open sweep directory)
    holder = SweepDirectory(out, {"other": "sweep"}, {})
    holder._lock()
    try:
        with pytest.raises(ConfigError, match="in use by another sweep"):
            run_montecarlo("pid", str(scenario_file), 3, 1, P, scheduler="serial", out_dir=out, progress=False, resume=False)
        message = one_line_exit_2(
            [
                "montecarlo",
                "--controllers",
                "pid",
                "--scenario",
                str(scenario_file),
                "--runs",
                "3",
                "--seed",
                "1",
                "--scheduler",
                "serial",
                "--out",
                str(out),
                "--no-resume",
                *FLAGS,
            ],
            capsys,
        )
        assert f"in use by another sweep (pid {os.getpid()})" in message, message
    finally:
        holder.close()
    assert len(pd.read_parquet(out / "results.parquet")) == 3 and (pd.read_parquet(out / "results.parquet").seed == 0).all()
    # a part of a seed-1 sweep copied among the parts of the seed-0 sweep: refused, not mixed in
    other = tmp_path / "seed1"
    run_montecarlo("pid", str(scenario_file), 3, 1, P, scheduler="serial", out_dir=other, progress=False)
    stray = next((other / "parts").glob("*.parquet"))
    (out / "parts" / ("0" * 12 + "-000001.parquet")).write_bytes(stray.read_bytes())
    with pytest.raises(ConfigError, match="another sweep definition"):
        sweep(scenario_file, out, 3)


def test_a_sweep_resumed_with_fewer_runs_keeps_the_other_flights(scenario_file, tmp_path, monkeypatch):
    out = tmp_path / "mc"
    six = sweep(scenario_file, out, 6)
    assert len(sweep(scenario_file, out, 3)) == 3  # the table of the three asked for; parts compacted
    flown = count_flights(monkeypatch)
    same(sweep(scenario_file, out, 6), six)
    assert flown == []  # samples 3..5 were kept on disk


def test_results_are_written_atomically_and_a_failed_write_keeps_the_old_file(scenario_file, tmp_path, monkeypatch):
    out = tmp_path / "mc"
    sweep(scenario_file, out, 2)
    good = (out / "results.csv").read_bytes()

    def full_disk(self, path, *args, **kwargs):
        Path(path).write_text("half a tab")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_csv", full_disk)
    with pytest.raises(OSError, match="No space left"):
        sweep(scenario_file, out, 3)
    assert (out / "results.csv").read_bytes() == good  # the earlier good file is intact
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    monkeypatch.undo()
    assert len(sweep(scenario_file, out, 3)) == 3  # and the three flights are on disk: resumed, not lost


# --- hangs and unbounded resources --------------------------------------------------------------------
def python_m_quadctl(*args: str, **kwargs) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-m", "quadctl", *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def alive(pids) -> list[int]:
    out = []
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] != "Z":
                    out.append(pid)
        except FileNotFoundError:
            pass
    return out


def wait_gone(pids, seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive(pids)


def started(proc: subprocess.Popen, out: Path, seconds: float = 120.0) -> None:
    """Wait until the sweep of ``proc`` holds the lock of ``out`` (its signal handlers are in place)."""
    deadline = time.monotonic() + seconds
    lock = out / "sweep.lock"
    while time.monotonic() < deadline and proc.poll() is None:
        if lock.exists() and lock.read_text().strip() == f"pid {proc.pid}":
            return
        time.sleep(0.02)
    raise AssertionError(f"the sweep did not start: {proc.poll()}")


def test_workers_are_bounded_and_sigint_during_the_cluster_start_ends_the_command(scenario_file, tmp_path, capsys):
    message = one_line_exit_2(["montecarlo", "--workers", "100000", "--scenario", str(scenario_file), "--out", str(tmp_path / "w")], capsys)
    assert "--workers must be an integer in [1, " in message and "100000" in message, message
    assert not (tmp_path / "w").exists()  # refused before anything was made
    # Ctrl-C while the LocalCluster starts (the fork server imports quadctl: seconds): the command ends
    proc = python_m_quadctl(
        "montecarlo",
        "--controllers",
        "pid",
        "--scenario",
        str(scenario_file),
        "--runs",
        "100",
        "--workers",
        "2",
        "--scheduler",
        "local",
        "--out",
        str(tmp_path / "c"),
        "--no-progress",
    )  # a LocalCluster: threads start nothing
    deadline = time.monotonic() + 60
    while not descendants(proc.pid) and time.monotonic() < deadline:  # the fork server is up: the start is under way
        time.sleep(0.02)
    below = descendants(proc.pid)
    assert below, "no cluster start seen"
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    took = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("quadctl: interrupted; "), err
    print(f"SIGINT during the cluster's start: the command ended {took:.2f} s after it")
    assert took < 30.0, took  # ended, not waiting for the cluster or the flights (1-2 s measured: a benchmark's business, not a test's)
    assert wait_gone(below + descendants(proc.pid), 5.0) == []


def test_a_large_sweep_honours_ctrl_c_and_sigterm(scenario_file, tmp_path):
    for sig, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        out = tmp_path / f"big-{sig.name}"
        proc = python_m_quadctl(
            "montecarlo", "--controllers", "pid", "--scenario", str(scenario_file), "--runs", "1000000", "--workers", "2", "--out", str(out), "--no-progress"
        )
        deadline = time.monotonic() + 120
        while not list((out / "parts").glob("*.parquet")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)  # flights are arriving
        below = descendants(proc.pid)
        sent = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
        took = time.monotonic() - sent
        assert proc.returncode == code, err
        last = err.strip().splitlines()[-1]
        kept = int(last.split("interrupted; ")[1].split()[0])
        assert kept >= 1 and kept == sum(len(pd.read_parquet(f)) for f in (out / "parts").glob("*.parquet")), (last, err)
        print(f"{sig.name} among the flights of a 1,000,000-flight sweep: the command ended {took:.2f} s after it")
        assert took < 30.0, took  # as above
        assert wait_gone(below, 5.0) == [], "worker processes left running"


# --- tracebacks instead of one line -------------------------------------------------------------------
def test_bad_schedulers_and_a_corrupt_sweep_record_give_one_line(scenario_file, tmp_path, monkeypatch, capsys):
    base = ["montecarlo", "--controllers", "pid", "--scenario", str(scenario_file), "--runs", "2"]
    timeout = 1.0  # CONNECT_TIMEOUT_S's bounded wait, shorter
    monkeypatch.setattr(quadctl.executor.cluster, "CONNECT_TIMEOUT_S", timeout)
    began = time.monotonic()
    message = one_line_exit_2([*base, "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "a")], capsys)
    assert f"did not answer within {timeout:g} s" in message and time.monotonic() - began < timeout + 20, message
    assert not (tmp_path / "a").exists()  # refused before the directory was made
    message = one_line_exit_2([*base, "--scheduler", "xyz://host:1", "--out", str(tmp_path / "b")], capsys)
    assert "scheduler must be an address of protocol" in message and "tcp" in message, message
    assert "HOST:PORT" in one_line_exit_2([*base, "--scheduler", "tcp://nohost", "--out", str(tmp_path / "b")], capsys)
    out = tmp_path / "c"
    sweep(scenario_file, out, 2)
    (out / "sweep.json").write_text('{"format": "quadctl-montecarlo-sweep/2", "defin')
    before = files_of(out)
    for extra in ([], ["--no-resume"]):
        message = one_line_exit_2([*base, "--scheduler", "serial", "--out", str(out), *extra, *FLAGS], capsys)
        assert "cannot be read as a sweep record (JSONDecodeError" in message, message
        assert files_of(out) == before


def test_the_default_control_dt_given_explicitly_resumes(scenario_file, tmp_path, capsys, monkeypatch):
    out = tmp_path / "mc"
    base = [
        "montecarlo",
        "--controllers",
        "pid",
        "--scenario",
        str(scenario_file),
        "--runs",
        "2",
        "--scheduler",
        "serial",
        "--out",
        str(out),
        "--no-progress",
        "--no-plots",
        *FLAGS,
    ]
    assert main(base) == 0
    flown = count_flights(monkeypatch)
    assert main([*base, "--control-dt", "0.009"]) == 0 and main([*base, "--physics-dt", "0.009", "--control-dt", "0.009"]) == 0
    assert flown == []  # the same sweep: resumed, nothing flown again
    capsys.readouterr()
    # a setting that does change the flights is refused by name
    message = one_line_exit_2([*base, "--control-dt", "0.018"], capsys)
    assert "fly_options.control_dt" in message, message
    assert "fly_options.plant" in one_line_exit_2([*base, "--plant", "analytic"], capsys)


# --- the fingerprint: everything that defines the flights ---------------------------------------------
def test_the_flight_code_is_what_the_runner_imports_at_any_depth(tmp_path, monkeypatch):
    import sys

    from quadctl.montecarlo.fingerprint import code_record, flight_modules

    pkg = tmp_path / "fakepkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from . import deep\n")
    (pkg / "entry.py").write_text("import os\nfrom fakepkg.helper import thing\n\ndef later():\n    from .sub import other\n")
    (pkg / "helper.py").write_text("thing = 1\n")
    (pkg / "sub" / "other.py").write_text("")
    (pkg / "sub" / "deep.py").write_text("")
    (pkg / "unused.py").write_text("import fakepkg.entry\n")  # imports the flight, is not imported by it
    monkeypatch.syspath_prepend(str(tmp_path))
    assert flight_modules("fakepkg.entry") == ["fakepkg", "fakepkg.entry", "fakepkg.helper", "fakepkg.sub", "fakepkg.sub.deep", "fakepkg.sub.other"]
    sys.modules.pop("fakepkg", None)
    reached = flight_modules()
    assert {
        "quadctl.runner",
        "quadctl.flight.step",
        "quadctl.plant.mujoco_plant",
        "quadctl.controllers.pid",
        "quadctl.stages.ekf",
        "quadctl.wind.dryden",
    } <= set(reached)
    assert not [
        m for m in reached if m.startswith(("quadctl.cli", "quadctl.commands", "quadctl.video", "quadctl.report", "quadctl.plots", "quadctl.montecarlo"))
    ]
    files = code_record()["files"]
    assert "cli.py" not in files and "commands/fly.py" not in files and "models/quadrotor.xml" in files and "flight/step.py" in files


def test_the_sweep_record_holds_every_setting_the_gains_and_the_code(scenario_file, tmp_path, monkeypatch):
    out = tmp_path / "mc"
    sweep(scenario_file, out, 2)
    record = json.loads((out / "sweep.json").read_text())
    d = record["definition"]
    assert d["scenario"]["file_sha256"] and d["scenario"]["name"] == "short" and d["seed"] == 0
    assert d["fly_options"]["control_dt"] == d["fly_options"]["physics_dt"] == 0.009
    assert {"plant", "start", "limits", "faults", "gains", "set_gains", "duration"} <= set(d["fly_options"])
    assert d["perturbations"]["disturbance_scale"] == [0.5, 1.5]
    assert "quadctl/runner.py" not in d["code"]["files"] and "runner.py" in d["code"]["files"] and set(d["code"]["libraries"]) == {"mujoco", "numba", "numpy"}
    assert set(record["controllers"]) == {"pid"}
    # any of them changed: refused, naming what
    import quadctl.montecarlo.fingerprint as fingerprint

    code = fingerprint.code_record()
    changed = {**code, "files": {**code["files"], "controllers/pid.py": "0" * 16}}
    monkeypatch.setattr(fingerprint, "code_record", lambda: changed)
    with pytest.raises(ConfigError, match=r"code\.files\.controllers/pid\.py"):
        sweep(scenario_file, out, 2)
    monkeypatch.undo()
    with pytest.raises(ConfigError, match="perturbations.start_offset"):
        run_montecarlo(
            "pid", str(scenario_file), 2, 0, Perturbations(inertia_variation=0.3, disturbance_scale=(0.5, 1.5)), scheduler="serial", out_dir=out, progress=False
        )
    with pytest.raises(ConfigError, match=r"fly_options\.set_gains"):  # (retuned default gains: test_montecarlo.py)
        sweep(scenario_file, out, 2, set_gains={"rate_setpoint_weight": 0.5})
    # the same definition resumes: nothing flown again
    flown = count_flights(monkeypatch)
    sweep(scenario_file, out, 2)
    assert flown == []


# --- the soak test ------------------------------------------------------------------------------------
SOAK_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL, signal.SIGTERM, signal.SIGKILL, signal.SIGINT)


# (scheduler, samples per controller, the latest moment of a signal after the sweep holds its lock, s):
# a local sweep of 120 flights ends about 3 s after it takes its lock (most of it the cluster's
# start), so a signal within 2.5 s finds it starting or flying; threads have no cluster to start and
# fly the 3 s flights ~15 times faster, so their sweep is longer
SOAK_RUNS = {"local": (60, 2.5), "threads": (300, 1.5)}


@pytest.mark.soak
@pytest.mark.parametrize("scheduler", sorted(SOAK_RUNS))
def test_soak_a_sweep_interrupted_by_sigint_sigterm_and_sigkill_ends_with_the_uninterrupted_table(scenario_file, tmp_path, scheduler):
    """Six runs of one sweep (2 controllers x N samples) on 2 workers (a LocalCluster's processes, or
    threads), each stopped at a random moment (seeded) by SIGINT, SIGTERM or SIGKILL, then one run to
    the end: its table equals the uninterrupted sweep's (flown in this process), bitwise but the wall
    times; SIGINT / SIGTERM end the command with 130 / 143 and leave no process; a SIGKILLed run's
    workers go when it goes."""
    runs, latest = SOAK_RUNS[scheduler]
    out = tmp_path / "soak"
    args = ["montecarlo", "--controllers", "pid,ndob-afntsm", "--scenario", str(scenario_file), "--runs", str(runs), "--workers", "2",
            "--scheduler", scheduler, "--out", str(out), "--no-progress", "--no-plots", *FLAGS]  # fmt: skip
    rng = np.random.default_rng(16)
    made = {s.name: 0 for s in set(SOAK_SIGNALS)}
    for sig in SOAK_SIGNALS:
        proc = python_m_quadctl(*args)
        started(proc, out)
        time.sleep(float(rng.uniform(0.0, latest)))  # during the cluster's start (local), or among the flights
        below = descendants(proc.pid)
        if proc.poll() is not None:  # finished before the signal: the sweep is complete; start it again
            proc.communicate()
            continue
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        made[sig.name] += 1
        # 128 + N, or ended by N itself (which a shell reports as 128 + N: Python exits so when the
        # signal comes again during its own shutdown); 0: the sweep finished just before the signal
        assert proc.returncode in (128 + sig, -sig, 0), (sig, proc.returncode, err)
        if sig != signal.SIGKILL and proc.returncode == -sig and not err:
            # the signal came after the command had returned, during the interpreter's exit: its work is done
            assert (out / "summary.md").is_file() and len(pd.read_parquet(out / "results.parquet")) == 2 * runs, (sig, err)
        elif sig != signal.SIGKILL and proc.returncode != 0:
            assert "quadctl: interrupted; " in err and "Traceback" not in err, err
        assert wait_gone(below, 10.0) == [], f"processes left after {sig.name}"
        if (out / "sweep.lock").exists():  # the lock went with the process, whatever killed it
            holder = SweepDirectory(out, {}, {})
            holder._lock()
            holder.close()
    print(f"soak: interruptions made {made}")
    assert sum(made.values()) >= 4, made
    final = python_m_quadctl(*args)
    _, err = final.communicate(timeout=300)
    assert final.returncode == 0, err
    reference = run_montecarlo(["pid", "ndob-afntsm"], str(scenario_file), runs, 0, P, scheduler="serial", progress=False)
    same(pd.read_parquet(out / "results.parquet"), reference)
    csv = pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""])
    np.testing.assert_array_equal(csv.esi_x.to_numpy(), reference.esi_x.to_numpy())
    assert len(reference) == 2 * runs
