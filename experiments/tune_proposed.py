"""The fairness check of docs/baselines.md: NDOB-AFNTSM tuned by the baselines' own rule.

The baselines were tuned (experiments/tune_baselines.py); NDOB-AFNTSM flies the paper's gains. To see
whether the comparison favours the tuned side, this script gives NDOB-AFNTSM the same treatment —
same tuning flight and vehicles, same budget (120 candidates over 4 knobs), same search, cost and
IADU guard — and then flies both gain sets through the paper's scenarios. The tuned gains are NOT the
controller's defaults (those stay the paper's); they are written to experiments/proposed_tuned_gains.json.

Knobs (boxes of ~1.5-2 decades around the paper's values, like the baselines'): the position surface's
alpha (all three axes), the position switching gain eta, the attitude surface's alpha, and a factor on
the attitude reaching gains varphi = (15, 15, 75) 1/s.

    python experiments/tune_proposed.py [--processes 2]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import tune_baselines as tb

from quadctl.batch import fly_many
from quadctl.controllers.ndob_afntsm import NdobAfntsmGains

NAME = "ndob-afntsm"
PAPER = NdobAfntsmGains()
KNOBS = (
    tb.Knob("alpha_position", 0.2, 10.0),
    tb.Knob("eta_position", 0.5, 20.0),
    tb.Knob("alpha_attitude", 0.5, 30.0),
    tb.Knob("varphi_factor", 0.1, 3.0),
)


def build(k: dict[str, float]) -> NdobAfntsmGains:
    r = lambda v: round(v, 6)  # noqa: E731
    return NdobAfntsmGains(
        alpha_position=(r(k["alpha_position"]),) * 3,
        eta_position=(r(k["eta_position"]),) * 3,
        alpha_attitude=(r(k["alpha_attitude"]),) * 3,
        varphi=tuple(r(v * k["varphi_factor"]) for v in PAPER.varphi),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("proposed_tuned_gains.json"))
    args = ap.parse_args()
    began = time.perf_counter()
    tb.SPACES[NAME] = (KNOBS, build)  # index 4: the baselines' random streams (0-3) are untouched
    seeds = tb.tuning_seeds()
    refs = [tb.summarize(r) for r in fly_many([tb.flight_job(NAME, None, s) for s in seeds], processes=args.processes)]
    ctx = {"seeds": seeds, "caps": [{u: tb.GUARD_FACTOR * ref["iadu"][u] for u in tb.INPUTS} for ref in refs]}
    out = tb.tune(NAME, ctx, args.processes)
    best = out["best"]
    paper_cost = sum(r["esi_position"] for r in refs) / len(refs)
    print(f"paper gains: cost {paper_cost:.4f}; tuned #{best['index']}: cost {best['cost']:.4f}")
    print("  knobs: " + ", ".join(f"{k} {v:.4g}" for k, v in best["knobs"].items()))
    print(tb.table(out["rows"], 5))

    tuned = build(best["knobs"])
    jobs = [dict(controller=NAME, scenario=s, gains=g) for s in ("1", "2") for g in (None, tuned)]
    results = fly_many(jobs, processes=args.processes)
    print("\n| scenario | gains | ESI x | ESI y | ESI z | ESI phi | ESI theta | IAU u2 | IAU u3 | IAU u4 | IADU u2 | IADU u3 | IADU u4 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for job, r in zip(jobs, results):
        m = r.metrics()
        label = "paper" if job["gains"] is None else "tuned"
        cells = [f"{m.esi[s]:.4f}" for s in ("x", "y", "z", "phi", "theta")] + [f"{m.iau[u]:.3f}" for u in ("u2", "u3", "u4")]
        cells += [f"{m.iadu[u]:.1f}" for u in ("u2", "u3", "u4")]
        print(f"| {job['scenario']} | {label} | " + " | ".join(cells) + " |")
        rows.append({"scenario": job["scenario"], "gains": label, "status": r.status, "esi": m.esi, "iau": m.iau, "iadu": m.iadu})
    report: dict[str, Any] = {"paper_cost": paper_cost, "best": best, "gains": tb._plain(asdict(tuned)), "scenarios": rows}
    args.out.write_text(json.dumps(tb._finite(report), indent=1) + "\n")
    print(f"\nwrote {args.out} ({time.perf_counter() - began:.0f} s)")


if __name__ == "__main__":
    main()
