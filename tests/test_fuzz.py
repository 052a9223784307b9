"""Property-based fuzzing (hypothesis) of what users hand quadctl: command lines, scenario files and
result (.npz) files. The property, for every case:

* a command ends with exit 0 or 1 and a result on stdout, or exit 2 and exactly one line on stderr
  ("quadctl: error: ..."; one-time "quadctl: compiling" notices aside) — never a traceback (an
  exception out of ``quadctl.cli.main`` fails the test), never a warning, never another exit code;
* no file is destroyed: every file that existed before is byte-identical after, except the ``--save``
  target of a successful flight, which then holds a loadable result; no temporary file is left;
* a scenario text is a Scenario or one ConfigError; a result file loads into a FlightResult whose
  metrics compute, or is one ConfigError.

The CLI runs in-process (``quadctl.cli.main``) with flights of at most a few seconds, examples are
derandomized (the same cases in every run, so CI is reproducible) and bounded so the file runs in
about a minute. Each test's ``max_examples`` is its number of cases;
``--hypothesis-show-statistics`` prints how many each ran.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadctl.cli import main
from quadctl.errors import ConfigError
from quadctl.result import FlightResult
from quadctl.scenarios import Scenario
from quadctl.scenarios.files import loads_scenario

FUZZ = settings(deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@contextlib.contextmanager
def stderr_descriptor_into(err: io.StringIO):
    """File descriptor 2 into ``err`` too: what C libraries print (MuJoCo's warnings) bypasses sys.stderr."""
    saved = os.dup(2)
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            caught.seek(0)
            err.write(caught.read().decode(errors="replace"))


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with stderr_descriptor_into(err), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's RuntimeWarnings and the like are noise a user would see
        warnings.filterwarnings("ignore", category=DeprecationWarning)  # third-party imports
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def assert_outcome(code: int, out: str, err: str) -> None:
    lines = [ln for ln in err.splitlines() if not ln.startswith(("quadctl: compiling", "quadctl: wrote"))]
    if code in (0, 1):
        assert out.strip(), "exit 0/1 without a result"
        assert not any(ln.startswith("quadctl: error") for ln in lines), err
    else:
        assert code == 2, (code, err)
        assert len(lines) == 1 and lines[0].startswith("quadctl: error: "), err


def snapshot(folder: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def assert_nothing_destroyed(before: dict[Path, bytes], folder: Path, save_target: Path | None, code: int) -> None:
    for path, content in before.items():
        if path == save_target and code in (0, 1):
            FlightResult.load(path)  # replaced by the result the user asked for
        else:
            assert path.is_file() and path.read_bytes() == content, f"{path} changed"
    assert not [p for p in folder.rglob("*") if ".partial" in p.name or p.name.startswith(".quadctl-probe")]


# --- command lines -----------------------------------------------------------------------------------------
NUMBERS = ["0", "-1", "1e308", "-1e308", "1e-300", "nan", "inf", "-inf", "abc", "", "3", "0.5"]
OPTIONS = {
    "--controller": st.sampled_from(["ndob-afntsm", "pid", "nope", ""]),
    "--scenario": st.sampled_from(["1", "2", "9", "missing.toml", "SCENARIO", "NOTES"]),
    "--plant": st.sampled_from(["mujoco", "analytic", "gazebo", ""]),
    "--start": st.sampled_from(["origin", "reference", "moon"]),
    "--seed": st.one_of(st.integers(-3, 3).map(str), st.sampled_from(["2**70", "9223372036854775808", "x", "1.5"])),
    "--inertia-variation": st.sampled_from(["0", "0.3", "0.99", "1", "1.5", "-0.1", "nan"]),
    "--physics-dt": st.sampled_from(["0.009", "0.0045", "1e-5", *NUMBERS]),
    "--control-dt": st.sampled_from(["0.009", "0.018", "0.01", "1e308", *NUMBERS]),
    "--duration": st.sampled_from(["2.5", "3", "2", "1", "1e6", *NUMBERS]),
    "--set": st.sampled_from(["kp=2", "bogus=1", "eta_position=[1, 2]", "c=x", "=", "loop.virtual_limits.ux_max=-3"]),
    "--stage": st.sampled_from(
        [
            "nope",
            "torque-limit:limit=abc",
            "torque-limit:",
            "sensor-noise:position=-1",
            ":",
            "push:torque=[1e308,0,0],start=0,duration=1",
            "push:force=[1e12,0,0],start=0,duration=1",
        ]
    ),  # fmt: skip
    "--disturbance-scale": st.sampled_from(["1", "0", "1e5", "1e308", *NUMBERS]),
    "--fault": st.sampled_from(["meteor", "rotor1-half", ""]),
    "--dpi": st.sampled_from(["5", "120", "5000", "x"]),
    "--save": st.sampled_from(["NEW", "RESULT", "NOTES", "DIR", "THROUGH", "/dev/full", "DEEP", ""]),
    "--plot": st.sampled_from(["THROUGH", "NOTES"]),
    "--rerun": st.sampled_from(["THROUGH", "x.txt", "DIR"]),
    "--video": st.sampled_from(["THROUGH", "x.avi", "DIR"]),
    "--size": st.sampled_from(["big", "0x0", "99999x2", "640x480"]),
    "--fps": st.sampled_from(["0", "-5", "30", "100000"]),
}
FLAGS = ["--json", "--debug-no", "--bogus"]


@st.composite
def fly_command(draw) -> list[str]:
    argv = ["fly"]
    chosen = draw(st.lists(st.sampled_from(sorted(OPTIONS)), max_size=5, unique=True))
    for option in chosen:
        argv += [option, draw(OPTIONS[option])]
    if "--duration" not in chosen:
        argv += ["--duration", "2.5"]  # every flight a short one
    argv += draw(st.lists(st.sampled_from(FLAGS), max_size=1, unique=True))
    return argv


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("fuzz")
    good = folder / "result.npz"
    code, _, err = run(["fly", "--duration", "2.5", "--save", str(good)])
    assert code == 0, err
    (folder / "notes.txt").write_text("the user's notes\n")
    (folder / "a_dir").mkdir()
    (folder / "a_dir" / "inside.txt").write_text("keep\n")
    (folder / "scenario.toml").write_text("duration = 4\ntransient = 1\n[[waypoint]]\nt = 0\nx = 0\ny = 0\nz = 1\n")
    return {"folder": folder, "RESULT": good, "NOTES": folder / "notes.txt", "DIR": folder / "a_dir", "SCENARIO": folder / "scenario.toml",
            "THROUGH": folder / "notes.txt" / "x.npz", "NEW": folder / "new.npz", "DEEP": folder / "made" / "here" / "x.npz"}  # fmt: skip


def _resolve(argv: list[str], where: dict[str, Path]) -> list[str]:
    return [str(where[a]) if a in where and a != "folder" else a for a in argv]


@settings(FUZZ, max_examples=100)
@given(argv=fly_command())
def test_fuzz_fly_command_lines(argv, workspace):
    folder = workspace["folder"]
    argv = _resolve(argv, workspace)
    target = Path(argv[argv.index("--save") + 1]) if "--save" in argv else None
    before = snapshot(folder)
    code, out, err = run(argv)
    assert_outcome(code, out, err)
    if code == 0 and "--json" in argv:
        json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert_nothing_destroyed(before, folder, target, code)
    for made in (workspace["NEW"], workspace["DEEP"]):  # keep later examples' "new" targets new
        made.unlink(missing_ok=True)


@pytest.mark.system  # reproduce without --no-video checks offscreen OpenGL in a child process
@settings(FUZZ, max_examples=40)
@given(argv=st.lists(st.sampled_from(["--processes", "-3", "0", "1", "2", "65", "x", "--scenario", "9", "--duration", "1e308", "nan", "2.5",
                                      "--json", "--out", "NOTES", "THROUGH", "--quick", "--no-video", "--bogus", "--seed", "-1"]), max_size=6))  # fmt: skip
def test_fuzz_compare_and_reproduce_command_lines(argv, workspace, monkeypatch):
    """compare and reproduce refuse bad options with one line; a valid compare flies 2.5 s flights."""
    import quadctl.reproduce as reproduce

    def valid(**kwargs):
        raise _ValidReproduce  # a valid reproduce takes minutes: its checks passed, that is the case

    monkeypatch.setattr(reproduce, "run_reproduction", valid)
    folder = workspace["folder"]
    before = snapshot(folder)
    command = "reproduce" if "--out" in argv or "--quick" in argv else "compare"
    argv = [command, *_resolve(argv, workspace)]
    if command == "compare" and "--duration" not in argv:
        argv += ["--duration", "2.5"]
    try:
        code, out, err = run(argv)
    except _ValidReproduce:
        return
    assert_outcome(code, out, err)
    assert_nothing_destroyed(before, folder, None, code)


class _ValidReproduce(Exception):
    pass


# --- scenario files ---------------------------------------------------------------------------------------
VALUES = st.one_of(
    st.integers(-10, 10).map(str),
    st.sampled_from(
        [
            "0.0",
            "1e308",
            "-1e308",
            "1e-320",
            "nan",
            "inf",
            "-inf",
            "1e300",
            "5",
            "30",
            "2.5",
            "true",
            '"x"',
            "[]",
            "[1, 2]",
            "[1, 2, 3]",
            "{}",
            '"2*pi"',
            '"1/0"',
            '"2**10000"',
            '"9**9**9"',
            '"pi/0"',
            "\"__import__('os')\"",
            '"' + "(" * 60 + '"',
            '"1e308*10"',
            '"-pi"',
            "1979-05-27",
            '"\\n"',
        ]
    ),  # fmt: skip
)
KEYS = ["duration", "transient", "psi_d", "name", "description", "t", "x", "y", "z", "start", "constant", "amplitude", "frequency", "phase",
        "type", "center", "radius", "period", "mean", "force", "torque", "bogus"]  # fmt: skip
HEADERS = ["[[waypoint]]", "[[disturbance.d_x]]", "[[disturbance.d_psi]]", "[trajectory]", "[[trajectory.x]]", "[wind]", "[[push]]",
           "[[stage]]", "[[yaw]]", "[disturbance]", "[wind.gust]", "[[trajectory.waypoint]]"]  # fmt: skip


@st.composite
def scenario_text(draw) -> str:
    lines = ["duration = 4", "transient = 1", "[[waypoint]]", "t = 0", "x = 0", "y = 0", "z = 1"] if draw(st.booleans()) else []
    for _ in range(draw(st.integers(0, 12))):
        kind = draw(st.integers(0, 9))
        if kind == 0:
            lines.append(draw(st.sampled_from(HEADERS)))
        elif kind == 1:
            lines.append(f"sinusoids = [{{ amplitude = {draw(VALUES)}, frequency = {draw(VALUES)} }}]")
        elif kind == 2:
            lines.append(draw(st.text(alphabet="=[]{}\"'#.\n abc1", max_size=20)))
        else:
            lines.append(f"{draw(st.sampled_from(KEYS))} = {draw(VALUES)}")
    return "\n".join(lines) + "\n"


@settings(FUZZ, max_examples=400)
@given(text=scenario_text())
def test_fuzz_scenario_texts(text):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            scenario = loads_scenario(text, "fuzz.toml")
        except ConfigError as exc:
            assert str(exc).startswith("fuzz.toml"), str(exc)
            return
    assert isinstance(scenario, Scenario) and 0 < scenario.duration <= 86_400
    t = np.linspace(0.0, scenario.duration, 50)
    assert np.all(np.isfinite(scenario.reference(t))) and np.all(np.isfinite(scenario.disturbances(t)))


@settings(FUZZ, max_examples=30)
@given(text=scenario_text())
def test_fuzz_scenario_files_through_the_cli(text, tmp_path_factory):
    path = tmp_path_factory.mktemp("scen") / "fuzz.toml"
    path.write_text(text)
    code, out, err = run(["fly", "--controller", "pid", "--scenario", str(path), "--duration", "2.5", "--json"])
    assert_outcome(code, out, err)
    assert path.read_text() == text


# --- result files -----------------------------------------------------------------------------------------------
JSON = st.recursive(st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True) | st.text(max_size=5),
                    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3), max_leaves=8)  # fmt: skip
