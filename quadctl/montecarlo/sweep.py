"""Fly (controller, sample id) pairs on threads of this process (the default: compiled flights release
the GIL), on dask.distributed (a LocalCluster, or a cluster at tcp://...) or serially, many flights per
task; record each finished batch at once; resume an interrupted sweep.

Signals: SIGINT and SIGTERM set a flag and interrupt the main thread; the sweep stops submitting,
keeps every batch that arrived (each is on disk already), stops the workers it started (killed: their
flights in progress are not waited for) and raises :class:`SweepInterrupted` within about a second.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from quadctl.errors import ConfigError, require
from quadctl.interrupts import Terminated
from quadctl.montecarlo.sampling import Perturbations, check_fly_options, index
from quadctl.montecarlo.store import Key, SweepDirectory
from quadctl.montecarlo.table import SweepJob, error_row, fly_batch, rows_table

SCHEDULERS = ("threads", "local", "serial")  # or an address "tcp://host:port"
MAX_FLIGHTS = 2_000_000  # the table of a sweep is held in memory: ~1 kB a flight
WORKERS_PER_CORE = 4  # LocalCluster workers beyond the cores only add memory (~150 MB each) and wait
CONNECT_TIMEOUT_S = 5.0  # a tcp:// scheduler that does not answer by then is refused
LOG = logging.getLogger("quadctl")
BATCH_SECONDS = 0.5  # the work of one task once flight times are known: amortises the per-task cost
THREAD_STOP_S = 5.0  # the longest wait for a sweep's thread to end its flight once told to stop
POLL_S = 0.2  # how often the client looks at the signal flag while it waits for results


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by SIGINT or SIGTERM: ``kept`` finished flights are in ``out_dir``."""

    def __init__(self, signum: int, kept: int, out_dir: Path | None) -> None:
        self.signum, self.kept, self.out_dir = signum, kept, out_dir
        super().__init__(f"{signal.Signals(signum).name}: {kept} finished flight(s) kept" + (f" in {out_dir}" if out_dir else ""))


