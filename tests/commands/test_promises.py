"""The promises every command keeps, outside the Monte Carlo sweep: hostile input is one line and exit 2
(or a correct result) with nothing lost. Each test is named after the promise it holds.

The principles behind them, tested here too: bounds checked before any work (the flight is never
started: ``quadctl.runner.fly`` is replaced by a function that fails the test), outputs written to a
temporary file and renamed (a failed write leaves the earlier file), SIGINT / SIGTERM end a command
with nothing left running, JSON strict. Read-only and full devices are real tmpfs mounts (skipped
where mounting is not allowed)."""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import quadctl.runner
from quadctl.atomic import MIN_FREE_BYTES, atomic_path, check_output
from quadctl.bounds import WORKERS_PER_CORE, usable_cores
from quadctl.cli import main
from quadctl.errors import ConfigError
from quadctl.result import FlightResult
from quadctl.runner import fly
from quadctl.scenarios import get_scenario, load_scenario_file
from quadctl.scenarios.files import loads_scenario

ROOT = Path(__file__).resolve().parents[2]
SHORT = dataclasses.replace(get_scenario("1"), duration=3.0)
WAYPOINT = "[[waypoint]]\nt = 0\nx = 0\ny = 0\nz = 1\n"


@pytest.fixture(scope="module")
def result() -> FlightResult:
    return fly("ndob-afntsm", SHORT)


@pytest.fixture
def no_flight(monkeypatch):
    """Any flight's work started (its plant built, its loop run) fails the test: the check must come first."""

    def refuse(*args, **kwargs):
        raise AssertionError("the flight started before the bad input was refused")

    monkeypatch.setattr(quadctl.runner, "make_plant", refuse)
    monkeypatch.setattr(quadctl.runner, "run_pipeline", refuse)


def error_line(capsys) -> str:
    """stderr as exactly one 'quadctl: error:' line (one-time compile notices aside)."""
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("quadctl: compiling")]
    assert len(err) == 1, err
    assert err[0].startswith("quadctl: error: "), err
    return err[0]


def run_error(argv, capsys) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    assert code == 2
    return error_line(capsys)


@contextlib.contextmanager
def tmpfs(path: Path, options: str):
    """A real tmpfs at ``path`` (``options`` e.g. "size=64k" or "ro"); skip where mounting is refused."""
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if proc.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# --- data loss ------------------------------------------------------------------------------------
def test_save_is_atomic(result, tmp_path, monkeypatch):
    """A save that fails part-way (the disk filling up) keeps the earlier good file, leaves no temporary."""
    path = tmp_path / "flight.npz"
    result.save(path)
    before = path.read_bytes()
    real = np.savez_compressed

    def fill_up(fh, **arrays):
        fh.write(b"PK\x03\x04 half a zip")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", fill_up)
    with pytest.raises(OSError):
        result.save(path)
    monkeypatch.setattr(np, "savez_compressed", real)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight.npz"]
    FlightResult.load(path)


def test_save_on_a_really_full_device_keeps_the_earlier_file(result, tmp_path):
    with tmpfs(tmp_path / "small", "size=200k") as disk:
        path = disk / "flight.npz"
        result.save(path)  # ~140 kB: fits once
        before = path.read_bytes()
        with pytest.raises(OSError) as info:
            result.save(path)  # the temporary copy does not fit beside it
        assert info.value.errno == errno.ENOSPC
        assert path.read_bytes() == before
        assert [p.name for p in disk.iterdir()] == ["flight.npz"]


def test_an_interrupted_write_leaves_nothing(tmp_path):
    target = tmp_path / "table.md"
    target.write_text("the earlier table\n")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert target.read_text() == "the earlier table\n"
    assert [p.name for p in tmp_path.iterdir()] == ["table.md"]


# --- size bounds ----------------------------------------------------------------------------------
def test_fly_physics_dt_1e5_is_refused_before_the_flight(no_flight, capsys):
    line = run_error(["fly", "--physics-dt", "1e-5"], capsys)
    assert "flight memory" in line and "<= 2 GiB" in line and "4,000,000 steps" in line