META_KEYS = ["controller", "scenario", "plant", "dt", "signal_spec", "status", "failure", "info"]


def _npy(value) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(value), allow_pickle=False)
    return buf.getvalue()


@st.composite
def result_file(draw, good: bytes) -> bytes:
    how = draw(st.sampled_from(["truncate", "flip", "meta", "meta-key", "array", "drop"]))
    if how == "truncate":
        return good[: draw(st.integers(0, len(good) - 1))]
    if how == "flip":
        data = bytearray(good)
        for pos, byte in draw(st.lists(st.tuples(st.integers(0, len(good) - 1), st.integers(0, 255)), min_size=1, max_size=8)):
            data[pos] = byte
        return bytes(data)
    members = {}
    with zipfile.ZipFile(io.BytesIO(good)) as zf:
        for name in zf.namelist():
            members[name] = zf.read(name)
    meta = json.loads(str(np.load(io.BytesIO(members["meta.npy"]))))
    if how == "meta":
        members["meta.npy"] = _npy(json.dumps(draw(JSON)))
    elif how == "meta-key":
        meta[draw(st.sampled_from(META_KEYS))] = draw(JSON)
        members["meta.npy"] = _npy(json.dumps(meta))
    elif how == "array":
        name = draw(st.sampled_from(sorted(members)))
        shape = tuple(draw(st.lists(st.integers(0, 300), max_size=3)))
        dtype = draw(st.sampled_from([np.float64, np.float32, np.int64, np.bool_]))
        members[name] = _npy(np.ones(shape, dtype=dtype) * draw(st.sampled_from([0.0, 1.0, math.nan, math.inf])))
    else:
        members.pop(draw(st.sampled_from(sorted(members))))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return out.getvalue()


