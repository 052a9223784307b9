"""A gang of threads kept for many short rounds of work: the vector environment's steps.

:class:`Executor` starts its threads for a piece of work and ends them after it; a vector environment
steps thousands of times a second, each step a round of a few hundred microseconds split over the
threads, which a thread start per round would cost more than. :class:`Gang` keeps ``workers - 1``
daemon threads waiting for rounds; :meth:`Gang.run` hands one function to each, runs the first on the
calling thread and returns when all are done (the functions are compiled ``nogil`` kernels, so the
threads run at once). An exception in any function is raised by ``run`` once the round is over.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Sequence

from quadctl.bounds import check_workers


class Gang:
    """``workers`` threads (this one and ``workers - 1`` kept) running rounds of functions."""

    def __init__(self, workers: int) -> None:
        self.workers = check_workers(workers) or 1
        self._inboxes: list[queue.SimpleQueue] = [queue.SimpleQueue() for _ in range(self.workers - 1)]
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._threads = [threading.Thread(target=self._serve, args=(box,), name=f"quadctl-gang-{k}", daemon=True)
                         for k, box in enumerate(self._inboxes, 1)]  # fmt: skip
        for t in self._threads:
            t.start()
        self._lock = threading.Lock()  # one round at a time

    def _serve(self, inbox: queue.SimpleQueue) -> None:
        while True:
            fn = inbox.get()
            if fn is None:
                return
            try:
                fn()
            except BaseException as exc:  # noqa: BLE001 - handed to run(), which raises it
                self._done.put(exc)
            else:
                self._done.put(None)

    def run(self, fns: Sequence[Callable[[], object]]) -> None:
        """Run ``fns`` at once, at most one per thread; return when every one has returned."""
        if len(fns) > self.workers:
            raise ValueError(f"a round of {len(fns)} functions on a gang of {self.workers} threads")
        if self._threads and not self._threads[0].is_alive():
            raise RuntimeError("the gang is closed")
        with self._lock:
            for box, fn in zip(self._inboxes, fns[1:]):
                box.put(fn)
            error: BaseException | None = None
            try:
                if fns:
                    fns[0]()
            except BaseException as exc:  # noqa: BLE001 - raised after the round
                error = exc
            for _ in fns[1:]:
                outcome = self._done.get()
                if outcome is not None and error is None:
                    error = outcome
            if error is not None:
                raise error

    def release(self) -> None:
        """Tell the kept threads to end, without waiting (what a garbage-collected owner calls)."""
        for box in self._inboxes:
            box.put(None)

    def close(self) -> None:
        """End the kept threads (after the round in progress)."""
        with self._lock:
            for box in self._inboxes:
                box.put(None)
            for t in self._threads:
                t.join()

    def __enter__(self) -> Gang:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["Gang"]