def test_the_early_memory_bound_never_exceeds_the_exact_one():
    """The bound checked before the controller exists (no signals, no sensors) is at most the exact
    figure fly() checks once it does (quadctl.flight.record.flight_bytes, which tests/flight/test_record.py
    holds against the measured peak): the early check never refuses a flight that fits."""
    from quadctl.flight.record import flight_bytes
    from quadctl.runner import least_flight_bytes

    for duration, control_dt, substeps in ((40.0, 1e-4, 1), (40.0, 0.009, 900), (70.0, 0.009, 10)):
        steps, least = least_flight_bytes(duration, control_dt, substeps)
        assert steps == math.ceil(duration / control_dt - 1e-9)
        assert least == flight_bytes(steps, substeps, signals=0) <= flight_bytes(steps, substeps, sensors=True, signals=51)


def test_scenario_duration_1e6_is_one_line(tmp_path, no_flight, capsys):
    path = tmp_path / "long.toml"
    path.write_text("duration = 1e6\n" + WAYPOINT)
    line = run_error(["fly", "--scenario", str(path)], capsys)
    assert "long.toml:1: duration must be in (0, 86400] s, got 1000000.0" in line


def test_toml_linked_to_an_endless_device(tmp_path, no_flight, capsys):
    link = tmp_path / "zero.toml"
    link.symlink_to("/dev/zero")
    line = run_error(["fly", "--scenario", str(link)], capsys)
    assert "is a character device, not a file" in line  # refused before it is opened: no read at all