_GOOD: dict[str, bytes] = {}  # the saved result every mutation starts from (not a test argument: its repr is 100 kB)


@pytest.fixture(scope="module")
def good_result(workspace) -> None:
    _GOOD["npz"] = workspace["RESULT"].read_bytes()


@settings(FUZZ, max_examples=300)
@given(data=st.data())
def test_fuzz_result_files(data, good_result, tmp_path_factory):
    path = tmp_path_factory.mktemp("npz") / "fuzz.npz"
    content = data.draw(result_file(_GOOD["npz"]))
    path.write_bytes(content)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            result = FlightResult.load(path)
        except ConfigError as exc:
            assert "\n" not in str(exc) and "fuzz.npz" in str(exc)
            return
        result.metrics()  # a loaded result's metrics compute
        result.to_pandas()
    assert len(result.time) == len(result.states) == len(result.signals)
    assert path.read_bytes() == content


# --- tune, rank, view and the environment ---------------------------------------------------------------------
@pytest.fixture
def fake_flights(monkeypatch):
    """tune's and rank's flights replaced by rows computed from the job alone (tests/tuning/test_outputs.py):
    the fuzz is about their command lines and files, which every flight would only slow down."""
    import importlib.util

    from quadctl.tuning.flights import FlightPool

    # the helper lives beside tune's output tests; loaded by path (test modules are not a package here)
    spec = importlib.util.spec_from_file_location("tuning_test_outputs", Path(__file__).parent / "tuning" / "test_outputs.py")
    helpers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(helpers)
    fake_row = helpers.fake_row

    monkeypatch.setattr(FlightPool, "rows", lambda self, jobs: [fake_row(j) for j in jobs])


