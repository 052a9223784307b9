"""Every line on stderr is quadctl's own: the texts MuJoCo, numpy, scipy, GLFW and dask write to the
terminal on hostile input stay off it, one test per library's text, named after it. The streams are
captured at the file descriptors (capfd), where C libraries write."""

from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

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


def one_line(argv: list[str], capfd) -> str:
    capfd.readouterr()
    code = main(argv)
    lines = foreign_lines(capfd.readouterr().err)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("quadctl: error: "), (code, lines)
    return lines[0]


def test_numpy_overflow_warning_of_a_push_of_1e308_is_one_line(capfd):
    """1e308 N m over J_xx = 0.02 kg m^2 overflows in the push's division, where numpy warns twice on
    stderr; flown, the infinite disturbance would reach MuJoCo's reset."""
    line = one_line(["fly", "--duration", "3", "--no-progress", "--stage", "push:torque=[1e308,0,0],start=0,duration=1"], capfd)
    assert "'s disturbance at t = 0.000 s must be finite (its accelerations: force / mass, torque / inertia), got inf" in line


def test_numpy_overflow_warning_of_a_push_of_1e308_in_the_environment_is_one_error(recwarn):
    import quadctl.env as env
    from quadctl.errors import ConfigError
    from quadctl.stages.environment import Push

    with pytest.raises(ConfigError, match=r"disturbance at t = 0\.000 s must be finite .*, got inf$"):
        env.load("1", stages=(Push(0.0, 1.0, torque=(1e308, 0.0, 0.0)),))
    assert [str(w.message) for w in recwarn] == []


@pytest.mark.parametrize("airspeed", ["1e300", "1e-300"])
def test_numpy_and_scipy_warnings_of_a_dryden_airspeed_out_of_range_are_one_line(airspeed, tmp_path, capfd):
    """1e300 m/s overflows the shaping filters' discretisation (47 lines of numpy's RuntimeWarning),
    1e-300 m/s makes scipy's Lyapunov solver warn: both are refused before the filters are made."""
    path = tmp_path / "turbulent.toml"
    path.write_text("duration = 4.0\ntransient = 1.0\n[[waypoint]]\nt = 0\nx = 0\ny = 0\nz = 1\n"
                    f'[wind.turbulence]\nairspeed = {airspeed}\naltitude = 2.0\nintensity = "severe"\n')  # fmt: skip
    line = one_line(["fly", "--no-progress", "--scenario", str(path)], capfd)
    assert "turbulent.toml:8: airspeed must be in [0.0001784, 2e+06] m/s at this altitude" in line and line.endswith(f"got {float(airspeed)!r}")


def test_glfw_warning_of_a_missing_display_is_in_views_one_error_line(tmp_path):
    """A display that is named but not there: pyGLFW warns with a GLFWError (two lines); view's one error
    line quotes GLFW's reason instead. A process of its own: GLFW and
    dm_control's rendering backend are chosen once per process."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")}
    env["DISPLAY"] = ":9876"  # no X server answers there
    done = subprocess.run([sys.executable, "-m", "quadctl", "view", "--duration", "3"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 2 and foreign_lines(done.stderr) == [
        "quadctl: error: cannot open a window on display ':9876' (GLFW failed to initialise: X11: Failed to open display :9876)"
    ], done.stderr


def test_dask_port_8787_already_in_use_line_stays_off_stderr(tmp_path):
    """dask's scheduler starts its HTTP server at :8787 by default, dashboard or not: with the port taken
    (another cluster, another user) it warns "Port 8787 is already in use" (three lines) and moves."""
    pytest.importorskip("distributed")
    holder = socket.socket()
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:  # taken already: the case itself
        pass
    try:
        done = subprocess.run([sys.executable, "-m", "quadctl", "montecarlo", "--runs", "1", "--scheduler", "local", "--workers", "1", "--no-progress",
                               "--no-plots", "--out", str(tmp_path / "sweep")], cwd=tmp_path, capture_output=True, text=True, timeout=600)  # fmt: skip
    finally:
        holder.close()
    assert done.returncode == 0 and done.stdout.strip(), done.stderr
    assert foreign_lines(done.stderr) == [], done.stderr
