"""TSMC and FGTSMC before/after their feasible reference (docs/baselines.md, issue 15 item 4): the
linear command filter (``feasible_reference=False``, the law before the fix) against the
acceleration-limited one (the default), on scenarios/figure-eight-gusts.toml and
scenarios/waypoints-dryden.toml and on paper scenarios 1 and 2 from both starts, at both timings
("zoh": control at the 0.009 s physics step; "fast": both at 0.0009 s). MuJoCo, seed 0. Prints a
markdown table of ESI x, y, z and the largest |y - y_d| over the flight.

    python experiments/feasible_reference.py      # ~1 min, one process
"""

from __future__ import annotations

import numpy as np

from quadctl.runner import fly
from quadctl.resources import scenario_file

TIMINGS = {"zoh": 0.009, "fast": 0.0009}
LAWS = {"linear filter (before)": False, "feasible reference (after)": True}


CONTROLLERS = ("tsmc", "fgtsmc")


def cases() -> list[tuple[str, str, str, str]]:
    """(label, scenario, start, timing)."""
    out = [(w, str(scenario_file(f"{w}.toml")), "origin", timing) for w in ("figure-eight-gusts", "waypoints-dryden") for timing in TIMINGS]
    out += [(scen, scen, start, timing) for scen in ("1", "2") for start in ("origin", "reference") for timing in TIMINGS]
    return out


def main() -> None:
    print("| controller | scenario | start | timing | law | ESI x | ESI y | ESI z | max abs(y - y_d) (m) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for controller in CONTROLLERS:
        for label, scenario, start, timing in cases():
            for law, feasible in LAWS.items():
                r = fly(controller, scenario, start=start, physics_dt=TIMINGS[timing], set_gains={"feasible_reference": feasible})
                esi = r.metrics().esi
                ey = float(np.max(np.abs(r.position[:, 1] - r.reference_position[:, 1])))
                print(f"| {controller} | {label} | {start} | {timing} | {law} | {esi['x']:.4g} | {esi['y']:.4g} | {esi['z']:.4g} | {ey:.3g} |", flush=True)


if __name__ == "__main__":
    main()
