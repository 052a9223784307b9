"""The example packages (examples/) as a user installs them: found through their entry points, flown
from the command line on the compiled path, recorded like the built-ins."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = {"se3-controller": ("quadctl.controllers", "se3", "quadctl_se3:Se3Controller"),
            "motor-lag": ("quadctl.stages", "motor-lag", "quadctl_motor_lag:MotorLag")}  # fmt: skip


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The examples on the path with the .dist-info metadata pip writes (entry points and all), as
    `pip install examples/se3-controller examples/motor-lag` would leave them."""
    site = tmp_path_factory.mktemp("site")
    for folder, (group, name, target) in EXAMPLES.items():
        info = site / f"quadctl_example_{name.replace('-', '_')}-0.1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: quadctl-example-{name}\nVersion: 0.1.0\n")
        (info / "entry_points.txt").write_text(f"[{group}]\n{name} = {target}\n")
    paths = [str(site)] + [str(ROOT / "examples" / f) for f in EXAMPLES] + [os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}


def cli(env, *args):
    return subprocess.run([sys.executable, "-m", "quadctl", *args], capture_output=True, text=True, env=env, timeout=600)


def test_list_shows_the_installed_examples(installed):
    proc = cli(installed, "list", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert "se3" in out["controllers"] and "geometric tracking on SE(3)" in out["controllers"]["se3"]
    assert out["stages"]["motor-lag"].startswith("actuator stage: First-order lag")
    assert out["entry_point_problems"] == {}


def test_the_example_controller_flies_from_the_cli_on_the_compiled_path(installed):
    proc = cli(installed, "fly", "--controller", "se3", "--scenario", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["loop"] == {"compiled": True, "whole_flight": True, "python_parts": []}
    esi = out["metrics"]["esi"]
    assert max(esi["x"], esi["y"], esi["z"]) < 0.1  # m^2 s; measured 0.037, 0.049, 0.052 (examples/se3-controller/README.md)
    assert esi["phi"] < 1e-3 and esi["theta"] < 1e-3  # against its own desired attitude (role desired_attitude)
    assert 0.0 < out["metrics"]["saturated_fraction"] < 0.5
    lagged = json.loads(cli(installed, "fly", "--controller", "se3", "--scenario", "2", "--stage", "motor-lag:tau=0.03", "--set", "kx=25.0", "--json").stdout)
    assert lagged["loop"]["compiled"] and lagged["stages"]["actuator"] == ["MotorLag(tau=0.03, tau_torque=None)"]
    assert lagged["gains"]["kx"] == 25.0 and lagged["metrics"]["esi"]["x"] != esi["x"]


def test_the_vector_cem_example_learns_on_a_short_budget(tmp_path):
    """examples/vector-cem on a budget of seconds (16 candidates, 4 iterations, 3 s episodes): the
    curve and policy are written, the policy flies the whole scenario through record_episode, and the
    CEM's mean policy beats the random policy's return (the README's run is the full budget)."""
    out = tmp_path / "cem"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "vector-cem" / "train.py"), "--out", str(out), "--iterations", "4",
                           "--population", "16", "--elite", "4", "--train-duration", "3", "--threads", "1"],
                          capture_output=True, text=True, env=env, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(json.loads((out / "policy.json").read_text())["gains"]) == 4
    assert summary["final_return"] > summary["random_return"] > 0.0
    assert summary["evaluation"]["steps"] > 0 and set(summary["evaluation"]["iau"]) == {"u1", "u2", "u3", "u4"}
    assert len(summary["curve"]) == 4
