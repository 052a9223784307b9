"""``njit`` for quadctl's kernels, with numba's on-disk cache keyed on the whole package.

numba stamps a cached function with the modification time and size of *its own* source file. A kernel
that calls a helper in another module (``ndob_afntsm_update`` calling ``compensator_advance``) is
compiled with the helper inlined, so after an edit to the helper alone numba loads the caller's old
machine code and the flight silently runs the old helper (found when paper-notes #8's compensator was
changed: flights kept the printed form). Here every cached function of a registered package is
stamped with its own file *and* a digest of every ``.py`` file of that package (paths, sizes,
modification times): any edit to the package, or another installed version of it, recompiles its
kernels once. quadctl registers itself on import; a user's package of kernels may call
:func:`cache_package` with its own folder before it defines them.

Every quadctl module defining kernels imports ``njit`` from here instead of from numba, so the locators
are in place before the first ``@njit(cache=True)`` is decorated (numba picks a function's cache
locator when it is decorated).
"""

from __future__ import annotations

import functools
import hashlib
import os

from numba import njit
from numba.core.caching import CacheImpl, InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

_PACKAGES: list[str] = []  # absolute folders whose cached kernels carry the package digest


def cache_package(folder: str | os.PathLike[str]) -> None:
    """Key numba's on-disk cache of every function defined under ``folder`` on the digest of all the
    ``.py`` files there (:func:`package_stamp`). Call before those functions are decorated."""
    root = os.path.realpath(os.fspath(folder))
    if root not in _PACKAGES:
        _PACKAGES.append(root)


def _package_of(py_file: str) -> str | None:
    path = os.path.realpath(py_file)
    return next((root for root in _PACKAGES if path.startswith(root + os.sep)), None)


@functools.cache
def package_stamp(root: str) -> str:
    """A digest of (relative path, size, modification time) of every ``.py`` file under ``root``,
    computed once per process (about 150 ``stat`` calls for quadctl)."""
    digest = hashlib.sha256()
    for folder, subfolders, files in os.walk(root):
        subfolders[:] = sorted(d for d in subfolders if d != "__pycache__" and not d.startswith("."))
        for name in sorted(f for f in files if f.endswith(".py")):
            path = os.path.join(folder, name)
            st = os.stat(path)
            digest.update(f"{os.path.relpath(path, root)}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return digest.hexdigest()


class _PackageStamped:
    """Mixed into numba's source-file locators: only for files of a registered package, whose stamp
    then adds the package digest to numba's own (the file's modification time and size)."""

    _root: str

    @classmethod
    def from_function(cls, py_func, py_file):
        root = _package_of(py_file)
        if root is None:
            return None
        self = super().from_function(py_func, py_file)
        if self is not None:
            self._root = root
        return self

    def get_source_stamp(self):
        return (super().get_source_stamp(), package_stamp(self._root))


class _UserProvided(_PackageStamped, UserProvidedCacheLocator):  # NUMBA_CACHE_DIR set
    pass


class _InTree(_PackageStamped, InTreeCacheLocator):  # the package's __pycache__
    pass


class _UserWide(_PackageStamped, UserWideCacheLocator):  # a read-only install: the user's cache folder
    pass


for _position, _locator in enumerate((_UserProvided, _InTree, _UserWide)):
    if _locator not in CacheImpl._locator_classes:
        CacheImpl._locator_classes.insert(_position, _locator)  # before numba's own, in numba's order

cache_package(os.path.dirname(os.path.abspath(__file__)))

__all__ = ["njit", "cache_package", "package_stamp"]