TUNE_OPTIONS = {
    "--vehicle": st.sampled_from(["paper", "crazyflie", "moon", ""]),
    "--mode": st.sampled_from(["single", "multi", "both"]),
    "--sampler": st.sampled_from(["tpe", "cmaes", "grid"]),
    "--trials": st.sampled_from(["1", "2", "0", "-1", "x", "2.5"]),
    "--batch": st.sampled_from(["1", "2", "0", "-3"]),
    "--startup": st.sampled_from(["0", "1", "-1", "nan"]),
    "--seed": st.sampled_from(["0", "7", "-1", "2**70", "x"]),
    "--samples": st.sampled_from(["1", "0", "-2", "x"]),
    "--plant": st.sampled_from(["mujoco", "analytic", "nosuch", ""]),
    "--roughness-cap": st.sampled_from(["2", "0", "-1", "nan", "inf", "1e308"]),
    "--heldout-samples": st.sampled_from(["0", "1", "-1"]),
    "--storage": st.sampled_from(["NEW_DB", "NOTES", "DIR", "THROUGH", "", "URLISH", "RESULT"]),
    "--out": st.sampled_from(["NEW_TOML", "NOTES", "DIR", "THROUGH", "", "NEW_JSON", "LONG"]),
    "--scheduler": st.sampled_from(["serial", "threads", "bogus", ""]),
    "--workers": st.sampled_from(["1", "0", "-1", "x"]),
}