def _npz_declaring(path: Path, shapes: dict[str, tuple[int, ...]], meta: dict) -> None:
    """An .npz whose arrays' headers declare ``shapes`` but hold almost no data (a decompression bomb's
    effect without its size): a loader that trusts the headers would allocate them."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        with zf.open("meta.npy", "w") as fh:
            np.lib.format.write_array(fh, np.array(json.dumps(meta)))
        for name, shape in shapes.items():
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": shape})
                fh.write(b"\0" * 64)


def _meta(result: FlightResult) -> dict:
    return {"controller": result.controller, "scenario": result.scenario, "plant": result.plant, "dt": result.dt,
            "signal_spec": [s.to_dict() for s in result.signal_spec], "status": "ok", "failure": None, "info": {}}  # fmt: skip


def test_npz_declaring_gigabytes_is_refused_from_its_headers(result, tmp_path):
    import tracemalloc

    n = 16_000_000  # 1.5 GiB for a 12-column array
    k = len(result.signal_spec)
    shapes = {"time": (n,), "states": (n, 12), "references": (n, 12), "commands": (n, 4), "applied": (n, 4), "disturbances": (n, 6), "signals": (n, k)}
    path = tmp_path / "bomb.npz"
    _npz_declaring(path, shapes, _meta(result))
    assert path.stat().st_size < 100_000
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match="GiB, more than the 2 GiB a flight may hold"):
            FlightResult.load(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20  # nothing the size of an array was allocated


# --- signals and the pool -------------------------------------------------------------------------
def _children(pid: int) -> set[int]:
    """Every live descendant of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parents[int(entry.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def _alive(pids: set[int]) -> set[int]:
    out = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.add(p)
    return out


def _signal_when_workers_run(proc: subprocess.Popen, sig: int, workers: int, *, settle: float = 1.0, timeout: float = 120.0) -> tuple[set[int], float]:
    """Wait until ``proc`` has ``workers`` pool processes, let them fly ``settle`` s, send ``sig``;
    return the descendants seen and the seconds the process took to exit after the signal."""
    began = time.monotonic()
    seen: set[int] = set()
    while time.monotonic() - began < timeout:
        seen = _children(proc.pid)
        if len(seen) >= workers:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    else:
        pytest.fail("the pool never started")
    time.sleep(settle)
    seen |= _children(proc.pid)
    sent = time.monotonic()
    proc.send_signal(sig)
    proc.wait(timeout=30)
    return seen, time.monotonic() - sent


SLOW_REPRODUCE = """
import sys
import quadctl.reproduce as r
r.TIMINGS["zoh"] = {"physics_dt": 0.0003}  # flights of a few seconds each, so the signal finds them flying
from quadctl.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_on_reproduce_leaves_no_worker_running(tmp_path, sig):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", SLOW_REPRODUCE, "reproduce", "--quick", "--no-video", "--no-progress", "--processes", "2",
                             "--out", str(tmp_path / "rep")], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    seen, took = _signal_when_workers_run(proc, sig, workers=2)
    out, err = proc.communicate()
    assert proc.returncode == 128 + sig, err
    lines = [ln for ln in err.splitlines() if not ln.startswith("quadctl: compiling")]
    assert len(lines) == 1 and "interrupted" in lines[0] and "flights finished, saved in" in lines[0], err
    time.sleep(0.5)
    assert not _alive(seen), f"left running: {_alive(seen)}"
    assert took < 10.0, took  # the promise is 2 s; 10 s only for a loaded CI machine (measured ~0.1-0.3 s)
    assert (tmp_path / "rep" / "partial").is_dir()
    assert not (tmp_path / "rep" / "tables.md").exists()


def test_workers_die_with_a_killed_parent(tmp_path):
    """SIGKILL cannot be handled: the workers' parent-death signal ends them all the same."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "quadctl", "compare", "--duration", "1500", "--processes", "2"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    seen, _ = _signal_when_workers_run(proc, signal.SIGKILL, workers=2, settle=0.5)
    deadline = time.monotonic() + 5
    while _alive(seen) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(seen)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signals_end_compare_keeping_the_finished_flights(sig):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "quadctl", "compare", "--duration", "1500", "--processes", "2"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    seen, took = _signal_when_workers_run(proc, sig, workers=2)
    out, err = proc.communicate()
    assert proc.returncode == 128 + sig, err
    lines = [ln for ln in err.splitlines() if not ln.startswith("quadctl: compiling")]
    from quadctl.reproduce import controllers_in_paper_order

    flights = len(controllers_in_paper_order())  # compare flies every registered controller
    assert len(lines) == 1 and f"of {flights} flights finished" in lines[0], err
    finished = int(lines[0].split("(")[1].split(" of ")[0])
    assert ("Table 2" in out) == (finished > 0)
    time.sleep(0.5)
    assert not _alive(seen) and took < 10.0


def _rss(pid: int) -> int:
    try:
        line = next(ln for ln in Path(f"/proc/{pid}/status").read_text().splitlines() if ln.startswith("VmRSS:"))
    except (OSError, StopIteration):
        return 0
    return int(line.split()[1]) * 1024


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signals_early_in_a_command_are_one_line_not_a_traceback(sig):
    """A signal during the imports (an extension module's init cut short raises ImportError) or the
    checks: exit 128 + signal, one line."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for delay in (1.5, 2.5, 3.5, 4.5):  # after Python's own start-up (a signal there is the interpreter's, not ours)
        proc = subprocess.Popen([sys.executable, "-m", "quadctl", "fly", "--duration", "3"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            proc.wait(timeout=delay)  # it finished first: no signal to send
        except subprocess.TimeoutExpired:
            proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
        if proc.returncode == 0:  # it finished first
            continue
        assert proc.returncode in (128 + sig, -sig), err  # -sig: it was in the flight, where the default action ends it
        assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signals_end_a_long_compiled_fly_at_once(tmp_path, sig):
    """One flight in compiled code: the signal's default action ends it (nothing finished to keep), and no
    output file is left half written. 20,000 s of flight: its record passes 600 MB about a quarter of the
    way through, so the signal finds it flying even on a loaded machine."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = tmp_path / "flight.npz"
    proc = subprocess.Popen([sys.executable, "-m", "quadctl", "fly", "--duration", "20000", "--save", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    began = time.monotonic()
    while _rss(proc.pid) < 600 * 2**20 and time.monotonic() - began < 60:  # the flight's arrays: it is flying
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(0.3)
    sent = time.monotonic()
    proc.send_signal(sig)
    proc.wait(timeout=30)
    took = time.monotonic() - sent
    assert proc.returncode in (-sig, 128 + sig)
    assert took < 5.0, took
    assert list(tmp_path.iterdir()) == []


# --- output paths checked before the flight -----------------------------------------------------------
OUTPUTS = [("--save", "flight.npz"), ("--plot", "figures"), ("--rerun", "flight.rrd"), ("--video", "flight.mp4")]


@pytest.mark.parametrize("option, name", OUTPUTS)
def test_output_through_a_file_is_refused_before_the_flight(option, name, tmp_path, no_flight, capsys):
    (tmp_path / "a_file").write_text("keep me")
    line = run_error(["fly", "--duration", "3", option, str(tmp_path / "a_file" / name)], capsys)
    assert option in line and "which is a file, not a directory" in line
    assert (tmp_path / "a_file").read_text() == "keep me"


@pytest.mark.parametrize("option, name", OUTPUTS)
def test_output_on_a_read_only_device_is_refused_before_the_flight(option, name, tmp_path, no_flight, capsys):
    with tmpfs(tmp_path / "ro", "ro,size=1m") as disk:
        line = run_error(["fly", "--duration", "3", option, str(disk / name)], capsys)
    assert option in line and "cannot be written" in line and "Read-only file system" in line


@pytest.mark.parametrize("option, name", OUTPUTS)
def test_output_on_a_full_device_is_refused_before_the_flight(option, name, tmp_path, no_flight, capsys):
    with tmpfs(tmp_path / "full", "size=64k") as disk:
        line = run_error(["fly", "--duration", "3", option, str(disk / name)], capsys)
    assert option in line and "free on its device" in line


def test_output_in_a_missing_directory_is_created(tmp_path, capsys):
    target = tmp_path / "new" / "deeper" / "flight.npz"
    assert main(["fly", "--duration", "3", "--save", str(target)]) == 0
    assert len(FlightResult.load(target)) == math.ceil(3 / 0.009)


def test_directory_where_a_file_belongs(tmp_path, no_flight, capsys):
    line = run_error(["fly", "--duration", "3", "--save", str(tmp_path)], capsys)
    assert "is a directory; name a file to write" in line


def test_reproduce_out_is_checked_before_the_flights(tmp_path, monkeypatch, capsys):
    import quadctl.reproduce as reproduce

    def refuse(*args, **kwargs):
        raise AssertionError("flights started")

    monkeypatch.setattr(reproduce, "run_reproduction", refuse)
    (tmp_path / "a_file").write_text("x")
    line = run_error(["reproduce", "--quick", "--no-video", "--out", str(tmp_path / "a_file" / "rep")], capsys)
    assert "--out" in line and "which is a file" in line


def test_a_write_that_fails_at_the_end_keeps_the_earlier_file_and_the_numbers(tmp_path, monkeypatch, capsys):
    target = tmp_path / "flight.npz"
    assert main(["fly", "--duration", "3", "--save", str(target)]) == 0
    before = target.read_bytes()
    capsys.readouterr()

    def fill_up(fh, **arrays):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", fill_up)
    assert main(["fly", "--duration", "3", "--json", "--save", str(target)]) == 2
    captured = capsys.readouterr()
    assert json.loads(captured.out)["status"] == "ok"  # the flight's numbers were printed before the write
    err = [ln for ln in captured.err.splitlines() if not ln.startswith("quadctl: compiling")]
    assert len(err) == 1 and "no space left on the device (the earlier file there is kept)" in err[0]
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["flight.npz"]


def test_check_output_names_a_device_or_special_file():
    with pytest.raises(ConfigError, match="is not a regular file"):
        check_output("/dev/full", "--save")
    assert MIN_FREE_BYTES == 2**20


# --- number ranges ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["fly", "--seed", "-1"], "seed must be an integer in [0, 2**63 - 1], got -1"),
        (["fly", "--physics-dt", "1e308"], "physics_dt must be in [1e-06, 0.1] s, got 1e+308"),
        (["fly", "--physics-dt", "1e-300"], "physics_dt must be in [1e-06, 0.1] s, got 1e-300"),
        (["fly", "--control-dt", "1e308"], "control_dt must be in [physics_dt = 0.009 s, 1 s], got 1e+308"),
        (["fly", "--control-dt", "nan"], "control_dt must be in [physics_dt = 0.009 s, 1 s], got nan"),
        (["fly", "--duration", "1e308"], "duration must be in (the scenario's transient = 2, 86400] s, got 1e+308"),
        (["fly", "--duration", "inf"], "duration must be in (the scenario's transient = 2, 86400] s, got inf"),
        (["compare", "--processes", "-3"], f"--processes must be an integer in [1, {WORKERS_PER_CORE * usable_cores()}] ({WORKERS_PER_CORE} x the"),
        (["compare", "--processes", "100000"], f"--processes must be an integer in [1, {WORKERS_PER_CORE * usable_cores()}]"),
        (["reproduce", "--processes", "0"], f"--processes must be an integer in [1, {WORKERS_PER_CORE * usable_cores()}]"),
    ],
)
def test_number_ranges(argv, fragment, no_flight, monkeypatch, capsys):
    assert fragment in run_error(argv, capsys)


def test_scenario_duration_1e308(tmp_path, no_flight, capsys):
    path = tmp_path / "huge.toml"
    path.write_text("duration = 1e308\n" + WAYPOINT)
    assert "huge.toml:1: duration must be in (0, 86400] s, got 1e+308" in run_error(["fly", "--scenario", str(path)], capsys)


# --- OpenGL before the flight --------------------------------------------------------------------------
@pytest.fixture
def fresh_gl(monkeypatch):
    import quadctl.gl_check
    import quadctl.video

    monkeypatch.setattr(quadctl.video, "_backend", None)
    monkeypatch.setattr(quadctl.gl_check, "_verified", set())
    # set, then deleted: monkeypatch restores the variable (absent) even when the backend choice sets it
    monkeypatch.setenv("PYOPENGL_PLATFORM", "")
    monkeypatch.delenv("PYOPENGL_PLATFORM")


def test_bogus_mujoco_gl_is_one_line_for_every_command(monkeypatch, no_flight, capsys):
    monkeypatch.setenv("MUJOCO_GL", "bogus")
    line = run_error(["fly", "--duration", "3"], capsys)
    assert "MUJOCO_GL must be unset or one of" in line and "got 'bogus'" in line
    # and mujoco would indeed refuse to load with it
    proc = subprocess.run([sys.executable, "-c", "import mujoco"], env={**os.environ, "MUJOCO_GL": "bogus"}, capture_output=True, text=True)
    assert proc.returncode != 0 and "invalid value for environment variable MUJOCO_GL" in proc.stderr


def _backend_works(name: str) -> bool:
    from quadctl.gl_check import _probe

    return _probe(name) is None


@pytest.mark.parametrize("backend", ["osmesa", "glfw"])
def test_a_backend_that_cannot_render_is_refused_before_the_flight(backend, tmp_path, monkeypatch, fresh_gl, no_flight, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("MUJOCO_GL", backend)
    if _backend_works(backend):
        pytest.skip(f"{backend} renders on this machine")
    line = run_error(["fly", "--duration", "3", "--video", str(tmp_path / "v.mp4")], capsys)
    assert f"MUJOCO_GL={backend} cannot render offscreen" in line and "checked before flying" in line
    assert list(tmp_path.iterdir()) == []


# --- malformed result files ---------------------------------------------------------------------------
def _rewrite(src: Path, dst: Path, *, drop: str = "", replace: dict[str, bytes] | None = None) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if item.filename == drop:
                continue
            zout.writestr(item, (replace or {}).get(item.filename, zin.read(item.filename)))
    return dst


def _npy(value) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(value), allow_pickle=False)
    return buf.getvalue()


@pytest.mark.parametrize(
    "label, make, fragment",
    [
        ("not a zip (BadZipFile)", lambda good, p: (p.write_bytes(b"hello"), p)[1], "BadZipFile"),
        ("truncated", lambda good, p: (p.write_bytes(good.read_bytes()[:5000]), p)[1], "not a quadctl result"),
        ("member missing (KeyError)", lambda good, p: _rewrite(good, p, drop="states.npy"), "no array 'states'"),
        ("meta not JSON (JSONDecodeError)", lambda good, p: _rewrite(good, p, replace={"meta.npy": _npy("{not json")}), "meta is not JSON"),
        ("meta nested (RecursionError)", lambda good, p: _rewrite(good, p, replace={"meta.npy": _npy("[" * 5_000 + "]" * 5_000)}), "nested too deeply"),
        ("meta a list (TypeError)", lambda good, p: _rewrite(good, p, replace={"meta.npy": _npy("[1, 2]")}), "meta must be a JSON object"),
        (
            "meta dt a string",
            lambda good, p: _rewrite(good, p, replace={"meta.npy": _npy(json.dumps({**_good_meta(good), "dt": "x"}))}),
            "meta 'dt' must be a number > 0",
        ),
        ("states too short", lambda good, p: _rewrite(good, p, replace={"states.npy": _npy(np.zeros((3, 12)))}), "array 'states' has shape (3, 12), not"),
        ("signals too narrow", lambda good, p: _rewrite(good, p, replace={"signals.npy": _npy(np.zeros((334, 2)))}), "array 'signals' has shape (334, 2)"),
        ("an object array", lambda good, p: _rewrite(good, p, replace={"time.npy": _npy(np.arange(334, dtype=np.int32))}), "dtype int32, not float64"),
        (
            "steady windows wrong",
            lambda good, p: _rewrite(good, p, replace={"meta.npy": _npy(json.dumps({**_good_meta(good), "info": {"steady_windows": [[1]]}}))}),
            "steady_windows",
        ),
    ],
)
def test_malformed_result_files_are_one_config_error(label, make, fragment, result, tmp_path):
    good = result.save(tmp_path / "good.npz")
    bad = make(good, tmp_path / "bad.npz")
    with pytest.raises(ConfigError) as info:
        FlightResult.load(bad)
    message = str(info.value)
    assert fragment in message and "\n" not in message and "bad.npz" in message, message


def _good_meta(path: Path) -> dict:
    with np.load(path) as z:
        return json.loads(str(z["meta"]))


def test_a_good_file_still_round_trips(result, tmp_path):
    loaded = FlightResult.load(result.save(tmp_path / "good.npz"))
    assert len(loaded) == len(result) == 334
    assert loaded.metrics().to_dict() == result.metrics().to_dict()


# --- a flight that diverges at t = 0 -------------------------------------------------------------------
def test_diverging_at_t0_gives_strict_json_and_no_fake_zero(tmp_path, capsys):
    path = tmp_path / "far.toml"
    path.write_text("duration = 5\ntransient = 0.5\n[[waypoint]]\nt = 0\nx = 100\ny = 0\nz = 1\n")  # 100 m from the start
    assert main(["fly", "--scenario", str(path), "--json"]) == 1

    def refuse(constant):
        raise AssertionError(f"{constant} in the JSON output")

    data = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert data["status"] == "diverged" and data["failure"]["time"] == 0.0
    assert set(data["metrics"]["esi"].values()) == {None}  # not available, not 0
    assert main(["fly", "--scenario", str(path)]) == 1
    table = capsys.readouterr().out
    assert "ESI (eq. 80):  x=n/a" in table and "x=0 " not in table and "no sample in the steady windows" in table


# --- misleading messages --------------------------------------------------------------------------------
def test_frequency_1e300_is_reported_at_its_line_without_warnings(tmp_path):
    path = tmp_path / "freq.toml"
    path.write_text("duration = 5\n" + WAYPOINT + "[[disturbance.d_x]]\nsinusoids = [{ amplitude = 1.0, frequency = 1e300 }]\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would fail here
        with pytest.raises(ConfigError) as info:
            load_scenario_file(path)
    assert str(info.value) == f"{path}:8: disturbance.d_x[1].sinusoids[1].frequency must be in [-1e+06, 1e+06] rad/s, got 1e+300"


def test_overflowing_amplitude_times_frequency_squared_is_reported_at_its_signal(tmp_path):
    text = "duration = 5\n" + WAYPOINT + "[[disturbance.d_y]]\nsinusoids = [{ amplitude = 1e300, frequency = 1e5 }]\n"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ConfigError, match=r"x.toml:7: disturbance.d_y must stay finite with its first two time derivatives"):
            loads_scenario(text, "x.toml")


def test_fault_with_another_plant_is_refused(no_flight, capsys):
    line = run_error(["fly", "--fault", "rotor1-half", "--plant", "analytic"], capsys)
    assert "--fault rotor1-half flies the 'rotors' plant" in line and "got --plant analytic" in line


@pytest.mark.parametrize("expression, reason", [("1/0", "it divides by zero"), ("2**10000", "it overflows"), ("9**9**9", "it overflows")])
def test_arithmetic_without_a_finite_value_says_why(expression, reason):
    text = "duration = 5\n" + WAYPOINT + f'[[disturbance.d_x]]\nconstant = "{expression}"\n'
    with pytest.raises(ConfigError) as info:
        loads_scenario(text, "s.toml")
    assert str(info.value).startswith(f"s.toml:8: disturbance.d_x[1].constant = '{expression}' has no finite value: {reason}")


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(seed=-1), "seed must be an integer in [0, 2**63 - 1], got -1"),
        (dict(seed=1.5), "seed must be an integer"),
        (dict(control_dt=math.inf), "control_dt must be in [physics_dt = 0.009 s, 1 s], got inf"),
        (dict(physics_dt=math.nan), "physics_dt must be in [1e-06, 0.1] s, got nan"),
        (dict(duration=math.inf), "duration must be in"),
    ],
)
def test_api_bounds_are_config_errors(kwargs, fragment, monkeypatch):
    monkeypatch.setattr(quadctl.runner, "make_plant", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError) as info:
        fly("pid", SHORT, **kwargs)  # before the plant is built
    assert fragment in str(info.value)


