"""The suite's tiers.

Tiers (docs/testing.md): every test gets exactly one of the markers ``unit``, ``flight`` and ``system``,
from what it uses. An explicit marker wins; otherwise the names the test's code reaches (its body, the
helpers of its own test module it calls, transitively, and its fixtures) decide: a subprocess, the
interpreter's path or a signal sent makes it ``system``; a flight entry point makes it ``flight``; the
rest is ``unit``. ``soak`` tests are ``system``, ``slow`` ones ``flight``. While a test runs, its tier
is held to its definition: a ``unit`` test that flies longer than a second, or a ``unit`` or ``flight``
test whose own code starts a Python process, fails, naming the marker it needs."""

from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

# The suite starts many quadctl subprocesses. Where PYTHONDONTWRITEBYTECODE is set (this
# machine sets it), each would compile quadctl's source again; the test run writes the bytecode once
# (into __pycache__, ignored by git), and the subprocesses, which keep the variable, read it.
sys.dont_write_bytecode = False
# A subprocess that crashes (SIGSEGV, SIGABRT) prints every thread's Python stack on its stderr, which
# the failing assert shows: a rare crash at a command's exit is then diagnosable from one CI log.
os.environ.setdefault("PYTHONFAULTHANDLER", "1")

TIERS = ("unit", "flight", "system")
#: Names whose use starts another process or sends a signal (``subprocess.run``, ``sys.executable``, ``os.kill``).
SYSTEM_NAMES = frozenset(
    {"subprocess", "Popen", "check_output", "check_call", "executable", "kill", "killpg", "send_signal", "pidfd_send_signal", "raise_signal"}
)
#: quadctl's entry points that fly compiled flights (a flight, a sweep, a study, an environment's episode);
#: a test helper named ``fly_...`` counts as one.
FLIGHT_NAMES = frozenset(
    {
        "fly",
        "fly_many",
        "run_pipeline",
        "compiled_step",
        "run_montecarlo",
        "run_study",
        "run_rate_study",
        "run_reproduction",
        "run_decomposition",
        "run_sweep",
        "evaluate_gains",
        "run_study_trials",
        "optimize",
        "QuadrotorEnv",
        "TrackEnv",
        "TrackVectorEnv",
        "make_vec",
        "vector_policy",
        "make_env",
        "load_environment",
        "gym",
        "check_controller",
        "check_stage",
        "check_plant",
        "FlightPool",
        "write_reproduction",
        "iter_flights",
    }
)
#: quadctl's commands that fly, as a test calls them through the CLI's ``main([...])``.
FLYING_COMMANDS = frozenset("str:" + c for c in ("fly", "compare", "reproduce", "montecarlo", "bench", "view", "tune", "rank"))
_ROOT = Path(__file__).resolve().parent.parent
_TEST_FOLDERS = (str(_ROOT / "tests"), str(_ROOT / "examples"))
#: A unit test flies at most this long (simulated seconds).
UNIT_FLIGHT_LIMIT = 1.0