def run_montecarlo(
    controllers: str | Sequence[str],
    scenario: Any = "1",
    runs: int = 100,
    seed: int = 0,
    perturbations: Perturbations | None = None,
    *,
    scheduler: str | None = None,
    out_dir: str | Path | None = None,
    resume: bool | None = None,
    progress: bool = True,
    n_workers: int | None = None,
    sample_ids: Iterable[int] | None = None,
    **fly_options: Any,
):
    """Fly every controller on samples ``0 .. runs-1`` (or ``sample_ids``) and return the table.

    ``controllers``: registered names (a list, or one comma-separated string). ``scheduler``: None
    or "threads" flies on ``n_workers`` threads of this process (default: every usable core): a
    flight's compiled loop releases the GIL, so they fly at once with nothing to start (a sweep whose
    flights run a Python loop, which holds the GIL, goes to a LocalCluster instead, with a warning);
    "local" starts a dask LocalCluster of ``n_workers`` processes, one thread each, and stops it at the end; "tcp://host:8786" connects to a running scheduler
    (the workers must have quadctl installed; the cluster is left running for the next sweep);
    "serial" flies in this process, no dask.
    ``out_dir``: each finished batch of flights is written there at once (parts/*.parquet);
    ``resume`` (default: True when ``out_dir`` holds a sweep) keeps the flights already there with
    status ok or diverged (errors are flown again). The directory records everything that defines
    its flights (quadctl.montecarlo.fingerprint) and is locked while the sweep runs: a sweep defined
    otherwise, a directory in use, or a non-empty directory that is not a sweep is refused;
    ``resume=False`` deletes the sweep's own files of the earlier sweep first. The final table
    (sorted by controller, sample_id) is written as results.parquet and results.csv. ``fly_options``
    (plant, start, physics_dt, control_dt, gains, limits, faults, ...) go to every
    :func:`quadctl.runner.fly`.

    SIGINT / SIGTERM (in the main thread) raise :class:`SweepInterrupted` once the workers are
    stopped; the flights finished before it stay in ``out_dir``.
    """
    from quadctl.controllers.base import controller_entry
    from quadctl.scenarios import get_scenario

    p = Perturbations() if perturbations is None else perturbations
    require(isinstance(p, Perturbations), "perturbations", "a Perturbations", p)
    names = _controller_list(controllers)
    for name in names:
        controller_entry(name)  # an unknown name fails now, not 500 times
    loaded = get_scenario(scenario)  # a file is read once, here
    seed = index("seed", seed)
    if sample_ids is None:
        runs = index("runs", runs)
        require(runs >= 1, "runs", ">= 1", runs)
        ids: Sequence[int] = range(runs)
    else:
        ids = sorted({index("sample_id", i) for i in sample_ids})
        require(len(ids) >= 1, "sample_ids", "at least one sample id", ids)
    flights = len(ids) * len(names)
    require(flights <= MAX_FLIGHTS, "flights (runs x controllers)", f"<= {MAX_FLIGHTS:,} in one sweep (its table is held in memory)", flights)
    check_fly_options(fly_options)
    mode = _scheduler_mode(scheduler)
    if n_workers is not None:
        limit = WORKERS_PER_CORE * usable_cores()
        require(isinstance(n_workers, int) and not isinstance(n_workers, bool) and n_workers >= 1, "n_workers", "an integer >= 1", n_workers)
        require(n_workers <= limit, "n_workers", f"<= {limit} ({WORKERS_PER_CORE} x the {usable_cores()} usable cores; flights are CPU-bound)", n_workers)

    with _signals_interrupt() as stop:  # from here on a signal ends the sweep in order
        progress_bar: list[_Progress] = []
        try:
            return _sweep(names, scenario, loaded, ids, seed, p, fly_options, mode, scheduler, n_workers, out_dir, resume, progress, stop, progress_bar)
        except BaseException as exc:
            # After the signal any error is the interrupt: its KeyboardInterrupt may have turned into
            # another on its way up (Python wraps one raised in a class body's __set_name__ as a
            # RuntimeError: an import cut short, e.g. importlib.metadata's EntryPoint as the cluster starts).
            if not isinstance(exc, KeyboardInterrupt) and (stop.signum is None or not isinstance(exc, Exception)):
                raise
            kept = progress_bar[0].n if progress_bar else 0
            # no signum: the command's own handler raised it (quadctl.interrupts), before this one was in place
            signum = stop.signum or (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)
            raise SweepInterrupted(signum, kept, Path(out_dir) if out_dir is not None else None) from None


def _sweep(names, scenario, loaded, ids, seed, p, fly_options, mode, scheduler, n_workers, out_dir, resume, progress, stop: _Stop, progress_bar: list):
    from quadctl.montecarlo.fingerprint import controller_record, sweep_definition

    remote = _connect_remote(scheduler) if mode == "remote" else None  # a scheduler that does not answer: refused now
    starting = None
    store = None
    done: dict[Key, dict[str, Any]] = {}
    try:
        if out_dir is not None:
            definition = sweep_definition(scenario, loaded, seed, p, fly_options)
            store = SweepDirectory(out_dir, definition, {c: controller_record(c, fly_options) for c in names})
            has_sweep = (Path(out_dir) / "sweep.json").exists()
            done = store.open(resume=has_sweep if resume is None else bool(resume))
        wanted = [(c, i) for i in ids for c in names]  # by sample id first: a partial sweep stays paired
        kept = {k: done[k] for k in wanted if k in done and done[k]["status"] in ("ok", "diverged")}
        todo = [k for k in wanted if k not in kept]
        job = SweepJob(loaded, p, seed, dict(fly_options), scenario if isinstance(scenario, str) else None)
        batches: list[Any] = [rows_table(kept.values())] if kept else []
        if todo and mode == "local":  # starts while the progress bar and the rest are set up
            starting = _start_local(n_workers, names, job)
        bar = _Progress(len(wanted), initial=len(kept), failures=sum(r["status"] != "ok" for r in kept.values()), enabled=progress)
        progress_bar.append(bar)

        def record(table) -> None:
            if store is not None:
                store.write_batch(table)
            batches.append(table)
            statuses = table.column("status").to_pylist()
            bar.update(len(statuses), failed=sum(s != "ok" for s in statuses))

        try:
            if todo and mode == "threads" and not _threads_fly(names, job, stop):  # a loop in Python holds the GIL: processes
                LOG.warning("some flights of this sweep run their loop in Python (quadctl fly says why); flying on worker processes")
                mode, starting = "local", _start_local(n_workers, names, job)
            if todo and mode == "serial":
                _run_serial(todo, job, record, stop)
            elif todo and mode == "threads":
                _run_threads(todo, job, n_workers or usable_cores(), record, stop)
            elif todo:
                _run_dask(todo, job, remote=remote, starting=starting, record=record, stop=stop)
        finally:
            bar.close()
        df = _final_table(batches, wanted)
        if store is not None:
            store.write_results(df)
            # every flight on disk stays, wanted this time or not (a sweep resumed with fewer runs keeps the others)
            store.compact([rows_table(done.values()), *batches[1 if kept else 0 :]])
        return df
    finally:
        if starting is not None:
            starting.cancel()  # not needed (nothing to fly, or refused), or already stopped: a no-op
        if store is not None:
            store.close()
        if remote is not None:
            with contextlib.suppress(Exception):
                remote.close(timeout=2)