def test_api_wrong_shape_disturbances_are_config_errors():
    from quadctl.scenarios import PiecewiseSignal, Scenario

    zero = PiecewiseSignal.constant(0.0)
    with pytest.raises(ConfigError, match="disturbance must be 6 signals"):
        Scenario("s", "", 5.0, (zero, zero, zero), zero, (zero,) * 5)
    with pytest.raises(ConfigError, match="disturbance must be 6 signals"):
        fly("pid", dataclasses.replace(SHORT, disturbance=(zero,) * 3))


# --- messages that name what is wrong with what was typed ----------------------------------------------
def test_stage_without_a_value_names_the_stage_option_not_set(no_flight, capsys):
    line = run_error(["fly", "--stage", "sensor-noise:position", "--duration", "3"], capsys)
    assert "--stage 'sensor-noise'" in line and "NAME:param=value" in line and "--set" not in line


def test_video_avi_is_refused_before_the_flight(tmp_path, no_flight, capsys):
    line = run_error(["fly", "--duration", "3", "--video", str(tmp_path / "x.avi")], capsys)
    assert "--video must end in one of .mp4, .mkv, .mov" in line


def test_over_long_save_name_is_refused_before_the_flight(tmp_path, no_flight, capsys):
    line = run_error(["fly", "--duration", "3", "--save", str(tmp_path / ("f" * 260 + ".npz"))], capsys)
    assert "--save" in line and "longer than its file system allows (255 bytes)" in line


