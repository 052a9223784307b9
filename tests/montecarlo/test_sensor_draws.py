"""A sweep over a scenario file whose sensors are drawn: each sample flies its own, from its flight
seed, the same serial or on threads, and its row carries them."""

from __future__ import annotations

import numpy as np
import pandas as pd

from quadctl.montecarlo import SENSOR_COLUMNS, Perturbations, fly_sample, run_montecarlo
from quadctl.montecarlo.table import NONDETERMINISTIC_COLUMNS

SCENARIO = """name = "drawn-sensors"
duration = 3.0
transient = 1.0

[[waypoint]]
t = 0.0
x = 0.0
y = 0.0
z = 1.0

[[stage]]
type = "imu"
gyro_density = { uniform = [1.0e-4, 4.0e-4] }
accel_walk = { loguniform = [1.0e-4, 1.0e-3] }

[[stage]]
type = "mocap"
attitude_noise = { uniform = [2.0e-3, 8.0e-3] }
latency = { choice = [0.0, 0.009] }

[[stage]]
type = "ekf"
"""


def test_a_sweep_draws_each_samples_sensors_the_same_serial_or_on_threads(tmp_path):
    path = tmp_path / "drawn.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    p = Perturbations(inertia_variation=0.1)
    serial = run_montecarlo("pid", str(path), 4, 5, p, scheduler="serial", progress=False)
    threads = run_montecarlo("pid", str(path), 4, 5, p, scheduler="threads", n_workers=2, progress=False)
    kept = [c for c in serial.columns if c not in NONDETERMINISTIC_COLUMNS]
    pd.testing.assert_frame_equal(serial[kept], threads[kept])
    assert (serial.status == "ok").all()
    assert serial.imu_gyro_density.between(1.0e-4, 4.0e-4).all() and serial.imu_accel_walk.between(1.0e-4, 1.0e-3).all()
    assert serial.mocap_attitude_noise.between(2.0e-3, 8.0e-3).all() and serial.mocap_latency.isin([0.0, 0.009]).all()
    assert serial.imu_gyro_density.nunique() == 4  # each sample its own draw
    assert serial.imu_rate.isna().all() and (serial.mocap_dropout == 0.01).all()  # the fixed ones as flown
    row = serial.iloc[2]
    replay = fly_sample("pid", str(path), p, 5, int(row.sample_id))
    assert replay.info["draws"]["imu.gyro_density"] == row.imu_gyro_density
    assert replay.info["draws"]["mocap.latency"] == row.mocap_latency
    assert set(SENSOR_COLUMNS) <= set(serial.columns) and np.isfinite(serial[[c for c in SENSOR_COLUMNS if not c.endswith("_rate")]]).all().all()