def _final_table(batches: list[Any], wanted: list[Key]):
    """One row per wanted pair: of several rows of a pair (a resumed error flown again), the last."""
    import pandas as pd
    import pyarrow as pa

    from quadctl.montecarlo.table import arrow_schema, typed_frame

    table = pa.concat_tables(batches) if batches else arrow_schema().empty_table()
    df = table.to_pandas()
    df = df.drop_duplicates(["controller", "sample_id"], keep="last")
    want = pd.DataFrame(wanted, columns=["controller", "sample_id"]).astype({"controller": df["controller"].dtype, "sample_id": "int64"})
    df = want.merge(df, on=["controller", "sample_id"], how="left", validate="one_to_one")
    require(len(df) == len(wanted) and not df["status"].isna().any(), "sweep table", "one row per flight", f"{len(df)} rows for {len(wanted)} flights")
    return typed_frame(df)


def _controller_list(controllers: str | Sequence[str]) -> list[str]:
    if isinstance(controllers, str):
        controllers = controllers.split(",")
    names = [str(c).strip() for c in controllers if str(c).strip()]
    require(len(names) >= 1, "controllers", "at least one controller name", controllers)
    return list(dict.fromkeys(names))


def _scheduler_mode(scheduler: str | None) -> str:
    """"threads", "local", "serial" or "remote"; an address must name a protocol dask knows and a host:port."""
    if scheduler is None or scheduler == "threads":
        return "threads"
    if scheduler in ("local", "serial"):
        return scheduler
    expected = '"threads", "local", "serial" or an address such as "tcp://host:8786"'
    require(isinstance(scheduler, str) and "://" in scheduler, "scheduler", expected, scheduler)
    from distributed.comm.registry import backends

    protocol, _, rest = scheduler.partition("://")
    known = sorted(name for name in backends if name != "inproc")
    require(protocol in known, "scheduler", f"an address of protocol {', '.join(known)} (e.g. tcp://host:8786)", scheduler)
    host, _, port = rest.rpartition(":")
    require(bool(host) and port.isdigit() and 0 < int(port) < 65536, "scheduler", f"{protocol}://HOST:PORT with a port in 1..65535", scheduler)
    return "remote"


# --- execution -----------------------------------------------------------------------------------------
class _Stop:
    signum: int | None = None
    deferring: bool = False  # the signal only sets the flag: the code running must not be cut mid-way

    def check(self) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def deferred(self):
        """A block a signal does not interrupt (it is acted on when the block ends): numba loading or
        compiling a kernel, cut mid-way, leaves LLVM's state half-built, and the process crashes at exit."""
        self.deferring = True
        try:
            yield
        finally:
            self.deferring = False
        self.check()


