"""The Dask schedulers: a LocalCluster started for the work (its workers forked from a warmed server)
and stopped whole after it, or a client of a running cluster at ``tcp://...``."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time

from quadctl.errors import ConfigError

CONNECT_TIMEOUT_S = 5.0  # a tcp:// scheduler that does not answer by then is refused
POLL_S = 0.2  # how often a waiting thread looks at the signal flag
# Imported by the fork server once: the flight path and, for a sweep, its compiled steps (the module
# reads what to warm from the environment variable it names)
PRELOAD = "quadctl.montecarlo.warm"
WARM_ENVIRONMENT = "QUADCTL_SWEEP_WARM"
SCHEDULER_HTTP_ADDRESS = "127.0.0.1:0"  # a local cluster's scheduler HTTP server: any free port, this machine only


def connect_remote(address: str):
    """A client of the running scheduler at ``address``, or a ConfigError within CONNECT_TIMEOUT_S."""
    from distributed import Client

    try:
        return Client(address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"scheduler {address!r} did not answer within {CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}); is it running?") from None


def client_of(cluster):
    from distributed import Client

    return Client(cluster)


class ClusterStart:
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
        except BaseException as exc:  # handed to the waiting thread
            self.error = exc
            self.done.set()
            return
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        if self.given_up:
            stop_cluster(cluster)
        else:
            self.cluster = cluster
        self.done.set()

    def wait(self, stop):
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

            import distributed.deploy.spec  # noqa: F401 - registers dask's exit handler (if the start had not yet)

            atexit.register(self._forget_half_built)  # so this one runs before it
        elif self.cluster is not None:
            stop_cluster(self.cluster, hurry=hurry)

    def _forget_half_built(self) -> None:
        """dask closes every cluster of the process at its exit, waiting seconds for the workers of
        a half-built one (killed here): that one is left out (the cluster built by the abandoned
        start registers itself later than the start is given up: this runs at the exit)."""
        from distributed.deploy.spec import SpecCluster

        for cluster in set(SpecCluster._instances) - getattr(self, "known", set()):
            SpecCluster._instances.discard(cluster)


def quiet_resource_tracker() -> None:
    """Start multiprocessing's resource tracker (the fork server would) with its stderr on /dev/null.
    The tracker outlives a command by a moment and unlinks the semaphores of a cluster start a signal
    cut short (its workers' queues); its warning that it did so would follow the command's one line
    on an interrupt. What it cleans, it still cleans. A tracker already running is left as it is."""
    import sys
    from multiprocessing import resource_tracker

    if getattr(resource_tracker._resource_tracker, "_fd", None) is not None:
        return
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)  # the tracker inherits fd 2 as it is now
        resource_tracker.ensure_running()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def _local_cluster(workers: int, warm: str, start: ClusterStart):
    """A LocalCluster whose worker processes fork from a server that imported quadctl and loaded the
    work's compiled steps once (:data:`PRELOAD`, told ``warm`` through :data:`WARM_ENVIRONMENT`) and
    that runs with SIGINT blocked, as they do: a terminal's Ctrl-C (sent to the whole process group)
    reaches only this process, which stops the workers itself. Called with SIGINT blocked in the
    calling thread (the server inherits that)."""
    import multiprocessing
    import multiprocessing.forkserver

    import dask
    from distributed import LocalCluster

    with start.lock:
        if start.given_up:
            raise RuntimeError("the work was stopped before its cluster started")
        vars(multiprocessing.forkserver._forkserver).pop("ensure_running", None)  # a refusal left by a stopped start
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload([PRELOAD])
        before = os.environ.get(WARM_ENVIRONMENT)
        os.environ[WARM_ENVIRONMENT] = warm
        try:
            quiet_resource_tracker()
            multiprocessing.forkserver.ensure_running()  # a no-op while a server of this process runs
        finally:
            if before is None:
                del os.environ[WARM_ENVIRONMENT]
            else:
                os.environ[WARM_ENVIRONMENT] = before
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        # silence_logs: the workers' warnings (e.g. about flights cut off by a stop) are not the user's news.
        # No dashboard; the scheduler's HTTP server (health, metrics) still starts, on a free port of the
        # loopback: at dask's default :8787, taken by another cluster, dask warns on stderr and moves.
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=SCHEDULER_HTTP_ADDRESS,
                            scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR)  # fmt: skip


def shut_down(client, running: list, *, ours: bool, hurry: bool) -> None:
    """Stop our tasks: on a cluster of others' cancel them (the client is closed by the caller);
    of ours close the client (in a ``hurry``: in the background; the cluster is stopped whole by
    its ClusterStart)."""
    try:
        if running and not ours:
            client.cancel(running)
        if ours and hurry:
            threading.Thread(target=client.close, kwargs={"timeout": 2}, name="quadctl-client-close", daemon=True).start()
        elif ours:
            client.close(timeout=2)
    except Exception:  # a lost scheduler: nothing left to tell
        pass


def stop_cluster(cluster, *, hurry: bool = False) -> None:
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
    raise RuntimeError("the work was stopped: no worker is started for it")


def _kill_fork_server(*, refuse_new: bool = False) -> None:
    """SIGKILL the fork server of this process and every process it forked (the workers), and reap
    it, so the next cluster starts a fresh one (warmed for its own flights). ``refuse_new``: until the
    next cluster, no new server is started (an abandoned cluster start would start one)."""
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
    for child in [*descendants(pid), pid]:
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


def descendants(pid: int) -> list[int]:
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


__all__ = ["CONNECT_TIMEOUT_S", "ClusterStart", "client_of", "connect_remote", "descendants", "shut_down", "stop_cluster"]
