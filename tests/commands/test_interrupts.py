"""The executor's promises, for every command that flies more than one flight (compare, reproduce,
montecarlo, tune, rank): SIGINT ends it with 130 and SIGTERM with 143, in one line, keeping the
flights it keeps (compare's table, reproduce's partial/, a sweep's parts, a study's trials) and
leaving no process behind; every command's workers have one bound, and a scheduler that does not
answer is one line after about 5 s."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import quadctl.executor.cluster
from quadctl.bounds import WORKERS_PER_CORE, usable_cores
from quadctl.cli import main
from quadctl.executor import Executor, descendants

ROOT = Path(__file__).resolve().parents[2]
NOTICE = "quadctl: compiling"  # numba's first-flight notices on stderr are not the command's lines


def _command(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "quadctl", *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _alive(pids) -> list[int]:
    out = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.append(pid)
    return out


def _until(condition, proc: subprocess.Popen, seconds: float = 180.0, what: str = "the work") -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        if proc.poll() is not None:
            pytest.fail(f"{what}: the command ended first ({proc.returncode}): {proc.communicate()[1][-2000:]}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"{what} never started")
        time.sleep(0.05)


def _interrupt(proc: subprocess.Popen, sig: int) -> tuple[str, list[int], float]:
    """Send ``sig`` and wait for the end: the stderr lines of the command (numba notices aside), the
    processes below it seen just before, and the seconds it took to end."""
    below = descendants(proc.pid)
    sent = time.monotonic()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    took = time.monotonic() - sent
    lines = [line for line in err.strip().splitlines() if not line.startswith(NOTICE) and not line.startswith("\r")]
    return "\n".join(lines), below, took


def _check_ended(proc: subprocess.Popen, sig: int, err: str, below: list[int], took: float) -> str:
    """128 + the signal, the one "interrupted" line last, no process left (within 5 s); that line."""
    assert proc.returncode == 128 + sig, err
    last = err.splitlines()[-1]
    assert last.startswith("quadctl: interrupted; "), err
    assert "Traceback" not in err, err
    deadline = time.monotonic() + 5.0
    while _alive(below) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _alive(below) == [], f"left running: {_alive(below)}"
    assert took < 30.0, took  # ended, not waiting for the flights (a loaded CI machine aside: ~1 s measured)
    return last


SIGNALS = [pytest.param(signal.SIGINT, id="SIGINT"), pytest.param(signal.SIGTERM, id="SIGTERM")]


@pytest.mark.system
@pytest.mark.parametrize("sig", SIGNALS)
def test_compare_interrupted_exits_128_plus_the_signal_and_leaves_no_worker(sig):
    proc = _command("compare", "--duration", "1500", "--processes", "2", "--no-progress")
    _until(lambda: len(descendants(proc.pid)) >= 2, proc, what="compare's workers")
    time.sleep(1.0)
    err, below, took = _interrupt(proc, sig)
    last = _check_ended(proc, sig, err, below, took)
    assert below and "flights finished" in last, err


@pytest.mark.system
@pytest.mark.parametrize("sig", SIGNALS)
def test_reproduce_interrupted_keeps_its_finished_flights(tmp_path, sig):
    out = tmp_path / "rep"
    proc = _command("reproduce", "--quick", "--no-video", "--no-progress", "--processes", "2", "--out", str(out))
    _until(lambda: len(descendants(proc.pid)) >= 2, proc, what="reproduce's workers")
    time.sleep(3.0)  # some flights of scenario 1 (a few tenths of a second each) finish
    err, below, took = _interrupt(proc, sig)
    last = _check_ended(proc, sig, err, below, took)
    finished = int(last.split("(")[1].split(" of ")[0]) if "(" in last else int(last.split("interrupted; ")[1].split()[0])
    import csv

    # every finished member's metrics are kept (partial/ensemble.csv), whole flights for member 0 of the MuJoCo cells
    members = list(csv.DictReader((out / "partial" / "ensemble.csv").open())) if (out / "partial" / "ensemble.csv").exists() else []
    assert finished == len(members) and finished >= len(list((out / "partial").glob("*.npz"))), (last, sorted((out / "partial").glob("*")))
    assert not (out / "tables.md").exists()
    if Path("/dev/shm").is_dir():  # the stopped workers' result blocks are freed, taken or not
        assert not list(Path("/dev/shm").glob(f"psm_quadctl_{proc.pid}_*"))


def _rows_on_disk(out: Path) -> int:
    return sum(len(pd.read_parquet(f)) for f in (out / "parts").glob("*.parquet"))


@pytest.mark.system
@pytest.mark.parametrize(("scheduler", "sig"), [("threads", signal.SIGINT), ("threads", signal.SIGTERM), ("local", signal.SIGTERM)])
def test_montecarlo_interrupted_keeps_every_finished_flight(tmp_path, scheduler, sig):
    out = tmp_path / "mc"
    proc = _command("montecarlo", "--controllers", "pid", "--scenario", "1", "--runs", "100000", "--scheduler", scheduler, "--workers", "2",
                    "--out", str(out), "--no-progress", "--no-plots")  # fmt: skip
    _until(lambda: any((out / "parts").glob("*.parquet")), proc, what="the sweep's flights")
    err, below, took = _interrupt(proc, sig)
    last = _check_ended(proc, sig, err, below, took)
    kept = int(last.split("interrupted; ")[1].split()[0])
    assert kept >= 1 and kept == _rows_on_disk(out), (last, _rows_on_disk(out))


def _complete_trials(storage: Path) -> int:
    if not storage.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{storage}?mode=ro", uri=True, timeout=1.0) as db:
            return db.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]
    except sqlite3.Error:  # the study's tables are not made yet, or a write holds the file
        return 0


@pytest.mark.system
@pytest.mark.parametrize(("scheduler", "sig"), [("threads", signal.SIGINT), ("threads", signal.SIGTERM), ("local", signal.SIGTERM), ("local", signal.SIGINT)])
def test_tune_interrupted_keeps_the_finished_trials(tmp_path, scheduler, sig):
    storage, gains = tmp_path / "study.db", tmp_path / "gains.toml"
    proc = _command("tune", "pid", "--trials", "400", "--batch", "2", "--startup", "2", "--samples", "1", "--heldout-samples", "0",
                    "--scheduler", scheduler, "--workers", "2", "--storage", str(storage), "--out", str(gains))  # fmt: skip
    _until(lambda: _complete_trials(storage) >= 2, proc, what="the study's trials")
    done = _complete_trials(storage)
    err, below, took = _interrupt(proc, sig)
    _check_ended(proc, sig, err, below, took)
    assert _complete_trials(storage) >= done  # what was told stays in the study; the same command resumes it
    assert not gains.exists()  # no gains file from a study cut short
    if scheduler == "local":
        assert below, "no worker process seen"


@pytest.mark.system
@pytest.mark.parametrize("sig", SIGNALS)
def test_rank_interrupted_exits_128_plus_the_signal_and_writes_nothing(tmp_path, sig):
    out = tmp_path / "rank"
    proc = _command("rank", "--samples", "3", "--scheduler", "processes", "--workers", "2", "--out", str(out))
    _until(lambda: len(descendants(proc.pid)) >= 2, proc, what="rank's workers")
    time.sleep(1.0)
    err, below, took = _interrupt(proc, sig)
    _check_ended(proc, sig, err, below, took)
    assert below and not (out / "rank.json").exists()


# --- one worker bound, one unreachable-scheduler line -----------------------------------------------
LIMIT = WORKERS_PER_CORE * usable_cores()
TOO_MANY = str(LIMIT + 1)
WORKER_OPTIONS = [
    (["montecarlo", "--runs", "2", "--workers", TOO_MANY], "--workers"),
    (["tune", "pid", "--trials", "2", "--workers", TOO_MANY], "--workers"),
    (["rank", "--workers", TOO_MANY], "--workers"),
    (["compare", "--processes", TOO_MANY], "--processes"),
    (["reproduce", "--processes", TOO_MANY], "--processes"),
]


@pytest.mark.parametrize(("argv", "parameter"), WORKER_OPTIONS, ids=[a[0] for a, _ in WORKER_OPTIONS])
def test_every_command_refuses_more_workers_than_the_one_bound_in_one_line(argv, parameter, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # nothing is written: the default outputs would land here
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    bound = f"{parameter} must be an integer in [1, {LIMIT}] ({WORKERS_PER_CORE} x the {usable_cores()} usable cores: flights are CPU-bound), got {TOO_MANY}"
    assert err == [f"quadctl: error: {bound}"], err
    assert list(tmp_path.iterdir()) == []


UNREACHABLE = "tcp://127.0.0.1:1"
SCHEDULER_OPTIONS = [
    ["montecarlo", "--runs", "2", "--scheduler", UNREACHABLE, "--out", "mc"],
    ["tune", "pid", "--trials", "2", "--scheduler", UNREACHABLE, "--storage", "s.db", "--out", "g.toml"],
    ["rank", "--samples", "1", "--scheduler", UNREACHABLE, "--out", "rank"],
]


@pytest.mark.parametrize("argv", SCHEDULER_OPTIONS, ids=[a[0] for a in SCHEDULER_OPTIONS])
def test_an_unreachable_scheduler_is_one_line_after_the_connect_timeout_for_every_command(argv, tmp_path, monkeypatch, capsys):
    """The connection is given up after CONNECT_TIMEOUT_S (5 s; 1 s here: the same bounded wait, shorter)."""
    monkeypatch.chdir(tmp_path)
    timeout = 1.0
    monkeypatch.setattr(quadctl.executor.cluster, "CONNECT_TIMEOUT_S", timeout)
    began = time.monotonic()
    assert main(argv) == 2
    took = time.monotonic() - began
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"scheduler {UNREACHABLE!r} did not answer within {timeout:g} s" in err[0], err
    assert took < timeout + 20, took  # the timeout and the imports; a loaded machine aside
    assert not (tmp_path / "mc").exists() and not (tmp_path / "rank").exists() and not (tmp_path / "g.toml").exists()


# --- the executor: the same numbers in order on every scheduler ---------------------------------------
def _moment(shared: float, k: int) -> float:
    """A pure function of its item: k-th power sum, exact in floating point order."""
    return sum((shared + i) ** 0.5 for i in range(1000 * (k % 7) + 1))


@pytest.mark.parametrize("scheduler", ["threads", "processes", "local"])
def test_every_scheduler_gives_the_serial_results_in_order(scheduler):
    items = list(range(40))
    with Executor("serial") as serial:
        expected = serial.map(_moment, items, shared=0.25)
    with Executor(scheduler, 2) as executor:
        got = executor.map(_moment, items, shared=0.25)
        flown = dict(executor.imap(_moment, items, shared=0.25, batch_seconds=None))
        assert executor.info["scheduler"] == scheduler and executor.info["workers"] == 2
        assert executor.info["reason"] == ("the default" if scheduler == "threads" else "asked for")
    assert got == expected  # bitwise: each result is a function of its item alone
    assert [flown[i] for i in items] == expected and sorted(flown) == items


def test_a_signal_inside_the_executor_is_raised_as_the_signal_and_noted_for_the_exit_code():
    from quadctl import interrupts

    try:
        with pytest.raises(interrupts.Terminated):
            with Executor("serial") as executor:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(1.0)  # the handler raises here
        assert executor.stop.signum == signal.SIGTERM and interrupts.last_signal() == signal.SIGTERM and interrupts.exit_code() == 143
    finally:
        interrupts._received.clear()  # the next test starts with no signal received


def test_a_serial_interrupt_yields_the_finished_items_first():
    """Items done before the interrupt come out of the executor before it propagates."""
    seen = []

    def until_three(k: int) -> int:
        if k == 3:
            raise KeyboardInterrupt
        return k * k

    with pytest.raises(KeyboardInterrupt):
        for indices, results in Executor("serial").batches(until_three, list(range(6)), batch_seconds=10.0):
            seen.extend(zip(indices, results))
    assert seen == [(0, 0), (1, 1), (2, 4)]


def _dies_on_three(k: int) -> int:
    if k == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # a worker lost (killed, out of memory) in the middle of its task
    return k * k


def test_a_lost_worker_process_costs_only_its_own_item():
    """A worker that dies breaks the pool: a new pool flies the tasks that were running once more, and
    the task lost twice gives its ``lost`` result, as on Dask; every other item is flown."""
    with Executor("processes", 2) as executor:
        got = executor.map(_dies_on_three, list(range(8)), lost=lambda k, exc: ("lost", k, type(exc).__name__), batch_seconds=None)
        assert got == [0, 1, 4, ("lost", 3, "BrokenProcessPool"), 16, 25, 36, 49]
        assert executor.map(_dies_on_three, [5, 6], batch_seconds=None) == [25, 36]  # the pool after it works