def test_save_name_at_the_file_system_limit_is_written(tmp_path, capsys):
    target = tmp_path / ("f" * 251 + ".npz")  # 255 bytes: the temporary name beside it must fit too
    assert main(["fly", "--duration", "3", "--save", str(target)]) == 0
    assert len(FlightResult.load(target)) > 0 and [p.name for p in tmp_path.iterdir()] == [target.name]


def test_sensor_rate_error_in_a_scenario_file_names_its_file_and_line(tmp_path, capsys):
    path = tmp_path / "rate.toml"
    path.write_text("duration = 4.0\ntransient = 1.0\n" + WAYPOINT + '\n[[stage]]\ntype = "sensor-rate"\nperiod = 0.01\n')
    line = run_error(["fly", "--scenario", str(path), "--duration", "3"], capsys)
    assert f"{path}:9: sensor period must be a whole multiple of control_dt" in line


def test_gains_loader_says_is_a_directory(tmp_path, no_flight, capsys):
    assert "is a directory" in run_error(["fly", "--duration", "3", "--gains", str(tmp_path)], capsys)


def test_scenario_file_that_is_a_fifo_is_refused_without_blocking(tmp_path, no_flight, capsys):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    assert "is a FIFO, not a file" in run_error(["fly", "--scenario", str(fifo), "--duration", "3"], capsys)


