"""The :class:`Executor`: one scheduler chosen for a command's work, its workers bounded, its
interrupts handled, and the work's items run in tasks whose results come back as they finish."""

from __future__ import annotations

import functools
import logging
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from quadctl.bounds import check_workers, usable_cores
from quadctl.errors import require
from quadctl.executor.cluster import POLL_S, ClusterStart, client_of, connect_remote, shut_down
from quadctl.executor.stop import Stop, interruptible
from quadctl.executor.tasks import BATCH_SECONDS, BatchSizer, run_task

SCHEDULERS = ("serial", "threads", "processes", "local")  # or the address of a running cluster, "tcp://host:port"
THREAD_STOP_S = 5.0  # the longest wait for a thread to end its flight once told to stop
LOG = logging.getLogger("quadctl")
_WHAT = {
    "serial": "in this thread, one after the other",
    "threads": "on threads of this process (a compiled flight's loop runs without the GIL)",
    "processes": "on worker processes of this machine",
    "local": "on a dask LocalCluster of one-thread worker processes, started for this work",
    "remote": "on the running dask cluster at {address}",
}


def scheduler_kind(scheduler: object) -> str:
    """ "serial", "threads", "processes", "local" or "remote" (an address must name a protocol dask
    knows and a host:port)."""
    if scheduler in SCHEDULERS:
        return str(scheduler)
    expected = '"serial", "threads", "processes", "local" or an address such as "tcp://host:8786"'
    require(isinstance(scheduler, str) and "://" in scheduler, "scheduler", expected, scheduler)
    from quadctl.extras import require_extra

    require_extra("distributed", "cluster", f"--scheduler {scheduler}")
    from distributed.comm.registry import backends

    protocol, _, rest = str(scheduler).partition("://")
    known = sorted(name for name in backends if name != "inproc")
    require(protocol in known, "scheduler", f"an address of protocol {', '.join(known)} (e.g. tcp://host:8786)", scheduler)
    host, _, port = rest.rpartition(":")
    require(bool(host) and port.isdigit() and 0 < int(port) < 65536, "scheduler", f"{protocol}://HOST:PORT with a port in 1..65535", scheduler)
    return "remote"


