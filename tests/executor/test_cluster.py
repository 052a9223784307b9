"""The local cluster's process plumbing (quadctl.executor.cluster)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

# A semaphore of a spawn context is registered with the resource tracker; os._exit skips its clean-up,
# so the tracker finds it at the process's end, unlinks it and warns on its stderr.
LEAK = """
import multiprocessing, os
{quiet}
lock = multiprocessing.get_context("spawn").Lock()
print(lock._semlock.name, flush=True)
os._exit(0)
"""


@pytest.mark.parametrize("quiet", [True, False])
def test_the_resource_tracker_cleans_a_left_semaphore_without_a_word(quiet):
    code = LEAK.format(quiet="from quadctl.executor.cluster import quiet_resource_tracker; quiet_resource_tracker()" if quiet else "")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    name = done.stdout.strip().lstrip("/")
    assert name and not Path("/dev/shm", f"sem.{name}").exists(), name  # unlinked by the tracker, quiet or not
    if quiet:
        assert done.stderr == "", done.stderr
    else:  # the warning the quiet tracker keeps off the command's stderr
        assert "leaked semaphore" in done.stderr, done.stderr