@st.composite
def tune_command(draw) -> list[str]:
    argv = ["tune", draw(st.sampled_from(["pid", "tsmc", "nope", ""]))]
    chosen = draw(st.lists(st.sampled_from(sorted(TUNE_OPTIONS)), max_size=4, unique=True))
    for option in chosen:
        argv += [option, draw(TUNE_OPTIONS[option])]
    small = {"--trials": "2", "--batch": "2", "--startup": "1", "--samples": "1", "--heldout-samples": "0", "--scheduler": "serial",
             "--storage": "NEW_DB", "--out": "NEW_TOML"}  # fmt: skip
    for option, value in small.items():  # a valid study stays a short one, and its files in the workspace
        if option not in chosen:
            argv += [option, value]
    return argv + draw(st.lists(st.sampled_from(["--json", "--bogus"]), max_size=1))


@pytest.fixture(scope="module")
def tune_places(workspace) -> dict[str, Path]:
    folder = workspace["folder"]
    return {**workspace, "NEW_DB": folder / "study.db", "URLISH": folder / "p%41.db", "NEW_TOML": folder / "gains.toml", "NEW_JSON": folder / "gains.json",
            "LONG": folder / ("g" * 300 + ".toml")}  # fmt: skip


def _tune_outputs(argv: list[str]) -> set[Path]:
    """The files a successful tune may replace: its storage, its gains file and their report."""
    out = {Path(argv[argv.index(o) + 1]) for o in ("--storage", "--out") if o in argv}
    return out | {p.with_suffix(".json") for p in out}


@settings(FUZZ, max_examples=40)
@given(argv=tune_command())
def test_fuzz_tune_command_lines(argv, tune_places, fake_flights):
    folder = tune_places["folder"]
    argv = _resolve(argv, tune_places)
    before = snapshot(folder)
    code, out, err = run(argv)
    assert_outcome(code, out, err)
    allowed = _tune_outputs(argv) if code == 0 else set()
    for path, content in before.items():
        if path not in allowed:
            assert path.is_file() and path.read_bytes() == content, f"{path} changed"
    assert not [p for p in folder.rglob("*") if ".partial" in p.name or p.name.startswith(".quadctl-probe")]
    for made in ("NEW_DB", "URLISH", "NEW_TOML", "NEW_JSON"):
        for p in (tune_places[made], tune_places[made].with_suffix(".json"), Path(str(tune_places[made]) + ".lock")):
            if p not in before:
                p.unlink(missing_ok=True)


