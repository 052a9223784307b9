"""The executor's waiting for a process pool (quadctl.executor.core)."""

from __future__ import annotations

import concurrent.futures
import signal
import threading
import time

import pytest

from quadctl.executor import Executor

pytestmark = pytest.mark.system


def _manager_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if "ExecutorManagerThread" in type(t).__name__ and t.is_alive()]


def test_the_wait_for_a_pool_defers_signals_and_acts_on_them_after_it(monkeypatch):
    """concurrent.futures.wait takes every future's lock in a loop: an interrupt raised between two of
    them would leave one held, and the pool's manager thread, cancelling the futures at the pool's
    shutdown, would block on it for ever (the process hangs at exit). The executor waits with the
    signal deferred, and a signal that came during the wait stops the work when the wait returns."""
    real, seen = concurrent.futures.wait, []

    def watched(*args, **kwargs):
        seen.append(executor.stop.deferring)
        done = real(*args, **kwargs)
        if len(seen) == 2:  # a signal during the second wait, as the executor's handler takes it
            executor.stop.signum = signal.SIGINT
        return done

    monkeypatch.setattr(concurrent.futures, "wait", watched)
    with pytest.raises(KeyboardInterrupt):
        with Executor("processes", 2) as executor:
            executor.map(time.sleep, [0.2] * 8)
    assert len(seen) >= 2 and all(seen)
    deadline = time.monotonic() + 10.0
    while _manager_threads() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _manager_threads() == []
