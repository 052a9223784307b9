"""The "processes" scheduler: a pool of worker processes, one per size for the life of the process.

Workers leave Ctrl-C to the parent, end with it however it ends (Linux's parent-death signal) and
load the flight path once, before their first task. A flight's arrays come back through shared
memory: a flight's arrays are a few MB, and the pool's pipe moves them at ~300 MB/s here (~19 ms a
flight, a fifth of the flight itself); shared memory costs one copy each way.
"""

from __future__ import annotations

import _posixshmem
import atexit
import dataclasses
import itertools
import mmap
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from quadctl.executor.tasks import run_task


def process_task(fn, shared, items, pack, prefix: str = "") -> tuple[Any, float]:
    """:func:`run_task` in a worker; flight results (unpacked) travel back through shared memory, in
    blocks named ``prefix`` and the result's index (:func:`task_prefix`)."""
    results, seconds = run_task(fn, shared, items, pack)
    if pack is None:
        results = [_to_shared(r, f"{prefix}{j}") for j, r in enumerate(results)]
    return results, seconds


#: The names of the blocks results travel in: ``psm_`` as Python's own, then quadctl's.
BLOCK_PREFIX = "psm_quadctl_"
_TASKS = itertools.count()


def task_prefix() -> str:
    """The name prefix of one task's result blocks, unique in this machine's /dev/shm: the parent
    knows every block a task can make, so it can free those of a task whose worker it stopped."""
    return f"{BLOCK_PREFIX}{os.getpid()}_{next(_TASKS)}_"


def _to_shared(result: Any, name: str) -> Any:
    from quadctl.result import _ARRAYS, FlightResult

    if not isinstance(result, FlightResult):
        return result
    import numpy as np

    arrays = [np.ascontiguousarray(getattr(result, field)) for field in _ARRAYS]
    block = _create_block(name, max(1, sum(a.nbytes for a in arrays)))
    layout, offset = [], 0
    try:
        for field, a in zip(_ARRAYS, arrays):
            block[offset : offset + a.nbytes] = memoryview(a).cast("B")
            layout.append((field, a.dtype.str, a.shape, offset))
            offset += a.nbytes
    finally:
        block.close()
    return _Shared(dataclasses.replace(result, **{field: None for field in _ARRAYS}), name, layout)


def _create_block(name: str, size: int) -> mmap.mmap:
    """A new shared-memory block, outside multiprocessing's resource tracker: a worker stopped between
    making a block and handing it over would leave the tracker a name to warn about at the parent's
    exit; the parent frees what its stopped tasks made itself (:func:`remove_blocks`)."""
    fd = _posixshmem.shm_open("/" + name, os.O_CREAT | os.O_EXCL | os.O_RDWR, mode=0o600)
    try:
        os.ftruncate(fd, size)
        return mmap.mmap(fd, size)
    finally:
        os.close(fd)


@dataclasses.dataclass(frozen=True)
class _Shared:
    """A flight result whose arrays wait in a shared-memory block."""

    result: Any
    name: str
    layout: list


def from_shared(item: Any) -> Any:
    """In the parent: a result with its arrays copied out of the worker's block, which is freed."""
    if not isinstance(item, _Shared):
        return item
    import numpy as np

    fd = _posixshmem.shm_open("/" + item.name, os.O_RDONLY, mode=0o600)
    try:
        block = mmap.mmap(fd, os.fstat(fd).st_size, prot=mmap.PROT_READ)
    finally:
        os.close(fd)
    try:
        arrays = {}
        for field, dtype, shape, offset in item.layout:
            kind = np.dtype(dtype)
            count = int(np.prod(shape, dtype=np.int64))
            arrays[field] = np.frombuffer(block, kind, count=count, offset=offset).reshape(shape).copy()
    finally:
        block.close()
        _posixshmem.shm_unlink("/" + item.name)
    return dataclasses.replace(item.result, **arrays)


def remove_blocks(prefix: str) -> None:
    """Free every block a task of ``prefix`` made and nobody took (its worker stopped, its result given up)."""
    folder = Path("/dev/shm")
    if not prefix or not folder.is_dir():
        return
    for path in folder.glob(f"{prefix}*"):
        try:
            _posixshmem.shm_unlink("/" + path.name)
        except FileNotFoundError:
            pass


def release(prefix: str, future) -> None:
    """A task's future done after its work was given up: its blocks freed, taken or not."""
    try:
        if not future.cancelled() and future.exception() is None:
            results, _ = future.result()
            if isinstance(results, list):
                for item in results:
                    from_shared(item)
    finally:
        remove_blocks(prefix)


def _init_worker(parent: int) -> None:
    """Workers leave Ctrl-C to the parent, which keeps what finished (no traceback per worker), end with
    their parent however it ends (SIGKILL included: Linux's parent-death signal), and load the flight
    path (imports, compiled kernels) once, before their first flight. SIGTERM keeps its default action,
    so the parent can stop a worker in the middle of a compiled flight."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with(parent)
    import quadctl.runner  # noqa: F401 - the flight path, loaded before the first task


def _die_with(parent: int) -> None:
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # no prctl: the parent's own clean-up still stops the workers
        return
    if os.getppid() != parent:  # the parent died before the request took hold
        os._exit(1)


_POOLS: dict[int, ProcessPoolExecutor] = {}


def pool(workers: int) -> ProcessPoolExecutor:
    """One pool per size for the life of the process: a second batch does not pay the workers' start-up
    and imports again (about half a second each, several flights' worth)."""
    found = _POOLS.get(workers)
    if found is None:
        found = _POOLS[workers] = ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(os.getpid(),))
    return found


def forget_pool(workers: int) -> None:
    """A pool whose worker died: the next work starts a new one."""
    _POOLS.pop(workers, None)


def stop_pool(workers: int) -> None:
    """Stop a pool's workers now, flights in progress included (SIGTERM, then SIGKILL after 1 s): what
    an interrupt needs, where ``shutdown`` would wait for the running flights to end."""
    found = _POOLS.pop(workers, None)
    if found is None:
        return
    processes = list(getattr(found, "_processes", {}).values())  # CPython's executor keeps them here (3.8-3.13)
    manager = getattr(found, "_executor_manager_thread", None)  # CPython 3.9-3.13; shutdown() forgets it
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    found.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 1.0
    for proc in processes:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            proc.kill()
            proc.join(1.0)
    # The executor's manager thread closes its wake-up pipe as it ends; exiting while it still runs races
    # concurrent.futures' exit hook writing to that pipe ("Exception ignored ... Bad file descriptor").
    if manager is not None and manager.is_alive():
        manager.join(5.0)
    if manager is not None and manager.is_alive():  # still closing (a loaded machine): the exit hook leaves its pipe alone
        import concurrent.futures.process as futures_process

        getattr(futures_process, "_threads_wakeups", {}).pop(manager, None)


def stop_all_pools() -> None:
    """Stop every pool's workers now (an interrupt that reached the command between two results)."""
    for workers in list(_POOLS):
        stop_pool(workers)


@atexit.register
def shutdown_pools() -> None:
    """Stop the cached worker processes (at exit, or to free them earlier)."""
    while _POOLS:
        _POOLS.popitem()[1].shutdown(wait=True, cancel_futures=True)


__all__ = ["forget_pool", "release", "remove_blocks", "task_prefix", "from_shared", "pool", "process_task", "shutdown_pools", "stop_all_pools", "stop_pool"]
