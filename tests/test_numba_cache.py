"""numba's on-disk cache keyed on the whole package (quadctl/njit.py): an edit to a helper module is seen
by the cached kernels of *other* modules that call it, which numba's own per-file stamp misses."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import quadctl
from quadctl.njit import package_stamp

CALLER = """
from quadctl.njit import cache_package, njit
import os
cache_package(os.path.dirname(__file__))
from {pkg}.helper import helper

@njit(cache=True)
def caller(x):
    return helper(x) + 1.0
"""
HELPER = """
from quadctl.njit import njit

@njit(cache=True)
def helper(x):
    return {body}
"""


def _package(root: Path, name: str, body: str) -> None:
    pkg = root / name
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(textwrap.dedent(CALLER.format(pkg=name)))
    (pkg / "helper.py").write_text(textwrap.dedent(HELPER.format(body=body)))


def _call(root: Path, name: str) -> tuple[float, bool]:
    """caller(2.0) in a fresh interpreter, and whether it came from numba's on-disk cache."""
    code = f"from {name}.caller import caller; v = caller(2.0); print(v, bool(caller.stats.cache_hits))"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(Path(__file__).resolve().parents[1])])}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300, check=True).stdout.split()
    return float(out[0]), out[1] == "True"


def test_an_edited_helper_in_another_module_is_compiled_anew(tmp_path):
    _package(tmp_path, "kpkg", "2.0 * x")
    assert _call(tmp_path, "kpkg") == (5.0, False)  # 2 * 2 + 1, compiled and cached
    assert _call(tmp_path, "kpkg") == (5.0, True)  # the same, from the cache
    time.sleep(0.01)  # a new modification time even on a coarse clock
    (tmp_path / "kpkg" / "helper.py").write_text(textwrap.dedent(HELPER.format(body="3.0 * x")))
    # numba's own stamp (caller.py's time and size, unchanged) would load the cached 5.0 here
    assert _call(tmp_path, "kpkg") == (7.0, False)
    assert _call(tmp_path, "kpkg") == (7.0, True)


def test_the_package_stamp_follows_every_py_file_and_nothing_else(tmp_path):
    _package(tmp_path, "spkg", "x")
    root = str(tmp_path / "spkg")
    before = package_stamp.__wrapped__(root)
    assert package_stamp.__wrapped__(root) == before  # deterministic
    (tmp_path / "spkg" / "notes.txt").write_text("not code")
    (tmp_path / "spkg" / "__pycache__").mkdir()
    (tmp_path / "spkg" / "__pycache__" / "x.py").write_text("# a cache, not source")
    assert package_stamp.__wrapped__(root) == before
    (tmp_path / "spkg" / "helper.py").write_text("# edited\n")
    assert package_stamp.__wrapped__(root) != before


def test_quadctl_kernels_carry_the_package_stamp():
    from quadctl.controllers.ndob_afntsm import ndob_afntsm_update
    from quadctl.frames import quat_rotate

    for kernel in (ndob_afntsm_update, quat_rotate):
        locator = kernel._cache._impl._locator
        stamp = locator.get_source_stamp()
        assert stamp[1] == package_stamp(os.path.realpath(os.path.dirname(quadctl.__file__)))
