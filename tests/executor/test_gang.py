"""The gang of kept threads (quadctl.executor.gang) the vector environment steps its slices on."""

from __future__ import annotations

import threading

import pytest

from quadctl.errors import ConfigError
from quadctl.executor.gang import Gang


def test_a_round_runs_each_function_once_on_its_own_thread_and_returns_after_all():
    seen: list[tuple[int, str]] = []
    lock = threading.Lock()
    barrier = threading.Barrier(2, timeout=10)  # both functions of a round run at once, or this times out

    def part(j):
        def run():
            barrier.wait()
            with lock:
                seen.append((j, threading.current_thread().name))

        return run

    with Gang(2) as gang:
        kept = gang._threads
        for _ in range(50):
            gang.run([part(0), part(1)])
        assert len(seen) == 100 and sorted(j for j, _ in seen) == [0] * 50 + [1] * 50
        assert {name for j, name in seen if j == 0} == {threading.current_thread().name}  # the first on the caller's thread
        assert {name for j, name in seen if j == 1} == {"quadctl-gang-1"}
    assert not any(t.is_alive() for t in kept)  # closed: the kept thread ended


def test_an_exception_in_a_round_is_raised_after_the_round():
    done = []

    def fails():
        raise ValueError("in the kept thread")

    with Gang(2) as gang:
        with pytest.raises(ValueError, match="in the kept thread"):
            gang.run([lambda: done.append(1), fails])
        assert done == [1]
        gang.run([lambda: done.append(2), lambda: done.append(3)])  # the gang goes on
        assert sorted(done) == [1, 2, 3]
        with pytest.raises(ValueError, match="a round of 3 functions on a gang of 2 threads"):
            gang.run([print] * 3)


def test_workers_take_the_executor_bound():
    with pytest.raises(ConfigError, match="^workers must be an integer in"):
        Gang(0)
