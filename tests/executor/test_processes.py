"""The process pool's stop (quadctl.executor.processes)."""

from __future__ import annotations

import time

import pytest

from quadctl.executor import processes

pytestmark = pytest.mark.system  # a pool of worker processes


def test_stopping_a_pool_waits_for_its_manager_thread():
    """stop_pool ends the pool's manager thread before it returns: one still closing its wake-up pipe
    when the process exits races concurrent.futures' exit hook ("Exception ignored ... Bad file
    descriptor")."""
    pool = processes.pool(1)
    future = pool.submit(time.sleep, 30.0)
    while not future.running():
        time.sleep(0.01)
    manager = pool._executor_manager_thread
    processes.stop_pool(1)
    assert not manager.is_alive()
