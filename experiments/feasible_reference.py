"""TSMC and FGTSMC before/after their feasible reference (docs/baselines.md, issue 15 item 4): the
linear command filter (``feasible_reference=False``, the law before the fix; FGTSMC with its old 1 mm
position guard too) against the acceleration-limited one and FGTSMC's cascade-sized guard (the
defaults), on scenarios/figure-eight-gusts.toml and
scenarios/waypoints-dryden.toml and on paper scenarios 1 and 2 from both starts, at both timings
("zoh": control at the 0.009 s physics step; "fast": both at 0.0009 s). MuJoCo, seed 0. Prints a
markdown table of ESI x, y, z, phi, theta and the largest |y - y_d| in the steady windows (Remark 6).

    python experiments/feasible_reference.py      # ~1 min, one process
"""

from __future__ import annotations

import numpy as np

from quadctl.runner import fly
from quadctl.resources import scenario_file

TIMINGS = {"zoh": 0.009, "fast": 0.0009}
# the law before (the linear command filter; FGTSMC also its old 1 mm position guard) and after
LAWS = {
    "tsmc": {"before": {"feasible_reference": False}, "after": {}},
    "fgtsmc": {"before": {"feasible_reference": False, "e_min_position": 1e-3}, "after": {}},
}


CONTROLLERS = ("tsmc", "fgtsmc")


def cases() -> list[tuple[str, str, str, str]]:
    """(label, scenario, start, timing)."""
    out = [(w, str(scenario_file(f"{w}.toml")), "origin", timing) for w in ("figure-eight-gusts", "waypoints-dryden") for timing in TIMINGS]
    out += [(scen, scen, start, timing) for scen in ("1", "2") for start in ("origin", "reference") for timing in TIMINGS]
    return out


def main() -> None:
    print("| controller | scenario | start | timing | law | ESI x | ESI y | ESI z | ESI φ | ESI θ | max abs(y - y_d), steady (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for controller in CONTROLLERS:
        for label, scenario, start, timing in cases():
            for law, gains in LAWS[controller].items():
                r = fly(controller, scenario, start=start, physics_dt=TIMINGS[timing], set_gains=gains)
                esi = r.metrics().esi
                steady = np.zeros(len(r.time), dtype=bool)
                for a, b in r.info["steady_windows"]:
                    steady |= (r.time >= a) & (r.time < b)
                ey = float(np.max(np.abs(r.position[steady, 1] - r.reference_position[steady, 1])))
                print(f"| {controller} | {label} | {start} | {timing} | {law} | {esi['x']:.4g} | {esi['y']:.4g} | {esi['z']:.4g} | {esi['phi']:.3g} | {esi['theta']:.3g} | {ey:.3g} |", flush=True)


if __name__ == "__main__":
    main()
