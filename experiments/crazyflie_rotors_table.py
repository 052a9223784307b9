"""The table of docs/vehicles.md, "The Crazyflie's rotors plant": all five built-ins on the Crazyflie's
rotors plant beside its body plant, on crazyflie-1 and crazyflie-2 from the origin with the shipped gains.

"clipped": the steps of the rotors flight whose clamped command (``result.commands``; ``applied`` is
what the rotors then give) needs a rotor outside [0, T_max] by eq. (5) inverted (the mixer of the
rotors model), and the time of the last of them; max |dp|: the largest
position difference between the two plants' flights.

Run:  python experiments/crazyflie_rotors_table.py   (prints the markdown table)
"""

from __future__ import annotations

import numpy as np

from quadctl.controllers import BUILTIN_CONTROLLERS
from quadctl.mixer import RotorMixer
from quadctl.model import build_model
from quadctl.montecarlo.table import metric_columns
from quadctl.runner import fly

SCENARIOS = ("crazyflie-1", "crazyflie-2")


def clipped_steps(result, mixer: RotorMixer) -> np.ndarray:
    thrusts = np.array([mixer.thrusts(*u) for u in result.commands])
    return ((thrusts < 0.0) | (thrusts > mixer.rotor_thrust_max)).any(axis=1)


def main() -> None:
    mixer = RotorMixer.from_model(build_model("rotors", vehicle="crazyflie")[0])
    print("| scenario | controller | ESI x | ESI y | ESI z | status | clipped | body plant ESI x, y, z | max \\|Δp\\| vs body |")
    print("|---|---|---|---|---|---|---|---|---|")
    for scenario in SCENARIOS:
        for c in BUILTIN_CONTROLLERS:
            rot = fly(c, scenario, vehicle="crazyflie", plant="rotors")
            body = fly(c, scenario, vehicle="crazyflie")
            m, b = (metric_columns(r) if r.ok else {} for r in (rot, body))
            clip = clipped_steps(rot, mixer)
            n = min(len(rot.time), len(body.time))
            dp = np.abs(np.asarray(rot.position)[:n] - np.asarray(body.position)[:n]).max()
            esi = " | ".join(f"{m[f'esi_{a}']:.3g}" if m else "—" for a in "xyz")
            body_esi = ", ".join(f"{b[f'esi_{a}']:.3g}" for a in "xyz") if b else body.status
            last = f" ({rot.time[clip].max():.2f} s)" if clip.any() else ""
            print(f"| {scenario} | {c} | {esi} | {rot.status} | {int(clip.sum())}{last} | {body_esi} | {dp:.3f} m |", flush=True)


if __name__ == "__main__":
    main()