@pytest.fixture(scope="module")
def rank_places(workspace) -> dict[str, Path]:
    import shutil

    folder = workspace["folder"]
    studies = folder / "studies"
    if not studies.exists():
        shutil.copytree(Path(__file__).resolve().parents[1] / "experiments" / "studies" / "paper", studies)
    return {**workspace, "STUDIES": studies, "OUT": folder / "rank-out"}


@settings(FUZZ, max_examples=25)
@given(argv=st.lists(st.sampled_from(["--vehicle", "paper", "crazyflie", "moon", "--studies", "STUDIES", "NOTES", "DIR", "THROUGH", "",
                                      "--samples", "1", "0", "-1", "x", "--out", "OUT", "--scheduler", "serial", "bogus", "--workers", "0",
                                      "--bogus"]), max_size=6))  # fmt: skip
def test_fuzz_rank_command_lines(argv, rank_places, fake_flights):
    folder = rank_places["folder"]
    argv = ["rank", *_resolve(argv, rank_places)]
    for option, value in (("--studies", "STUDIES"), ("--out", "OUT"), ("--samples", "1"), ("--scheduler", "serial")):
        if option not in argv:
            argv += [option, str(rank_places.get(value, value))]
    before = snapshot(folder)
    code, out, err = run(argv)
    assert_outcome(code, out, err)
    out_dir = Path(argv[argv.index("--out") + 1]) if "--out" in argv and argv.index("--out") + 1 < len(argv) else None
    for path, content in before.items():
        if not (code == 0 and out_dir is not None and out_dir in path.parents):
            assert path.is_file() and path.read_bytes() == content, f"{path} changed"


@settings(FUZZ, max_examples=30)
@given(argv=st.lists(st.sampled_from(["--controller", "pid", "nope", "--scenario", "2", "9", "NOTES", "--vehicle", "crazyflie", "moon",
                                      "--seed", "-5", "2**70", "3", "--physics-dt", "1e-9", "nan", "0.009", "--control-dt", "0.018", "0.01",
                                      "--size", "0x0", "640x480", "big", "--set", "kp=1", "bogus=1", "--gains", "NOTES", "DIR", "--bogus"]),
                     max_size=6))  # fmt: skip
def test_fuzz_view_command_lines(argv, workspace, monkeypatch):
    """view without a display: every case ends in one line (the bad option's, or "no display"),
    whatever the options; no window opens."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    folder = workspace["folder"]
    before = snapshot(folder)
    code, out, err = run(["view", *_resolve(argv, workspace)])
    assert code == 2, (code, err)
    assert_outcome(code, out, err)
    assert_nothing_destroyed(before, folder, None, code)


ENV_VALUES = st.sampled_from([0, 1, -1, 2**70, 0.5, -0.5, 1e-12, 1e-9, 10.0, 1e308, math.nan, math.inf, "x", None, True, (0.0,) * 6, (1.0,)])
ENV_KEYS = ["scenario", "plant", "vehicle", "start", "seed", "inertia_variation", "mass_variation", "physics_dt", "control_dt", "disturbance_scale",
            "disturbance_time_shift", "start_offset", "duration"]  # fmt: skip


@settings(FUZZ, max_examples=40)
@given(kwargs=st.dictionaries(st.sampled_from(ENV_KEYS), ENV_VALUES | st.sampled_from(["1", "2", "9", "mujoco", "analytic", "paper", "moon", "origin"]),
                              max_size=3))  # fmt: skip
def test_fuzz_env_load_keywords(kwargs):
    """quadctl.env.load's keywords: an environment that steps, or one ConfigError line; nothing else."""
    import quadctl.env as env

    kwargs = {"duration": 2.5, **kwargs}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        try:
            e = env.load(**kwargs)
        except ConfigError as exc:
            assert "\n" not in str(exc) and str(exc), kwargs
            return
        step = e.reset()
        assert step.observation
        e.step(np.zeros(4))