def test_record_signals_empty_blames_the_option_not_the_controller(capsys):
    assert main(["fly", "--duration", "3", "--record-signals", ""]) == 0
    out = capsys.readouterr().out
    assert "record_signals (--record-signals) left out the signals it is computed from (phi_d, theta_d)" in out
    assert "declares no signal" not in out


@pytest.mark.parametrize("command", [["fly"], ["compare", "--processes", "1"], ["montecarlo", "--runs", "2", "--scheduler", "serial"]])
def test_disturbance_scale_1e308_is_refused_naming_the_bound(command, tmp_path, no_flight, capsys):
    """1e308 x scenario 1's 0.8 m/s^2 is finite, so a finiteness check passes it and MuJoCo resets at
    the first step; the scaled disturbance is bounded by MAX_DISTURBANCE, from the scenario's peak."""
    line = run_error([*command, "--disturbance-scale", "1e308", *(["--out", str(tmp_path / "sweep")] if command[0] == "montecarlo" else [])], capsys)
    assert "disturbance_scale must be <= 1.25e+06 here (the scenario's disturbances reach 0.8 m/s^2" in line and line.endswith("got 1e+308")
    assert not (tmp_path / "sweep").exists()


def test_scenario_disturbance_beyond_the_bound_names_the_signal_not_the_scale(tmp_path, no_flight, capsys):
    """A scenario's own disturbance of 1e300 m/s^2 would fly into MuJoCo's reset at once: bounded where it
    is declared, by the same MAX_DISTURBANCE, it is refused naming the signal, not disturbance_scale."""
    path = tmp_path / "pushy.toml"
    path.write_text("duration = 4.0\ntransient = 1.0\n" + WAYPOINT + "[[disturbance.d_x]]\nstart = 0\nconstant = 1e300\n")
    line = run_error(["fly", "--scenario", str(path)], capsys)
    assert "pushy.toml:1: scenario 'pushy': d_x must be at most 1e+06 m/s^2 or rad/s^2 in magnitude" in line and "disturbance_scale" not in line


