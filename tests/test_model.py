"""quadctl.model: every build reads the model file as it is, and a model without pictures has the
same physics as the one with them."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadctl.model import build_model, model_path
from quadctl.params import VEHICLE_BODY, VehicleParams

ROOT = Path(__file__).resolve().parents[1]


def test_an_edited_model_file_is_read_again(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The file is parsed once per version: a build after an edit reads the edited mass, and a build of
    another folder's file reads that file."""
    for name in os.listdir(ROOT / "models"):
        shutil.copy(ROOT / "models" / name, tmp_path / name)
    monkeypatch.setenv("QUADCTL_MODELS", str(tmp_path))
    path = model_path("body")
    assert path == tmp_path / "quadrotor.xml"
    assert build_model("body")[1].mass == 1.5
    text = path.read_text()
    path.write_text(text.replace('mass="1.5"', 'mass="1.75"', 1))
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))  # a new version even on a coarse clock
    assert build_model("body")[1].mass == 1.75
    monkeypatch.setenv("QUADCTL_MODELS", str(ROOT / "models"))
    assert build_model("body")[1].mass == 1.5


def test_a_build_does_not_change_the_next() -> None:
    """Each build edits its own copy of the parsed file: a perturbed vehicle leaves the nominal as the file gives it."""
    heavy = VehicleParams(mass=2.0, inertia=(0.03, 0.03, 0.05))
    assert build_model("body", params=heavy)[1] == heavy
    model, params = build_model("body")
    assert params.mass == 1.5 and params.inertia == (0.0211, 0.0212, 0.0366)
    fresh = mujoco.MjSpec.from_file(str(model_path("body"))).compile()
    np.testing.assert_array_equal(model.body_mass, fresh.body_mass)
    np.testing.assert_array_equal(model.body_inertia, fresh.body_inertia)


@pytest.mark.parametrize("variant", ["body", "rotors"])
@pytest.mark.parametrize("vehicle", ["paper", "crazyflie"])
def test_a_model_without_pictures_steps_the_same(variant: str, vehicle: str) -> None:
    """Without its textures the model has none, and 200 steps under the same commands and pushes give
    bit for bit the states of the model with them."""
    pictured, params = build_model(variant, vehicle=vehicle)
    plain, plain_params = build_model(variant, vehicle=vehicle, pictures=False)
    assert pictured.ntex > 0 and plain.ntex == 0 and plain_params == params
    runs = []
    for model in (pictured, plain):
        data, body = mujoco.MjData(model), model.body(VEHICLE_BODY).id
        rng = np.random.default_rng(3)
        states = []
        for _ in range(200):
            data.ctrl[:] = rng.uniform(model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
            data.xfrc_applied[body] = rng.normal(0.0, 0.5, 6)
            mujoco.mj_step(model, data)
            states.append(np.concatenate([data.qpos, data.qvel]))
        runs.append(np.array(states))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.ptp(runs[0][:, 2]) > 1e-3  # the vehicle moved: the comparison is of a flight, not of rest
