"""Outputs that are whole or absent: checked before the work starts, written to a temporary file in the
target directory and renamed into place. This is the one output policy of every command (fly's flights,
figures, recordings and videos, reproduce's tables, tune's gains files, reports and studies, rank's
tables and figures, sweeps):

* :func:`check_output` is called for every output path a command was given, before any flight: a path
  through a file, a directory where a file belongs (or the reverse), a device node, a FIFO or a socket
  where a file belongs, a name longer than its file system allows, a directory that cannot be written
  (read-only, no permission) or a device with less free space than the output needs is one
  :class:`~quadctl.errors.ConfigError` line naming the option. Missing directories are fine: they are
  created when the output is written.
* :func:`check_distinct` refuses, before the work, two outputs that are one file, or an output that is
  one of the command's inputs (``tune --storage x.db --out x.db``): hard links and symbolic links
  included.
* A symbolic link is written through: the file it points to is replaced atomically and the link stays a
  link (a link that leads to a device, a FIFO or a directory is refused like the node itself).
* :func:`atomic_path` is how every output is written (:func:`write_text` and :func:`write_bytes` for
  whole texts): the writer writes a temporary file beside the target, which is renamed onto the target
  only when complete (``os.replace``, atomic on one file system). A failure or an interrupt part-way
  removes the temporary file and leaves the earlier file at the target untouched. Every file written
  gets the mode ``0666 & ~umask``, as a plain ``open()`` would give it.
* :func:`write_outputs` runs a command's writers after its work, one line naming an output that could
  not be written at the end (a disk that filled up meanwhile); :func:`list_written` lists what was
  written on stderr.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

from quadctl.errors import ConfigError

#: Free space every output needs beyond its own estimate (file-system metadata, a figure, a table).
MIN_FREE_BYTES = 1 * 2**20
#: Characters of the target's stem kept in a temporary file's name (the rest of its name is fixed): a
#: target whose name its file system allows always has a temporary name it allows too.
_TMP_STEM = 40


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


def node_kind(path: str | os.PathLike[str]) -> str | None:
    """What stands at ``path`` (links followed) when it is not a regular file: "a directory", "a
    character device", "a block device", "a FIFO", "a socket", "a link loop"; None for a regular file
    or nothing."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "a link loop"
        raise
    for test, name in ((stat.S_ISREG, None), (stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):  # fmt: skip
        if test(mode):
            return name
    return "not a regular file"


def _not_a_file(kind: str) -> str:
    return kind if kind in ("a directory", "not a regular file") else f"not a regular file ({kind})"


def written_path(path: str | os.PathLike[str]) -> Path:
    """The file a write to ``path`` replaces: ``path`` itself, or, through symbolic links, the file
    they lead to (the links stay)."""
    p = Path(path)
    return Path(os.path.realpath(p)) if os.path.islink(p) else p


def check_output(path: str | os.PathLike[str], option: str, *, directory: bool = False, need_bytes: int = 0, suffixes: tuple[str, ...] = ()) -> Path:
    """Refuse, before any work, an output path that cannot be written; return it as a Path.

    ``directory``: the output is a folder of files (``--plot``, ``--out``); else one file. ``need_bytes``:
    an estimate of what will be written, checked against the free space of the device. ``suffixes``: the
    endings the writer can write (a video's container), if it is particular."""
    p = Path(path)
    if str(path) == "":
        raise ConfigError(f"{option} must name a {'directory' if directory else 'file'}, got ''")
    if suffixes and p.suffix.lower() not in suffixes:
        raise ConfigError(f"{option} must end in one of {', '.join(suffixes)}, got {str(p)!r}")
    target = p if directory else written_path(p)
    if os.path.lexists(target):
        kind = node_kind(target)
        if directory and kind != "a directory":
            raise ConfigError(f"{option} {str(p)!r} exists and is not a directory ({kind or 'a file'})")
        if not directory and kind is not None:
            through = f" (a link to {str(target)!r})" if target != p else ""
            raise ConfigError(f"{option} {str(p)!r}{through} is {_not_a_file(kind)}; name a file to write (nothing was changed)")
    folder = target if directory else target.parent
    anchor = _existing_ancestor(folder if str(folder) else Path("."))
    if not anchor.is_dir():
        raise ConfigError(f"{option} {str(p)!r} goes through {str(anchor)!r}, which is a file, not a directory")
    if not directory:
        _check_name_length(p, target, anchor, option)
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


def _check_name_length(given: Path, target: Path, anchor: Path, option: str) -> None:
    try:
        name_max = os.pathconf(anchor, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    for part in target.parts:
        if len(os.fsencode(part)) > name_max:
            raise ConfigError(f"{option} {str(given)[:60]!r}...: a name of {len(os.fsencode(part))} bytes, "
                              f"longer than its file system allows ({name_max} bytes)")  # fmt: skip


def _identity(path: str | os.PathLike[str]) -> tuple[str, tuple[int, int] | None]:
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
        return real, (st.st_dev, st.st_ino)
    except OSError:
        return real, None


def check_distinct(outputs: Mapping[str, str | os.PathLike[str]], inputs: Mapping[str, str | os.PathLike[str]] | None = None) -> None:
    """Refuse two outputs that are one file, or an output that is one of the inputs (the input would be
    lost). Keys name the options (``"--out"``, ``"--storage"``, ``"its report"``); links and hard links
    are followed. None values are skipped."""
    seen: list[tuple[str, str | os.PathLike[str], tuple[str, tuple[int, int] | None]]] = []
    for role, items in (("input", inputs or {}), ("output", outputs)):
        for option, path in items.items():
            if path is None:
                continue
            ident = _identity(path)
            for other, other_path, other_ident in seen:
                if ident[0] == other_ident[0] or (ident[1] is not None and ident[1] == other_ident[1]):
                    raise ConfigError(f"{option} {str(path)!r} is the same file as {other} {str(other_path)!r}; "
                                      f"name another {'file' if role == 'output' else 'input'} (nothing was written)")  # fmt: skip
            seen.append((option, path, ident))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: The mode every output gets (as ``open()`` gives a new file): 0666 without the umask's bits.
def output_mode() -> int:
    return 0o666 & ~_umask()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix) to write the whole output to; on success it is
    flushed to disk and renamed onto ``path`` (through a symbolic link: onto the file it leads to); on
    any error or interrupt it is removed and ``path`` is left as it was. Missing parent directories are
    created. A device node, a FIFO, a socket or a directory at ``path`` is refused, never replaced."""
    target = written_path(path)
    kind = node_kind(target) if os.path.lexists(target) else None
    if kind is not None:
        raise ConfigError(f"{str(path)!r} is {_not_a_file(kind)}; name a file to write (nothing was changed)")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.stem[:_TMP_STEM]}.", suffix=f".partial{target.suffix[:_TMP_STEM]}", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:  # on disk before the rename: a crash leaves the old file or the new one
            os.fsync(fh.fileno())
        os.chmod(tmp, output_mode())  # mkstemp's 0600 would make outputs private
        if node_kind(target) is not None:  # something other than a file appeared there during the work
            raise ConfigError(f"{str(path)!r} became {node_kind(target)} while it was being written; nothing was replaced")
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """``data`` as the whole file ``path``, atomically (:func:`atomic_path`); returns ``path``."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """``text`` (UTF-8) as the whole file ``path``, atomically (:func:`atomic_path`); returns ``path``."""
    return write_bytes(path, text.encode("utf-8"))


class exclusive_lock:  # noqa: N801 - used as a context manager, like open()
    """An advisory lock (``flock``) on the file ``path`` (created, mode :func:`output_mode`), held from
    ``__enter__`` until ``__exit__``: a second holder is refused at once with ``"{refused} ({holder});
    {advice}"``, where the holder is the pid written into the file. The file stays afterwards (removing
    it would race with a waiting holder)."""

    def __init__(self, path: str | os.PathLike[str], refused: str, advice: str) -> None:
        self.path, self.refused, self.advice = Path(path), refused, advice
        self._fd: int | None = None

    def __enter__(self) -> exclusive_lock:
        import fcntl

        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, output_mode())
        except OSError as exc:
            raise ConfigError(f"{self.refused.split(' is in use')[0]}: its lock {str(self.path)!r} cannot be created: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise
            try:
                holder = self.path.read_text().strip() or "another process"
            except OSError:
                holder = "another process"
            raise ConfigError(f"{self.refused} ({holder}); {self.advice}") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}\n".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None


def write_failed(path: str | os.PathLike[str], exc: OSError) -> ConfigError:
    """One line for an output that could not be written at the end (the earlier file is kept)."""
    reason = "no space left on the device" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
    kept = " (the earlier file there is kept)" if os.path.isfile(path) else ""
    return ConfigError(f"could not write {str(path)!r}: {reason}{kept}")


def write_outputs(writers: Sequence[tuple[Path, Callable[[], list[Path]]]]) -> list[Path]:
    """Run each writer (each writes atomically); a write that fails at the end (a disk that filled up
    during the flight) is one ConfigError line naming it and what was written before it."""
    written: list[Path] = []
    for path, write in writers:
        try:
            written += write()
        except OSError as exc:
            error = write_failed(path, exc)
            done = f"; written: {', '.join(str(p) for p in written)}" if written else ""
            raise ConfigError(f"{error}{done}") from None
    return written


def list_written(paths: Sequence[Path]) -> None:
    """What a command wrote, one file a line with its size, on stderr (stdout stays the result)."""
    for path in paths:
        path = Path(path)
        if path.is_file():
            size = path.stat().st_size
            text = f"{size / 2**20:.1f} MB" if size >= 2**20 else f"{size / 2**10:.1f} kB"
            print(f"quadctl: wrote {path} ({text})", file=sys.stderr)


__all__ = ["check_output", "check_distinct", "exclusive_lock", "atomic_path", "write_bytes", "write_text", "write_failed", "written_path", "node_kind",
           "output_mode", "MIN_FREE_BYTES", "write_outputs", "list_written"]  # fmt: skip
