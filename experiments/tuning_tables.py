"""Print the tables of docs/tuning.md and the README's Tuning section from experiments/studies/.

Run:  python experiments/tuning_tables.py   (after experiments/tune_studies.py and quadctl rank)
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONTROLLERS = ("ndob-afntsm", "pid", "ntsmc", "tsmc", "fgtsmc")


def iv(d: dict) -> str:
    if not d["n"]:
        return "n/a"
    return f"{d['mean']:.3g}" + ("" if d["half_width"] is None else f" ± {d['half_width']:.2g}")


def heldout_table(vehicle: str) -> str:
    lines = [f"| {vehicle} | training (study's draws) | training scenario, other draws | scenario {'1' if vehicle == 'paper' else 'crazyflie-1'} "
             f"| scenario {'2' if vehicle == 'paper' else 'crazyflie-2'} | roughness (training → held out) | feasible / candidates |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in CONTROLLERS:
        r = json.loads((HERE / "studies" / vehicle / f"{c}-{vehicle}-single.json").read_text())
        h = list(r["heldout"].values())
        failed = [f" ({x['failed']} failed)" if x["failed"] else "" for x in h]
        lines.append(f"| {c} | " + " | ".join(iv(x["esi"]) + f for x, f in zip(h, failed))
                     + f" | {h[0]['roughness']['mean']:.2f} → {h[1]['roughness']['mean']:.2f}, {h[2]['roughness']['mean']:.2f}, {h[3]['roughness']['mean']:.2f}"
                     + f" | {r['feasible']} / {r['candidates']} |")  # fmt: skip
    return "\n".join(lines)


def cost_table() -> str:
    cost = json.loads((HERE / "studies" / "cost.json").read_text())
    lines = ["| vehicle | run | wall | flights | flights/s | montecarlo, same run: flights, wall, flights/s |", "|---|---|---|---|---|---|"]
    for vehicle, runs in cost.items():
        for name, run in runs.items():
            if not isinstance(run, dict) or "wall_s" not in run:
                continue
            mc = run.get("montecarlo")
            mc_text = f"{mc['flights']}, {mc['wall_s']:.0f} s, {mc['flights_per_s']:.2f}" if mc else "—"
            lines.append(f"| {vehicle} | {name} studies | {run['wall_s']:.0f} s | {run['flights']} | {run['flights_per_s']:.2f} | {mc_text} |")
    return "\n".join(lines)


if __name__ == "__main__":
    for v in ("paper", "crazyflie"):
        print(heldout_table(v), end="\n\n")
    print(cost_table())