def _code_names(code: types.CodeType) -> set[str]:
    """The global and attribute names of ``code`` and its nested functions, and its string constants
    prefixed with ``"str:"`` (the command of ``main(["fly", ...])``)."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
        elif isinstance(const, str):
            names.add("str:" + const)
        elif isinstance(const, tuple):
            names |= {"str:" + c for c in const if isinstance(c, str)}
    return names


def _is_test_code(fn: object) -> bool:
    code = getattr(fn, "__code__", None)
    return code is not None and code.co_filename.startswith(_TEST_FOLDERS)


def _unwrapped(fn: object) -> object:
    """The function under a bound method, a ``functools.cache``, a fixture's or hypothesis's wrapper."""
    for _ in range(8):
        inner = getattr(fn, "__func__", None) or getattr(fn, "__wrapped__", None) or getattr(getattr(fn, "hypothesis", None), "inner_test", None)
        if inner is None:
            return fn
        fn = inner
    return fn


def reached_names(functions: list[object]) -> set[str]:
    """Every global and attribute name the code of ``functions`` uses, following the functions and
    classes of the test folders it calls, transitively (a test module's helpers, a fixture's body)."""
    names: set[str] = set()
    seen: set[int] = set()
    todo = list(functions)
    while todo:
        fn = _unwrapped(todo.pop())
        if id(fn) in seen:
            continue
        seen.add(id(fn))
        if isinstance(fn, type):
            todo += [m for m in vars(fn).values() if _is_test_code(getattr(m, "__func__", m))]
            continue
        if not _is_test_code(fn):
            continue
        own = _code_names(fn.__code__)
        names |= own
        namespace = getattr(fn, "__globals__", {})
        for name in own:
            target = _unwrapped(namespace.get(name))
            if _is_test_code(target) or (isinstance(target, type) and getattr(target, "__module__", "") == fn.__module__):
                todo.append(target)
    return names


def tier_of(item: pytest.Item) -> str:
    """The tier of ``item``: its explicit marker, else the rule of the module doc."""
    explicit = [t for t in TIERS if item.get_closest_marker(t) is not None]
    if len(explicit) > 1:
        raise pytest.UsageError(f"{item.nodeid}: one tier a test, got the markers {explicit}")
    if explicit:
        return explicit[0]
    if item.get_closest_marker("soak") is not None:
        return "system"
    if item.get_closest_marker("slow") is not None:
        return "flight"
    functions: list[object] = [getattr(item, "function", None)]
    info = getattr(item, "_fixtureinfo", None)
    for name in getattr(item, "fixturenames", ()):
        for fixturedef in info.name2fixturedefs.get(name, ()) if info is not None else ():
            functions.append(fixturedef.func)
    names = reached_names([f for f in functions if f is not None])
    if names & SYSTEM_NAMES:
        return "system"
    if names & FLIGHT_NAMES or any(n.startswith("fly_") for n in names) or ("main" in names and names & FLYING_COMMANDS):
        return "flight"
    return "unit"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        tier = tier_of(item)
        if item.get_closest_marker(tier) is None:
            item.add_marker(getattr(pytest.mark, tier))
        item.stash[_TIER] = tier

    # Modules with system tests first, then those with flights, each module's tests together (its
    # module fixtures set up once): the long tests start early, and pytest-xdist's workers end on
    # short ones, neither waiting long for the other's last test.
    def module(item: pytest.Item) -> str:
        return item.nodeid.split("::")[0]

    heaviest: dict[str, int] = {}  # module -> 0 (has system tests), 1 (flights), 2 (unit only)
    for item in items:
        heaviest[module(item)] = min(heaviest.get(module(item), 2), TIERS[::-1].index(item.stash[_TIER]))
    order = {name: k for k, name in enumerate(heaviest)}
    items.sort(key=lambda item: (heaviest[module(item)], order[module(item)]))


_TIER = pytest.StashKey[str]()


def _is_python_process(args: object) -> bool:
    argv = [args] if isinstance(args, (str, bytes, os.PathLike)) else list(args or ())  # type: ignore[call-overload]
    if not argv:
        return False
    first = os.path.basename(os.fsdecode(argv[0]).split()[0]) if os.fsdecode(argv[0]).strip() else ""
    return os.fsdecode(argv[0]) == sys.executable or first.startswith("python") or first == "quadctl"


def _started_by_us() -> bool:
    """The process is started by the test's own code, not by a library on its way (quadctl's probe of
    an OpenGL backend before rendering, glfw's probe of its shared library when dm_control loads)."""
    frame = sys._getframe(2)
    while frame is not None and frame.f_code.co_filename == subprocess.__file__:
        frame = frame.f_back
    return frame is not None and frame.f_code.co_filename.startswith(_TEST_FOLDERS)


def pytest_configure(config: pytest.Config) -> None:
    # CPython before 3.11.8 can fail while pytest formats a long failure's traceback ("AST constructor
    # recursion depth mismatch", fixed by python/cpython#113035), which ends a pytest-xdist worker with
    # an INTERNALERROR; Python's own traceback format never parses the source.
    if sys.version_info[:3] < (3, 11, 8) and config.option.tbstyle == "auto":
        config.option.tbstyle = "native"
    if not hasattr(config, "workerinput"):  # once, in the process that starts the workers
        _compile_the_package()


def _compile_the_package() -> None:
    """Write the bytecode of every module of quadctl before a test runs. The subprocesses keep
    PYTHONDONTWRITEBYTECODE where it is set, so a module this process never imports (the commands,
    the CLI) would otherwise be compiled from source again in each of them: about 0.15 s a start on a
    fresh clone, over hundreds of starts."""
    import compileall

    import quadctl

    compileall.compile_dir(Path(quadctl.__file__).parent, quiet=2)  # a folder this user cannot write: nothing to say


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item):
    """Hold the test to its tier's definition (module doc) while it runs."""
    tier = item.stash.get(_TIER, None)
    if tier not in ("unit", "flight"):
        return (yield)
    broken: list[str] = []
    popen_init = subprocess.Popen.__init__

    def guarded_popen(self, args, *a, **k):
        if _is_python_process(args) and _started_by_us():
            broken.append(f"{item.nodeid} starts a Python process ({args!r}) but is in the {tier!r} tier: mark it @pytest.mark.system")
        return popen_init(self, args, *a, **k)

    patched: list[tuple[object, str, object]] = [(subprocess.Popen, "__init__", popen_init)]
    subprocess.Popen.__init__ = guarded_popen  # type: ignore[method-assign]
    if tier == "unit":
        for module_name in ("quadctl.flight.loop", "quadctl.runner"):
            module = sys.modules.get(module_name)
            original = getattr(module, "run_pipeline", None)
            if original is None:
                continue

            def guarded_pipeline(*a, _original=original, **k):
                seconds = k.get("steps", 0) * k.get("control_dt", 0.0)
                if seconds > UNIT_FLIGHT_LIMIT:
                    broken.append(f"{item.nodeid} flies {seconds:g} s but is in the 'unit' tier (at most {UNIT_FLIGHT_LIMIT:g} s): mark it @pytest.mark.flight")
                return _original(*a, **k)

            patched.append((module, "run_pipeline", original))
            setattr(module, "run_pipeline", guarded_pipeline)
    try:
        result = yield
    finally:
        for owner, name, original in reversed(patched):
            setattr(owner, name, original)
    if broken:
        pytest.fail(broken[0], pytrace=False)
    return result