@contextlib.contextmanager
def _signals_interrupt():
    """SIGINT and SIGTERM: remember the signal and raise KeyboardInterrupt in the main thread (the
    first one only: the clean-up after it is not interrupted). The flag stays set even where the
    exception is swallowed (a garbage-collection callback, a __del__): the waiting loops check it."""
    stop = _Stop()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        if stop.signum is None:
            stop.signum = signum
            if not stop.deferring:
                raise KeyboardInterrupt

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _run_serial(todo: list[Key], job: SweepJob, record: Callable, stop: _Stop) -> None:
    """In this process; a part about every :data:`BATCH_SECONDS`, and the flights finished before
    an interruption written before it propagates."""
    from quadctl.montecarlo import table

    buffer: list[dict[str, Any]] = []
    written = time.perf_counter()
    try:
        for c, i in todo:
            stop.check()
            buffer.append(table.flight_row(c, job.scenario, job.perturbations, job.seed, i, job.fly_options))
            if time.perf_counter() - written >= BATCH_SECONDS:
                record(rows_table(buffer))
                buffer, written = [], time.perf_counter()
    finally:
        if buffer:
            record(rows_table(buffer))


def _start_local(n_workers: int | None, names: list[str], job: SweepJob) -> _ClusterStart:
    """A LocalCluster starting in the background, its fork server warmed with the sweep's flights
    (quadctl.montecarlo.warm imports dask: only a sweep on processes imports it)."""
    from quadctl.montecarlo.warm import warm_spec

    return _ClusterStart(n_workers or usable_cores(), warm_spec(names, job.scenario_argument, job.perturbations, job.seed, job.fly_options))


def _threads_fly(names: list[str], job: SweepJob, stop: _Stop) -> bool:
    """Fly a 0.2 s flight of sample 0 of each controller here (its compiled step loaded, or compiled,
    before any thread flies); whether every one ran as one compiled loop, which releases the GIL."""
    from quadctl.montecarlo.table import warm_flight

    whole = True
    for name in names:
        with stop.deferred():  # a signal waits for the kernel to be loaded (or compiled: seconds, once)
            whole &= warm_flight(name, job)
    return whole


def _run_threads(todo: list[Key], job: SweepJob, workers: int, record: Callable, stop: _Stop) -> None:
    """Fly on ``workers`` threads of this process: each flight's compiled loop runs without the GIL
    (``nogil``), so the threads fly at once, with no worker processes to start, warm or feed. A thread
    takes about :data:`BATCH_SECONDS` of flights at a time (:class:`_BatchSizer`); this thread records
    each batch as it arrives. On a signal the threads stop before their next flight; a batch finished
    by then is recorded, and the flights in progress end within a few hundred control steps
    (:func:`quadctl.flight.loop.stopping`), so no thread is left flying when the process exits."""
    import queue

    import numpy as np

    from quadctl.flight.loop import FlightStopped, stopping
    from quadctl.montecarlo.table import flight_row

    pending, lock, halt, done = deque(todo), threading.Lock(), threading.Event(), queue.SimpleQueue()
    flag = np.zeros(1)  # set: every flight of this sweep in progress stops
    sizer = _BatchSizer(workers)

    def fly_batches() -> None:
        try:
            with stopping(flag):
                _fly_batches()
        except FlightStopped:
            pass
        except BaseException as exc:  # noqa: BLE001  flight_row never raises for a flight: anything else ends the sweep
            done.put(exc)
        finally:
            done.put(None)

    def _fly_batches() -> None:
        while not halt.is_set():
            with lock:
                chunk = [pending.popleft() for _ in range(sizer.next(len(pending)))] if pending else []
            if not chunk:
                return
            rows = []
            for c, i in chunk:
                if halt.is_set():
                    break
                rows.append(flight_row(c, job.scenario, job.perturbations, job.seed, i, job.fly_options))
            done.put(rows)

    threads = [threading.Thread(target=fly_batches, name=f"quadctl-flights-{k}", daemon=True) for k in range(min(workers, len(todo)))]
    for t in threads:
        t.start()
    running = len(threads)
    try:
        with stop.deferred():  # an import cut by a signal leaves its extension modules half-built: a crash at exit
            import pandas  # noqa: F401  the final table's, imported while the threads fly without the GIL (half a second)
            import pyarrow  # noqa: F401  each batch's table
        while running:
            stop.check()
            try:
                item = done.get(timeout=POLL_S)
            except queue.Empty:
                continue
            if item is None:
                running -= 1
            elif isinstance(item, BaseException):
                raise item
            elif item:
                table = rows_table(item)
                with lock:
                    sizer.observe(table)
                record(table)
    finally:
        halt.set()
        flag[0] = 1.0
        for t in threads:  # each ends within STOP_EVERY control steps of the flight it is in
            t.join(timeout=THREAD_STOP_S)
        while True:  # batches that finished while this thread was stopping are kept too
            try:
                item = done.get_nowait()
            except queue.Empty:
                break
            if isinstance(item, list) and item:
                record(rows_table(item))


