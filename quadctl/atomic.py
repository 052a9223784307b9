"""Outputs that are whole or absent: checked before the work starts, written to a temporary file in the
target directory and renamed into place.

:func:`check_output` is called for every output path a command was given, before any flight: a path
through a file, a directory where a file belongs (or the reverse), a directory that cannot be written
(read-only, no permission) or a device with less free space than the output needs is one
:class:`~quadctl.errors.ConfigError` line naming the option. Missing directories are fine: they are
created when the output is written.

:func:`atomic_path` is how every output is written (FlightResult.save, figures, rerun recordings,
videos, reproduce's tables): the writer writes a temporary file beside the target, which is renamed
onto the target only when complete (``os.replace``, atomic on one file system). A failure or an
interrupt part-way removes the temporary file and leaves the earlier file at the target untouched.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from quadctl.errors import ConfigError

#: Free space every output needs beyond its own estimate (file-system metadata, a figure, a table).
MIN_FREE_BYTES = 1 * 2**20


def _existing_ancestor(path: Path) -> Path:
    """The nearest ancestor of ``path`` (or ``path``) that exists; a path through a file stops at the file."""
    probe = path
    while not os.path.lexists(probe):
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def _size(n: float) -> str:
    return f"{n / 2**20:.1f} MB" if n >= 2**20 else f"{n / 2**10:.0f} kB"


def check_output(path: str | os.PathLike[str], option: str, *, directory: bool = False, need_bytes: int = 0) -> Path:
    """Refuse, before any work, an output path that cannot be written; return it as a Path.

    ``directory``: the output is a folder of files (``--plot``, ``--out``); else one file. ``need_bytes``:
    an estimate of what will be written, checked against the free space of the device."""
    p = Path(path)
    if str(path) == "":
        raise ConfigError(f"{option} must name a {'directory' if directory else 'file'}, got ''")
    if os.path.lexists(p):
        if directory and not p.is_dir():
            raise ConfigError(f"{option} {str(p)!r} exists and is not a directory")
        if not directory and not p.is_file():
            what = "a directory" if p.is_dir() else "not a regular file"
            raise ConfigError(f"{option} {str(p)!r} is {what}; name a file to write")
    folder = p if directory else p.parent
    anchor = _existing_ancestor(folder if str(folder) else Path("."))
    if not anchor.is_dir():
        raise ConfigError(f"{option} {str(p)!r} goes through {str(anchor)!r}, which is a file, not a directory")
    try:  # a real write: permissions, read-only file systems, no inodes left
        fd, probe = tempfile.mkstemp(prefix=".quadctl-probe.", dir=anchor)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f"{option} {str(p)!r} cannot be written: {str(anchor)!r}: {exc.strerror or exc}") from None
    free = shutil.disk_usage(anchor).free
    need = MIN_FREE_BYTES + max(0, int(need_bytes))
    if free < need:
        raise ConfigError(f"{option} {str(p)!r} needs about {_size(need)} free on its device, got {_size(free)} free in {str(anchor)!r}")
    return p


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix) to write the whole output to; on success it is
    flushed to disk and renamed onto ``path``; on any error or interrupt it is removed and ``path`` is
    left as it was. Missing parent directories are created."""
    target = Path(path)
    if target.is_dir():
        raise ConfigError(f"{str(target)!r} is a directory; name a file to write")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".partial{target.suffix}", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:  # on disk before the rename: a crash leaves the old file or the new one
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would make outputs private
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_failed(path: str | os.PathLike[str], exc: OSError) -> ConfigError:
    """One line for an output that could not be written at the end (the earlier file is kept)."""
    reason = "no space left on the device" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
    kept = " (the earlier file there is kept)" if os.path.isfile(path) else ""
    return ConfigError(f"could not write {str(path)!r}: {reason}{kept}")


__all__ = ["check_output", "atomic_path", "write_failed", "MIN_FREE_BYTES"]
