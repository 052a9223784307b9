"""Every line on stderr is quadctl's own: the texts of MuJoCo, numpy, GLFW and dask that reached the
terminal raw on hostile input (reliability round 3, "stray stderr lines"), one test each, named after
it. The streams are captured at the file descriptors (capfd), where C libraries write."""

from __future__ import annotations

import subprocess
import sys

from quadctl.cli import main

PUSH_1E12 = "push:force=[1e12,0,0],start=0,duration=1"  # 7e11 m/s^2 on the paper's 1.5 kg frame: MuJoCo resets at once


def foreign_lines(err: str) -> list[str]:
    """The lines of ``err`` that are not quadctl's one-time compile notice."""
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("quadctl: compiling")]


def test_mujoco_qacc_warning_stays_off_stderr_and_the_flight_reports_its_reset(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)  # MuJoCo's own handler also appends to MUJOCO_LOG.TXT in the current directory
    code = main(["fly", "--duration", "3", "--no-progress", "--stage", PUSH_1E12])
    out, err = capfd.readouterr()
    assert code == 1 and "): diverged" in out and "failure: t = 0.000 s: MuJoCo reset the simulation (bad qacc: NaN or blow-up)" in out
    assert foreign_lines(err) == [] and list(tmp_path.iterdir()) == []


def test_mujoco_warning_from_compiled_loops_on_threads_stays_off_stderr(tmp_path, monkeypatch, capfd):
    """The compiled loop calls libmujoco's mj_step through ctypes without the GIL, on worker threads."""
    from quadctl.batch import fly_many
    from quadctl.stages.environment import Push
    from quadctl.spec import FlightSpec

    monkeypatch.chdir(tmp_path)
    specs = [FlightSpec(controller=c, duration=3.0, stages=(Push(0.0, 1.0, torque=(0.0, 0.0, 1e12)),)) for c in ("pid", "ntsmc")]
    results = fly_many(specs, processes=2, scheduler="threads")
    assert [r.status for r in results] == ["diverged", "diverged"]
    assert all(r.failure["quantity"] == "qacc" and r.failure["time"] == 0.0 for r in results)
    assert foreign_lines(capfd.readouterr().err) == [] and list(tmp_path.iterdir()) == []


def test_mujoco_warning_of_the_dm_control_environment_stays_off_stderr(tmp_path):
    """dm_control installs a handler of its own that logs MuJoCo's warnings ("WARNING:absl:..."); a
    process of its own, since pytest's log capture would hide that line."""
    script = """
import numpy as np
import quadctl.env as env
from quadctl.stages.environment import Push
e = env.load("1", duration=3.0, stages=(Push(0.0, 1.0, force=(1e12, 0.0, 0.0)),))
e.reset()
print(e.step(np.zeros(4)).last(), e.physics.failure.quantity)
"""
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.split() == ["True", "qacc"], done.stderr
    assert foreign_lines(done.stderr) == [] and list(tmp_path.iterdir()) == []
