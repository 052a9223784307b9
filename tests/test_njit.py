"""numba's on-disk cache keyed on content (quadctl/njit.py, the generated step of quadctl/flight/step.py):
an edit recompiles what reaches the edited module and nothing else, whichever checkout holds the source.

Each test runs fresh interpreters with ``XDG_CACHE_HOME`` pointed at a temp folder: the user-wide
cache starts empty there, and what a run compiled shows as files the cache folder gained."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

CALLER = """
from quadctl.njit import njit
from {pkg}.consts import GAIN

@njit(cache=True)
def caller(x):
    return _below(x) + GAIN

@njit(cache=True)
def _below(x):  # bound after caller is decorated: its key is taken when it is first compiled
    return helper(x)

from {pkg}.helper import helper  # imported last: reached all the same
"""
HELPER = """
from quadctl.njit import njit

@njit(cache=True)
def helper(x):
    return {body}
"""
CONSTS = "GAIN = {gain}\n"
ALONE = """
from quadctl.njit import njit

@njit(cache=True)
def alone(x):
    return x - 1.0
"""


def _package(root: Path, name: str, body: str = "2.0 * x", gain: str = "1.0") -> Path:
    pkg = root / name
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(textwrap.dedent(CALLER.format(pkg=name)))
    (pkg / "helper.py").write_text(textwrap.dedent(HELPER.format(body=body)))
    (pkg / "consts.py").write_text(CONSTS.format(gain=gain))
    (pkg / "alone.py").write_text(textwrap.dedent(ALONE))
    return pkg


def _env(cache: Path, *paths: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    return {**env, "XDG_CACHE_HOME": str(cache), "PYTHONPATH": os.pathsep.join(str(p) for p in (*paths, REPO))}


def _call(root: Path, name: str, cache: Path) -> dict[str, tuple[float, bool]]:
    """caller(2.0) and alone(2.0) in a fresh interpreter: value, and whether numba loaded it from disk."""
    code = (f"from {name}.caller import caller; from {name}.alone import alone\n"
            "for f in (caller, alone): v = f(2.0); print(f.__name__, v, bool(f.stats.cache_hits))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], env=_env(cache, root), capture_output=True, text=True, timeout=300, check=True).stdout
    return {f: (float(v), hit == "True") for f, v, hit in (line.split() for line in out.splitlines())}


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_an_edited_helper_in_another_module_recompiles_its_caller_only(tmp_path):
    """caller -> _below (same module, defined after it) -> helper (another module, imported last)."""
    cache = tmp_path / "cache"
    _package(tmp_path / "a", "kpkg")
    assert _call(tmp_path / "a", "kpkg", cache) == {"caller": (5.0, False), "alone": (1.0, False)}  # 2 * 2 + 1, compiled
    assert _call(tmp_path / "a", "kpkg", cache) == {"caller": (5.0, True), "alone": (1.0, True)}  # from the cache
    assert list((cache / "quadctl" / "kernels").glob("kpkg.caller/*.nbi"))  # user-wide, under $XDG_CACHE_HOME/quadctl
    (tmp_path / "a" / "kpkg" / "helper.py").write_text(textwrap.dedent(HELPER.format(body="3.0 * x")))
    # numba's own stamp (a hash of caller.py, unchanged) would load the cached 5.0 here
    assert _call(tmp_path / "a", "kpkg", cache) == {"caller": (7.0, False), "alone": (1.0, True)}
    assert _call(tmp_path / "a", "kpkg", cache) == {"caller": (7.0, True), "alone": (1.0, True)}


def test_an_edited_constant_in_another_module_recompiles_its_reader(tmp_path):
    """numba freezes a global number into the machine code: the module it is imported from is reached."""
    cache = tmp_path / "cache"
    _package(tmp_path / "a", "cpkg")
    assert _call(tmp_path / "a", "cpkg", cache)["caller"] == (5.0, False)
    (tmp_path / "a" / "cpkg" / "consts.py").write_text(CONSTS.format(gain="10.0"))
    assert _call(tmp_path / "a", "cpkg", cache) == {"caller": (14.0, False), "alone": (1.0, True)}


def test_an_edit_no_kernel_reaches_and_a_second_checkout_compile_nothing(tmp_path):
    cache = tmp_path / "cache"
    _package(tmp_path / "a", "npkg")
    assert _call(tmp_path / "a", "npkg", cache) == {"caller": (5.0, False), "alone": (1.0, False)}
    before = _files(cache)
    (tmp_path / "a" / "npkg" / "__init__.py").write_text("# a comment no kernel reaches\n")
    (tmp_path / "a" / "npkg" / "notes.py").write_text("NOTE = 'not imported by any kernel'\n")
    assert _call(tmp_path / "a", "npkg", cache) == {"caller": (5.0, True), "alone": (1.0, True)}
    shutil.copytree(tmp_path / "a", tmp_path / "second clone")  # the same source at another path
    assert _call(tmp_path / "second clone", "npkg", cache) == {"caller": (5.0, True), "alone": (1.0, True)}
    assert _files(cache) == before  # nothing written: nothing compiled


def test_the_key_follows_the_modules_a_kernel_reaches_and_no_other():
    from quadctl.controllers.ndob_afntsm import ndob_afntsm_update
    from quadctl.frames import quat_rotate
    from quadctl.njit import content_key, reached_modules

    reached = reached_modules(ndob_afntsm_update)
    assert reached[0] == "quadctl.controllers.ndob_afntsm"
    assert "quadctl.controllers.compensator" in reached  # paper-notes #8's helper, inlined into the kernel
    assert not {"quadctl.cli", "quadctl.runner", "quadctl.controllers.pid"} & set(reached)
    assert reached_modules(quat_rotate) == ["quadctl.frames"]
    assert content_key(quat_rotate) == content_key(quat_rotate) != content_key(ndob_afntsm_update)
    locator = ndob_afntsm_update._cache.built._impl._locator
    assert locator.get_source_stamp() == content_key(ndob_afntsm_update)


SHORT_FLIGHT = """
import sys
from quadctl.runner import fly
r = fly(sys.argv[1], "1", plant="analytic", duration=2.5)
print(r.ok, r.info["loop"]["compiled"])
"""


def _copy_checkout(dest: Path) -> Path:
    """quadctl's package and data folders (what a flight reads) in another folder: another clone."""
    for part in ("quadctl", "models", "scenarios"):
        shutil.copytree(REPO / part, dest / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", dest)  # marks the folder a checkout (quadctl.resources)
    return dest


def _fly(checkout: Path, cache: Path, controller: str = "pid") -> str:
    env = {**_env(cache), "PYTHONPATH": str(checkout)}
    proc = subprocess.run([sys.executable, "-c", SHORT_FLIGHT, controller], cwd=checkout, env=env, capture_output=True, text=True, timeout=600, check=True)
    return proc.stdout.strip()


@pytest.mark.system
def test_a_second_clone_and_an_edit_to_the_cli_fly_without_compiling(tmp_path):
    cache = tmp_path / "cache"
    first = _copy_checkout(tmp_path / "first")
    assert _fly(first, cache) == "True True"  # compiles the kernels and the step into the empty cache
    before = _files(cache / "quadctl")
    assert any(name.startswith("steps/") for name in before) and any(name.startswith("kernels/quadctl.controllers.pid/") for name in before)
    second = _copy_checkout(tmp_path / "second")  # the same source at another path, with an edit no kernel reaches
    with (second / "quadctl" / "cli.py").open("a") as f:
        f.write("# a comment no kernel reaches\n")
    assert _fly(second, cache) == "True True"
    assert _files(cache / "quadctl") == before  # nothing written: nothing compiled
    with (second / "quadctl" / "controllers" / "pid.py").open("a") as f:
        f.write("# an edit of the flown kernel's module\n")
    assert _fly(second, cache) == "True True"
    gained = set(_files(cache / "quadctl")) - set(before)
    assert any(n.startswith("kernels/quadctl.controllers.pid/") for n in gained) and any(n.startswith("steps/") for n in gained)
    assert not any(n.startswith("kernels/quadctl.frames/") for n in gained)  # a kernel pid does not reach: kept