def _run_dask(todo: list[Key], job: SweepJob, *, remote, starting: _ClusterStart | None, record: Callable, stop: _Stop) -> None:
    """Keep two batches per worker thread in flight, record each as it completes; on any exit cancel
    what is left (on ``remote``, a client of a running cluster) or stop the LocalCluster ``starting``."""
    from distributed import wait

    client = remote if remote is not None else _client_of(starting.wait(stop))
    running: dict[Any, list[Key]] = {}
    try:
        stop.check()
        slots = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
        shared = client.scatter(job, broadcast=True, hash=False)  # sent once to each worker
        sizer = _BatchSizer(slots)
        pending = deque(todo)
        while pending or running:
            while pending and len(running) < 2 * slots:
                chunk = [pending.popleft() for _ in range(sizer.next(len(pending)))]
                running[client.submit(fly_batch, shared, chunk, pure=False, retries=1)] = chunk
            stop.check()
            try:
                finished, _ = wait(list(running), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            for fut in finished:
                chunk = running.pop(fut)
                try:
                    table = fut.result()
                except Exception as exc:  # noqa: BLE001  e.g. a worker killed twice: the sweep goes on
                    table = rows_table(error_row(c, job.scenario, job.seed, i, f"{type(exc).__name__}: {exc}") for c, i in chunk)
                sizer.observe(table)
                record(table)
                fut.release()
            stop.check()
    except BaseException:
        _shut_down(client, list(running), ours=remote is None, hurry=True)
        if starting is not None:
            starting.cancel(hurry=True)
        raise
    _shut_down(client, [], ours=remote is None, hurry=False)
    if starting is not None:
        starting.cancel()


class _BatchSizer:
    """Flights per task: a few until flight times are known, then about :data:`BATCH_SECONDS` of
    work, and never more than an even share of what is left (so no worker idles at the end)."""

    def __init__(self, slots: int) -> None:
        self.slots, self.flights, self.seconds = slots, 0, 0.0

    def observe(self, table) -> None:
        walls = [w for w in table.column("wall_s").to_pylist() if w is not None and math.isfinite(w)]
        self.flights += len(walls)
        self.seconds += sum(walls)

    def next(self, remaining: int) -> int:
        size = 2 if not self.flights else round(BATCH_SECONDS / max(self.seconds / self.flights, 1e-4))
        share = math.ceil(remaining / (2 * self.slots))
        return max(1, min(size, share, 256, remaining))


def _connect_remote(scheduler: str):
    """A client of the running scheduler at ``scheduler``, or a ConfigError within CONNECT_TIMEOUT_S."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"scheduler {scheduler!r} did not answer within {CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}); is it running?") from None


def _client_of(cluster):
    from distributed import Client

    return Client(cluster)


class _ClusterStart:
    """A LocalCluster started in a helper thread; :meth:`wait` waits for it interruptibly,
    :meth:`cancel` stops it, or gives up its start (the fork server and the workers it forked are
    killed; nothing of the start is waited for)."""

    def __init__(self, workers: int, warm: str) -> None:
        self.given_up = False
        self.lock = threading.Lock()  # giving up and starting the fork server exclude each other
        self.cluster = None
        self.error: BaseException | None = None
        self.done = threading.Event()  # not thread.is_alive(): a join cut short by a signal marks a live thread dead (CPython < 3.13)
        self.thread = threading.Thread(target=self._start, args=(workers, warm), name="quadctl-cluster-start", daemon=True)
        self.thread.start()

    def _start(self, workers: int, warm: str) -> None:
        from distributed.deploy.spec import SpecCluster

        self.known = set(SpecCluster._instances)  # to tell the one this start makes
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # this thread only
        try:
            cluster = _local_cluster(workers, warm, self)
        except BaseException as exc:  # noqa: BLE001  handed to the waiting thread
            self.error = exc
            self.done.set()
            return
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        if self.given_up:
            _stop_cluster(cluster)
        else:
            self.cluster = cluster
        self.done.set()

    def wait(self, stop: _Stop):
        try:
            while not self.done.wait(POLL_S):
                stop.check()
            stop.check()
        except BaseException:
            self.cancel()
            raise
        if self.error is not None:
            raise self.error
        return self.cluster

    def cancel(self, *, hurry: bool = False) -> None:
        with self.lock:
            if self.given_up:
                return
            self.given_up = True
        if not self.done.is_set():
            logging.getLogger("distributed").setLevel(logging.CRITICAL)  # the abandoned start's complaints are no news
            with self.lock:
                _kill_fork_server(refuse_new=True)
            import atexit

            import distributed.deploy.spec  # noqa: F401  registers dask's exit handler (if the start had not yet)

            atexit.register(self._forget_half_built)  # so this one runs before it
        elif self.cluster is not None:
            _stop_cluster(self.cluster, hurry=hurry)


    def _forget_half_built(self) -> None:
        """dask closes every cluster of the process at its exit, waiting seconds for the workers of
        a half-built one (killed here): that one is left out (the cluster built by the abandoned
        start registers itself later than the start is given up: this runs at the exit)."""
        from distributed.deploy.spec import SpecCluster

        for cluster in set(SpecCluster._instances) - getattr(self, "known", set()):
            SpecCluster._instances.discard(cluster)


@contextlib.contextmanager
def local_cluster(n_workers: int | None = None, warm: str = ""):
    """A LocalCluster started as a sweep starts its own (workers forked from a server that imported
    quadctl, the terminal's Ctrl-C kept from them; ``warm``: a :func:`quadctl.montecarlo.warm.warm_spec`
    whose compiled steps the server loads once), waited for interruptibly and stopped whole on exit.
    For other commands that fly on the sweep's machinery (quadctl tune)."""
    with _signals_interrupt() as stop:
        start = _ClusterStart(n_workers or usable_cores(), warm)
        try:
            yield start.wait(stop)
        finally:
            start.cancel()


def _local_cluster(workers: int, warm: str, start: _ClusterStart):
    """A LocalCluster whose worker processes fork from a server that imported quadctl and loaded the
    sweep's compiled steps once (quadctl.montecarlo.warm) and that runs with SIGINT blocked, as they
    do: a terminal's Ctrl-C (sent to the whole process group) reaches only this process, which stops
    the workers itself. Called with SIGINT blocked in the calling thread (the server inherits that)."""
    import multiprocessing
    import multiprocessing.forkserver

    import dask
    from distributed import LocalCluster

    from quadctl.montecarlo.warm import ENVIRONMENT

    with start.lock:
        if start.given_up:
            raise RuntimeError("the sweep was stopped before its cluster started")
        vars(multiprocessing.forkserver._forkserver).pop("ensure_running", None)  # a refusal left by a stopped sweep
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["quadctl.montecarlo.warm"])
        before = os.environ.get(ENVIRONMENT)
        os.environ[ENVIRONMENT] = warm
        try:
            multiprocessing.forkserver.ensure_running()  # a no-op while a server of this process runs
        finally:
            if before is None:
                del os.environ[ENVIRONMENT]
            else:
                os.environ[ENVIRONMENT] = before
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        # silence_logs: the workers' warnings (e.g. about flights cut off by a stop) are not the user's news
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR)