class Executor:
    """Where a command's flights fly. ``scheduler`` (:data:`SCHEDULERS` or "tcp://host:port"; None:
    ``default``), ``workers`` (threads or processes; None: one per usable core; bounded by
    :func:`quadctl.bounds.check_workers`, refused as ``parameter``). Used as a context: SIGINT and
    SIGTERM inside it stop the work (:mod:`quadctl.executor.stop`), a running cluster that does not
    answer within 5 s is refused on entry, and whatever it started is stopped on exit.

    ``warm``: what a LocalCluster's fork server flies once before forking its workers (a
    :func:`quadctl.montecarlo.warm.warm_spec`, or a function giving one when a cluster starts). :attr:`info` says which scheduler flies and why.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, *, default: str = "threads", parameter: str = "workers",
                 warm: str | Callable[[], str] = "") -> None:  # fmt: skip
        self.scheduler = default if scheduler is None else scheduler
        self.kind = scheduler_kind(self.scheduler)
        self.n_workers = check_workers(workers, parameter)
        if self.kind == "local":  # the threads, processes and serial schedulers need no dask (an address checked it already)
            from quadctl.extras import require_extra

            require_extra("distributed", "cluster", f"--scheduler {self.scheduler}")
        self.reason = "the default" if scheduler in (None, default) else "asked for"
        self.warm = warm
        self.stop = Stop()
        self._signals = None
        self._client = None
        self._start: ClusterStart | None = None

    # --- the context -------------------------------------------------------------------------------
    def __enter__(self) -> Executor:
        self._signals = interruptible()
        self.stop = self._signals.__enter__()
        self.stop.deferring = True  # raised where the work waits for flights (batches), not in the command's other work
        try:
            if self.kind == "remote":
                self._client = connect_remote(self.scheduler)
        except BaseException as exc:
            self._signals.__exit__(type(exc), exc, exc.__traceback__)
            raise
        return self

    def __exit__(self, *exc: Any) -> None:
        signalled = self.stop.signum is not None
        try:
            # an interrupt kills the flights in progress; an error or an early close lets them end
            self.close(hurry=signalled or (exc[0] is not None and issubclass(exc[0], KeyboardInterrupt)))
        finally:
            if self._signals is not None:
                self._signals.__exit__(*exc)
                self._signals = None
        if signalled and exc[0] is None:  # a signal deferred through the command's own work ends it now
            self.stop.check()

    def close(self, *, hurry: bool = False, running: Sequence[Any] = ()) -> None:
        """Stop what this executor started (``hurry``: after an error or a signal, killing the flights
        in progress; ``running``: a cluster's futures still flying, cancelled); a running cluster's
        client is closed, the cluster left running."""
        client, self._client = self._client, None
        if client is not None and hurry:  # its event loop's complaints are about the cancelled work
            from quadctl.executor.stop import quiet_cluster_logs

            quiet_cluster_logs()
        if client is not None:
            if self.kind == "local" or running:
                shut_down(client, list(running), ours=self.kind == "local", hurry=hurry)
            if self.kind != "local":
                try:
                    client.close(timeout=2)
                except Exception:  # a lost scheduler: nothing left to tell
                    pass
        start, self._start = self._start, None
        if start is not None:
            start.cancel(hurry=hurry)
        if hurry and self.kind == "processes":
            from quadctl.executor.processes import stop_pool

            stop_pool(self.workers)

    # --- what flies --------------------------------------------------------------------------------
    @property
    def workers(self) -> int:
        """The flights flying at once."""
        if self.kind == "serial":
            return 1
        if self._client is not None:
            return max(1, sum(w.get("nthreads", 1) for w in self._client.scheduler_info()["workers"].values()))
        return self.n_workers or usable_cores()

    @property
    def info(self) -> dict[str, Any]:
        """The scheduler flying the work, its workers, where they fly and why it was chosen."""
        return {"scheduler": self.kind, "address": self.scheduler if self.kind == "remote" else None, "workers": self.workers,
                "where": _WHAT[self.kind].format(address=self.scheduler), "reason": self.reason}  # fmt: skip

    def start(self) -> None:
        """Begin starting a LocalCluster in the background (the caller sets up meanwhile); a no-op for
        the other schedulers."""
        if self.kind == "local" and self._start is None and self._client is None:
            warm = self.warm() if callable(self.warm) else self.warm
            self._start = ClusterStart(self.n_workers or usable_cores(), warm)

    def require_compiled(self, whole_flight: Callable[[], bool], what: str) -> None:
        """On threads: ``whole_flight()`` flies a short flight of each kind the work holds (loading or
        compiling its kernels, signals deferred meanwhile) and says whether each ran as one compiled
        loop. A loop left in Python holds the GIL, so threads would fly one at a time: the work moves
        to processes, with a warning naming ``what``."""
        if self.kind != "threads":
            return
        with self.stop.deferred():  # a signal waits for the kernel to be loaded (or compiled: seconds, once)
            whole = whole_flight()
        if not whole:
            LOG.warning(f"{what}: some flights run their loop in Python (quadctl fly says why), which holds the GIL; flying on worker processes instead")
            self.kind, self.reason = "processes", "some flights keep a loop in Python, which holds the GIL: processes instead of threads"

    # --- running the work --------------------------------------------------------------------------
    def map(self, fn: Callable, items: Sequence[Any], **options: Any) -> list[Any]:
        """Every item's result, in the order of ``items`` (options of :meth:`batches`)."""
        out: list[Any] = [None] * len(items)
        for indices, results in self.batches(fn, items, **options):
            for i, r in zip(indices, results):
                out[i] = r
        return out

    def imap(self, fn: Callable, items: Sequence[Any], **options: Any) -> Iterator[tuple[int, Any]]:
        """``(index, result)`` as each finishes (options of :meth:`batches`, without ``pack``)."""
        for indices, results in self.batches(fn, items, **options):
            yield from zip(indices, results)

    def batches(
        self,
        fn: Callable,
        items: Sequence[Any],
        *,
        shared: Any = None,
        pack: Callable | None = None,
        lost: Callable | None = None,
        order: Sequence[int] | None = None,
        batch_seconds: float | None = BATCH_SECONDS,
        meanwhile: Callable[[], Any] | None = None,
    ) -> Iterator[tuple[list[int], Any]]:
        """Run ``fn(shared, item)`` (``fn(item)`` when ``shared`` is None) for every item; yield
        ``(indices, results)`` per finished task, in the order tasks finish. The numbers do not
        depend on the scheduler: each item's result is a function of the item (and ``shared``) alone.

        ``fn``, ``shared`` and ``pack`` must pickle for processes and Dask (module-level functions).
        ``shared`` travels to each Dask worker once. ``pack(results)`` turns a task's results into
        what is yielded, where the task ran (a sweep's rows into one table). ``lost(item, exc)``:
        the result of an item whose Dask task failed (a worker killed twice); without it the error
        is raised. ``order``: the item indices in the order to start them (longest first keeps the
        last task short). ``batch_seconds``: a task holds about that much work once item times are
        known (:class:`~quadctl.executor.tasks.BatchSizer`); None, one item a task. ``meanwhile``:
        run in this thread once the workers fly (signals deferred: an import cut short crashes).

        SIGINT / SIGTERM: the workers stop (threads within a few hundred control steps, processes
        and a LocalCluster killed), the tasks finished by then are yielded, and the interrupt is
        raised. Closing the generator early drops the tasks not started."""
        todo = list(range(len(items))) if order is None else list(order)
        if not todo:
            return
        kind = self.kind
        if kind == "processes" and len(todo) == 1:
            kind = "serial"  # no pool to start for one flight
        run = {"serial": self._serial, "threads": self._threads, "processes": self._processes}.get(kind, self._dask)
        self.stop.check()
        before, self.stop.deferring = self.stop.deferring, False  # while flights fly a signal stops them at once
        try:
            yield from run(fn, items, todo, shared, pack, lost, batch_seconds, meanwhile)
        finally:
            self.stop.deferring = before

    def _serial(self, fn, items, todo, shared, pack, lost, batch_seconds, meanwhile) -> Iterator[tuple[list[int], Any]]:
        """In this thread; a task's worth of results yielded about every ``batch_seconds``, and those
        finished before an interrupt yielded before it propagates."""
        done: list[int] = []
        results: list[Any] = []
        began = time.perf_counter()
        try:
            for i in todo:
                self.stop.check()
                results.extend(run_task(fn, shared, [items[i]], None)[0])
                done.append(i)
                if batch_seconds is None or time.perf_counter() - began >= batch_seconds:
                    out = (done, pack(results) if pack is not None else results)
                    done, results, began = [], [], time.perf_counter()
                    yield out
        except KeyboardInterrupt:
            if done:
                yield done, pack(results) if pack is not None else results
            raise
        if done:
            yield done, pack(results) if pack is not None else results

    def _threads(self, fn, items, todo, shared, pack, lost, batch_seconds, meanwhile) -> Iterator[tuple[list[int], Any]]:
        """On :attr:`workers` threads: each flight's compiled loop runs without the GIL (``nogil``), so
        the threads fly at once, with no worker processes to start, warm or feed. Each thread takes a
        task at a time (:class:`BatchSizer`); this thread yields each as it arrives. On a signal the
        threads stop before their next item, and the flights in progress end within a few hundred
        control steps (:func:`quadctl.flight.loop.stopping`), so no thread is left flying."""
        import numpy as np

        from quadctl.flight.loop import FlightStopped, stopping

        pending, lock, halt, done = deque(todo), threading.Lock(), threading.Event(), queue.SimpleQueue()
        flag = np.zeros(1)  # set: every flight of this work in progress stops
        sizer = BatchSizer(self.workers, batch_seconds)

        def work() -> None:
            try:
                with stopping(flag):
                    while not halt.is_set():
                        with lock:
                            chunk = [pending.popleft() for _ in range(sizer.next(len(pending)))] if pending else []
                        if not chunk:
                            return
                        results, seconds = run_task(fn, shared, [items[i] for i in chunk], pack)
                        with lock:
                            sizer.observe(len(chunk), seconds)
                        done.put((chunk, results))
            except FlightStopped:
                pass
            except BaseException as exc:  # handed to this thread, which raises it
                done.put(exc)
            finally:
                done.put(None)

        threads = [threading.Thread(target=work, name=f"quadctl-flights-{k}", daemon=True) for k in range(min(self.workers, len(todo)))]
        for t in threads:
            t.start()
        running = len(threads)
        late: list = []
        try:
            if meanwhile is not None:
                with self.stop.deferred():
                    meanwhile()
            while running:
                self.stop.check()
                try:
                    item = done.get(timeout=POLL_S)
                except queue.Empty:
                    continue
                if item is None:
                    running -= 1
                elif isinstance(item, BaseException):
                    raise item
                else:
                    yield item
        except KeyboardInterrupt:
            late = _stop_threads(threads, halt, flag, done)
            yield from late  # tasks that finished while the threads were stopping are kept too
            raise
        finally:
            if not late:
                _stop_threads(threads, halt, flag, done)

    def _processes(self, fn, items, todo, shared, pack, lost, batch_seconds, meanwhile) -> Iterator[tuple[list[int], Any]]:
        """On a pool of :attr:`workers` processes (:mod:`quadctl.executor.processes`). A worker that
        dies (killed, out of memory) breaks the pool, and every task running then fails with it:
        with ``lost``, a new pool flies each of those once more, alone, so a task that breaks the pool
        again is the one that kills its worker and gives ``lost`` results; the others are flown."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        from quadctl.executor.processes import forget_pool, from_shared, pool, process_task, release, remove_blocks, stop_pool, task_prefix

        workers = self.workers
        executor = pool(workers)
        sizer = BatchSizer(workers, batch_seconds)
        pending, running, suspects = deque(todo), {}, deque()
        alone: list[int] | None = None  # the suspect task flying by itself
        ahead = 2 * workers if batch_seconds is not None else len(todo)  # one-flight tasks: all queued at once, in order

        def unpacked(results):
            return results if pack is not None else [from_shared(r) for r in results]

        prefixes: dict[Any, str] = {}  # each task's result blocks (quadctl.executor.processes.task_prefix)

        def submit(chunk: list[int]) -> None:
            prefix = task_prefix()
            future = executor.submit(process_task, fn, shared, [items[i] for i in chunk], pack, prefix)
            running[future], prefixes[future] = chunk, prefix

        try:
            while pending or running or suspects:
                if suspects and not running:
                    alone = suspects.popleft()
                    submit(alone)
                while not suspects and pending and len(running) < ahead:
                    submit([pending.popleft() for _ in range(sizer.next(len(pending)))])
                if meanwhile is not None:
                    with self.stop.deferred():
                        meanwhile()
                    meanwhile = None
                self.stop.check()
                # deferred: concurrent.futures.wait takes every future's lock in a loop, and an interrupt
                # raised between two of them leaves the first held, so the pool's manager thread blocks
                # on it for ever when it cancels them and the process hangs at exit. The signal is acted
                # on when the wait returns (within POLL_S).
                with self.stop.deferred():
                    finished, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: running[f][0]):  # same-moment finishes in item order
                    try:
                        results, seconds = future.result()
                    except BrokenProcessPool as exc:
                        if lost is None:
                            raise
                        forget_pool(workers)  # a worker died: a new pool for the rest
                        executor = pool(workers)
                        for other in sorted(running, key=lambda f: running[f][0]):
                            chunk = running.pop(other)
                            if other.done() and not other.cancelled() and other.exception() is None:  # finished before the break
                                yield chunk, unpacked(other.result()[0])
                                continue
                            remove_blocks(prefixes[other])  # broken with the pool: what its worker made is freed
                            if chunk is alone:
                                yield chunk, self._lost(lost, items, chunk, pack, exc)
                            else:
                                suspects.append(chunk)
                        alone = None
                        break
                    chunk = running.pop(future)
                    if chunk is alone:
                        alone = None
                    sizer.observe(len(chunk), seconds)
                    yield chunk, unpacked(results)
        except BrokenProcessPool:
            forget_pool(workers)  # a worker died: the next work starts a new pool
            raise
        except KeyboardInterrupt:  # no worker is left running; the tasks done by then are kept
            stop_pool(workers)
            finished = [f for f in running if f.done() and not f.cancelled() and f.exception() is None]
            late = [(running.pop(f), f.result()[0]) for f in sorted(finished, key=lambda f: running[f][0])]
            for future in running:  # stopped mid-task: what their workers made is freed here, taken or not
                remove_blocks(prefixes[future])
            for chunk, results in late:
                yield chunk, unpacked(results)
            raise
        finally:  # closed early or interrupted: tasks not started are dropped, blocks of the others freed
            for future in running:
                future.cancel()
                future.add_done_callback(functools.partial(release, prefixes[future]))  # now if done, else when its flight ends

    @staticmethod
    def _lost(lost: Callable, items: Sequence[Any], chunk: list[int], pack: Callable | None, exc: BaseException) -> Any:
        """The results of a task whose worker was lost (``lost(item, exc)`` each), packed as a task's."""
        results = [lost(items[i], exc) for i in chunk]
        return pack(results) if pack is not None else results

    def _dask(self, fn, items, todo, shared, pack, lost, batch_seconds, meanwhile) -> Iterator[tuple[list[int], Any]]:
        """Two tasks per worker thread in flight, each yielded as it completes; on an error or a
        signal, the tasks left are cancelled (a running cluster) or the LocalCluster stopped."""
        from distributed import wait

        self.start()
        if self._client is None:
            self._client = client_of(self._start.wait(self.stop))
        client = self._client
        running: dict[Any, list[int]] = {}
        try:
            self.stop.check()
            sizer = BatchSizer(self.workers, batch_seconds)
            if shared is not None:
                shared = client.scatter(shared, broadcast=True, hash=False)  # sent once to each worker
            pending = deque(todo)
            if meanwhile is not None:
                with self.stop.deferred():
                    meanwhile()
            while pending or running:
                while pending and len(running) < 2 * sizer.slots:
                    chunk = [pending.popleft() for _ in range(sizer.next(len(pending)))]
                    running[client.submit(run_task, fn, shared, [items[i] for i in chunk], pack, pure=False, retries=1)] = chunk
                self.stop.check()
                try:
                    finished, _ = wait(list(running), timeout=POLL_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                for future in finished:
                    chunk = running.pop(future)
                    try:
                        results, seconds = future.result()
                    except Exception as exc:  # e.g. a worker killed twice
                        if lost is None:
                            raise
                        results, seconds = self._lost(lost, items, chunk, pack, exc), math.nan
                    sizer.observe(len(chunk), seconds)
                    future.release()
                    yield chunk, results
                self.stop.check()
        except GeneratorExit:  # closed early: the tasks left are not wanted
            if running:
                try:
                    client.cancel(list(running))
                except Exception:  # a lost scheduler: nothing left to cancel
                    pass
            raise
        except BaseException:
            self.close(hurry=True, running=list(running))
            raise


def _stop_threads(threads: list[threading.Thread], halt: threading.Event, flag, done: queue.SimpleQueue) -> list:
    """Tell the threads to stop, wait for them (each ends within a few hundred control steps of the
    flight it is in) and return the tasks they finished meanwhile."""
    halt.set()
    flag[0] = 1.0
    for t in threads:
        t.join(timeout=THREAD_STOP_S)
    late = []
    while True:
        try:
            item = done.get_nowait()
        except queue.Empty:
            return late
        if isinstance(item, tuple):
            late.append(item)


__all__ = ["SCHEDULERS", "Executor", "scheduler_kind"]
