"""Ablations behind docs/paper-notes.md: each choice the paper leaves open, flown both ways.

Run: python experiments/paper_choices.py [--out results/paper_choices.md]
NDOB-AFNTSM on the MuJoCo plant, 30% inertia variation (seed 0), start at the origin unless varied.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from quadctl.batch import fly_many
from quadctl.metrics import ESI_STATES

CASES = {
    "control rate": [
        ("zoh 0.009 s (default)", {}),
        ("zoh 0.0045 s", {"physics_dt": 0.0045}),
        ("fast 0.0009 s", {"physics_dt": 0.0009}),
        ("physics 0.0009 s, control 0.009 s", {"physics_dt": 0.0009, "control_dt": 0.009}),
    ],
    "switching": [
        ("tanh(s/1) (default)", {}),
        ("tanh(s/0.1)", {"gains_overrides": {"boundary_layer": 0.1}}),
        ("sign(s)", {"gains_overrides": {"switching": "sign"}}),
        ("tanh(s/0.1), fast", {"gains_overrides": {"boundary_layer": 0.1}, "physics_dt": 0.0009}),
    ],
    "compensator (15)": [
        ("continuous (default)", {}),
        ("printed |delta|^2", {"gains_overrides": {"compensator_form": "printed"}}),
        ("proof |delta_hat|^2", {"gains_overrides": {"compensator_form": "proof"}}),
    ],
    # docs/paper-notes.md #22: tanh width x epsilon x what the NDOB is fed
    "readings": [
        (f"tanh(s/{bl:g}), eps {eps:g}, {inp}", {"gains_overrides": {"boundary_layer": bl, "observer_bandwidth": eps, "observer_input": inp}})
        for bl in (1.0, 0.3, 0.1) for eps in (5.0, 20.0) for inp in ("measured", "commanded")
    ],
    "start state": [
        ("origin (default)", {}),
        ("reference", {"start": "reference"}),
    ],
    "plant": [
        ("mujoco (default)", {}),
        ("eq. (6) analytic", {"plant": "analytic"}),
        ("rotors (eq. (5) mixer)", {"plant": "rotors"}),
    ],
}


def job(scenario: str, options: dict) -> dict:
    from quadctl.controllers import make_gains

    options = dict(options)
    overrides = options.pop("gains_overrides", None)
    gains = make_gains("ndob-afntsm", **overrides) if overrides else None
    return dict(controller="ndob-afntsm", scenario=scenario, gains=gains, **options)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("results/paper_choices.md"))
    args = ap.parse_args()
    rows, jobs = [], []
    for study, cases in CASES.items():
        for label, options in cases:
            for scenario in ("1", "2"):
                rows.append((study, label, scenario))
                jobs.append(job(scenario, options))
    results = fly_many(jobs)
    lines = ["| study | case | scen | status | " + " | ".join(f"ESI {s}" for s in ESI_STATES) + " | IAU u2 | IAU u3 | IAU u4 | IADU u2 | IADU u3 | IADU u4 | sat % |", "|" + "---|" * 17]
    for (study, label, scenario), r in zip(rows, results):
        m = r.metrics()
        cells = [f"{m.esi[s]:.4f}" for s in ESI_STATES] + [f"{m.iau[u]:.3f}" for u in ("u2", "u3", "u4")] + [f"{m.iadu[u]:.1f}" for u in ("u2", "u3", "u4")]
        lines.append(f"| {study} | {label} | {scenario} | {r.status} | " + " | ".join(cells) + f" | {100 * m.saturated_fraction:.1f} |")
    text = "\n".join(lines) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