def _shut_down(client, running: list, *, ours: bool, hurry: bool) -> None:
    """Stop our flights: on a cluster of others' cancel them (the client is closed by the caller);
    of ours close the client (in a ``hurry``: in the background; the cluster is stopped whole by
    its _ClusterStart)."""
    try:
        if running and not ours:
            client.cancel(running)
        if ours and hurry:
            threading.Thread(target=client.close, kwargs={"timeout": 2}, name="quadctl-client-close", daemon=True).start()
        elif ours:
            client.close(timeout=2)
    except Exception:  # noqa: BLE001  a lost scheduler: nothing left to tell
        pass


def _stop_cluster(cluster, *, hurry: bool = False) -> None:
    """Kill the worker processes and their fork server (the flights in progress are not wanted, the
    results are in), then close the cluster; ``hurry`` (a stop by a signal): closed in the
    background, not waited for, and left out of dask's exit handler (its workers are dead already)."""
    from distributed.core import Status
    from distributed.deploy.spec import SpecCluster

    for nanny in list(cluster.workers.values()):
        nanny.status = Status.closing_gracefully  # a worker that exits now is not restarted: its nanny closes
    _kill_fork_server()

    def close() -> None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=2)

    if hurry:
        SpecCluster._instances.discard(cluster)
        threading.Thread(target=close, name="quadctl-cluster-close", daemon=True).start()
    else:
        close()