# --- the principles ------------------------------------------------------------------------------------------
def test_every_json_output_is_strict():
    from quadctl.report import dumps_strict

    assert dumps_strict({"a": math.nan, "b": [math.inf, 1.0], "c": np.float64("nan")}) == '{"a": null, "b": [null, 1.0], "c": null}'


def test_bounds_are_checked_before_any_work_in_fly(monkeypatch):
    """fly() refuses an oversized flight before it builds the plant or the controller."""
    monkeypatch.setattr(quadctl.runner, "make_plant", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError, match="flight memory"):
        fly("pid", "1", physics_dt=1e-6, duration=100.0)


def test_api_environment_stage_of_the_wrong_shape_is_a_config_error(monkeypatch):
    from quadctl.stages.base import EnvironmentStage

    @dataclasses.dataclass(frozen=True)
    class Lopsided(EnvironmentStage):
        def disturbance(self, flight, t):
            return np.zeros((len(t), 5))

    with pytest.raises(ConfigError, match=r"an environment stage's disturbance must be an array of shape \(334, 6\) or \(334, 12\).*got shape \(334, 5\)"):
        fly("pid", SHORT, stages=[Lopsided()])


@pytest.mark.parametrize("bad", [(0.0,) * 6, None])
def test_api_disturbances_that_are_not_signals_are_config_errors(bad):
    from quadctl.scenarios import Scenario

    with pytest.raises(ConfigError, match="disturbance|d_x"):
        Scenario("s", "", 5.0, SHORT.position, SHORT.yaw, bad)
