"""The IMU at the control rate against a 1 kHz IMU under the same control step: NDOB-AFNTSM on paper
scenario 2 (70 s), MuJoCo plant, physics at 1 ms, control at 9 ms, the default sensors (imu BMI088
figures, mocap 1 mm, 5 mrad, 1 % dropouts, docs/sensors.md) and the ekf, seeds 0..N-1 (vehicle draw
and sensor noise: each seed flies both IMUs on the same draws of the vehicle and the mocap). Writes a
markdown table (stdout, and --out FILE): the estimator's position, velocity and attitude RMS, its NEES
mean (9 dof) and ESI x (eq. (80), m^2 s), per seed and their mean.

    python experiments/imu_rate_table.py [--seeds 5] [--out results/imu_rate_table.md]   # ~2 min
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from quadctl.atomic import write_text
from quadctl.runner import fly
from quadctl.stages import Ekf, Imu, Mocap

RATES = (None, 1000.0)  # None: one sample a control step (111 Hz)
TIMING = dict(physics_dt=0.001, control_dt=0.009)


def measures(seed: int, rate: float | None) -> tuple[float, ...]:
    r = fly("ndob-afntsm", "2", stages=[Imu(rate=rate), Mocap(), Ekf()], seed=seed, **TIMING)
    if not (r.ok and r.info["loop"]["whole_flight"]):
        raise SystemExit(f"seed {seed}, imu rate {rate}: {r.status}, loop {r.info['loop']}")
    e = r.metrics().estimation
    return e["position_rms"] * 1e3, e["velocity_rms"] * 1e3, e["attitude_rms"] * 1e3, e["nees_mean"], r.metrics().esi["x"]


def cells(slow: tuple[float, ...], fast: tuple[float, ...]) -> str:
    formats = ("{:.3f}", "{:.2f}", "{:.2f}", "{:.1f}", "{:.4f}")
    return " | ".join(f"{f.format(a)} | {f.format(b)}" for f, a, b in zip(formats, slow, fast))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    lines = [
        "| seed | position RMS mm, IMU 111 Hz | 1 kHz | velocity RMS mm/s, 111 Hz | 1 kHz | attitude RMS mrad, 111 Hz | 1 kHz "
        "| NEES mean, 111 Hz | 1 kHz | ESI x, 111 Hz | 1 kHz |",
        "|" + "---|" * 11,
    ]
    print("\n".join(lines), flush=True)
    every = []
    for seed in range(args.seeds):
        slow, fast = (measures(seed, rate) for rate in RATES)
        every.append((slow, fast))
        lines.append(f"| {seed} | {cells(slow, fast)} |")
        print(lines[-1], flush=True)
    mean = np.mean(np.array(every), axis=0)
    lines.append(f"| mean | {cells(tuple(mean[0]), tuple(mean[1]))} |")
    print(lines[-1], flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_text(args.out, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