def _refuse_fork_server() -> None:
    raise RuntimeError("the sweep was stopped: no worker is started for it")


def _kill_fork_server(*, refuse_new: bool = False) -> None:
    """SIGKILL the fork server of this process and every process it forked (the workers), and reap
    it, so the next sweep starts a fresh one (warmed for its own flights). ``refuse_new``: until the
    next sweep's cluster, no new server is started (an abandoned cluster start would start one)."""
    import multiprocessing.forkserver as mpfs

    server = getattr(mpfs, "_forkserver", None)
    if refuse_new and server is not None:
        server.ensure_running = _refuse_fork_server  # the instance's; _local_cluster takes it away
    pid = getattr(server, "_forkserver_pid", None)
    if not pid:
        return
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGSTOP)  # it forks no more while its children are found and killed
        _wait_stopped(pid)
    for child in [*_descendants(pid), pid]:
        with contextlib.suppress(OSError):
            os.kill(child, signal.SIGKILL)
    with contextlib.suppress(Exception):
        server._stop()  # closes its pipes and reaps it; ensure_running() then starts a new one


def _wait_stopped(pid: int, seconds: float = 0.5) -> None:
    """Until ``pid`` is stopped (a signal is delivered when the process next runs), at most ``seconds``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] in ("T", "t", "Z", "X"):
                    return
        except (OSError, IndexError):
            return
        time.sleep(0.002)


def _descendants(pid: int) -> list[int]:
    """The processes below ``pid`` (Linux /proc; elsewhere none: dask's own parent watch remains)."""
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for entry in entries:
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    out, stack = [], [pid]
    while stack:
        for child in children.get(stack.pop(), []):
            out.append(child)
            stack.append(child)
    return out


def usable_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class _Progress:
    """tqdm on stderr (flights done, running failure count); a one-line printer without tqdm."""

    def __init__(self, total: int, *, initial: int, failures: int, enabled: bool) -> None:
        self.total, self.n, self.failures, self.enabled = total, initial, failures, enabled
        self.bar = None
        self.closed = False
        if not enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            self._print()
            return
        tty = sys.stderr.isatty()
        self.bar = tqdm(total=total, initial=initial, desc="montecarlo", unit="flight", file=sys.stderr, dynamic_ncols=True, mininterval=0.1 if tty else 10.0)
        self.bar.set_postfix(failed=failures)

    def update(self, n: int, *, failed: int) -> None:
        self.n += n
        self.failures += failed
        if not self.enabled:
            return
        if self.bar is None:
            self._print()
        else:
            self.bar.set_postfix(failed=self.failures, refresh=False)
            self.bar.update(n)

    def _print(self) -> None:
        print(f"\rmontecarlo: {self.n}/{self.total} flights, {self.failures} failed", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)

