"""Where each ESI cell comes from the flown error split by its sources.

Per controller and scenario, one flight per source with only that source acting — the trajectory alone
(every disturbance zero), then the trajectory with one disturbance group added: d_x, d_y, d_z, and the
attitude disturbances d_phi, d_theta, d_psi together — beside the full flight. The error signals give

    e_trajectory = e(trajectory alone),    e_k = e(trajectory + source k) - e_trajectory,
    r = e_full - e_trajectory - sum_k e_k        (what the sources do together beyond their sum)

and the share of a source in ESI = sum over the steady windows of e_k e_full dt (eq. (80) projected on
e_full). The shares and the residual's share add up to the flown ESI exactly (an identity of the sums,
to rounding); how far the loop is from superposition is the residual's share, reported beside the
others rather than folded into them. Each source flight uses the same vehicle, seed, timing and start.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadctl.batch import fly_many
from quadctl.metrics import ESI_STATES, window_mask
from quadctl.scenarios import get_scenario
from quadctl.scenarios.scenario import Scenario
from quadctl.trajectories.signals import PiecewiseSignal

# source name -> the disturbance rows (d_x, d_y, d_z, d_phi, d_theta, d_psi) it keeps
SOURCES: dict[str, tuple[int, ...]] = {"d_x": (0,), "d_y": (1,), "d_z": (2,), "attitude disturbances": (3, 4, 5)}
TRAJECTORY = "trajectory"
RESIDUAL = "together (residual)"


def with_disturbances(scenario: Scenario, keep: tuple[int, ...]) -> Scenario:
    """The scenario with every disturbance row outside ``keep`` set to zero."""
    zero = PiecewiseSignal.constant(0.0)
    rows = tuple(signal if i in keep else zero for i, signal in enumerate(scenario.disturbance))
    return dataclasses.replace(scenario, disturbance=rows)


def source_scenarios(scenario: Scenario) -> dict[str, Scenario]:
    """The flights a decomposition needs, by label: "full", TRAJECTORY and each of SOURCES."""
    return {"full": scenario, TRAJECTORY: with_disturbances(scenario, ()), **{s: with_disturbances(scenario, rows) for s, rows in SOURCES.items()}}


@dataclass(frozen=True)
class Decomposition:
    controller: str
    scenario: str
    start: str
    flown: dict[str, float]  # ESI of the full flight per state
    shares: dict[str, dict[str, float]]  # source (trajectory, each of SOURCES, residual) -> state -> share

    def total(self, state: str) -> float:
        return sum(share[state] for share in self.shares.values())


def decompose(results: dict[str, object], controller: str, scenario: str, start: str = "origin") -> Decomposition:
    """Shares from the flights ``results`` keyed "full", TRAJECTORY and each of SOURCES."""
    full = results["full"]
    mask = window_mask(full.time, [tuple(w) for w in full.info["steady_windows"]])
    errors = {name: r.tracking_errors() for name, r in results.items()}
    flown, shares = {}, {name: {} for name in (TRAJECTORY, *SOURCES, RESIDUAL)}
    for state in ESI_STATES:
        e_full = errors["full"][state][mask]
        base = errors[TRAJECTORY][state][mask]
        parts = {TRAJECTORY: base, **{name: errors[name][state][mask] - base for name in SOURCES}}
        parts[RESIDUAL] = e_full - sum(parts.values())
        flown[state] = float(np.sum(e_full * e_full) * full.dt)
        for name, part in parts.items():
            shares[name][state] = float(np.sum(part * e_full) * full.dt)
    return Decomposition(controller, scenario, start, flown, shares)


def run_decomposition(controllers=("ndob-afntsm",), scenarios=("1", "2"), starts=("origin", "reference"), *,
                      processes: int | None = None, **options) -> list[Decomposition]:  # fmt: skip
    """Fly every source flight of every (controller, scenario, start); ``options`` go to each flight."""
    keys, jobs = [], []
    for controller in controllers:
        for name in scenarios:
            for start in starts:
                for label, scen in source_scenarios(get_scenario(name)).items():
                    keys.append((controller, name, start, label))
                    jobs.append(dict(controller=controller, scenario=scen, start=start, **options))
    flights = fly_many(jobs, processes=processes)
    grouped: dict[tuple[str, str, str], dict[str, object]] = {}
    for (*case, label), result in zip(keys, flights):
        grouped.setdefault(tuple(case), {})[label] = result
    return [decompose(results, *case) for case, results in grouped.items()]


def append_decomposition(tables: str | Path, **kwargs) -> Path:
    """Fly the decomposition (``kwargs`` to :func:`run_decomposition`) and append it to ``tables`` atomically."""
    path = Path(tables)
    text = path.read_text() if path.exists() else ""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text.rstrip("\n") + "\n\n" + decomposition_markdown(run_decomposition(**kwargs)) + "\n")
    os.replace(tmp, path)
    return path


def decomposition_markdown(decompositions: list[Decomposition]) -> str:
    lines = ["## Where each ESI comes from (source decomposition)", "",
             "Share of a source = sum over the steady windows of e_k * e_full * dt, with e_k the error that source adds",
             "to the trajectory-alone flight (quadctl/studies/decomposition.py). The rows add up to the flown ESI to",
             "rounding; 'together (residual)' is what the sources do jointly beyond their sum (the loop's departure",
             "from superposition). Shares can be negative: a source that cancels part of another's error. MuJoCo plant,",
             "default timing, seed 0.", ""]  # fmt: skip
    for d in decompositions:
        lines += [f"### {d.controller}, scenario {d.scenario}, start {d.start} (ESI, m^2 s / rad^2 s)", "",
                  "| source | " + " | ".join(f"ESI {s}" for s in ESI_STATES) + " |", "|" + "---|" * (len(ESI_STATES) + 1)]  # fmt: skip
        for name, share in d.shares.items():
            lines.append(f"| {name} | " + " | ".join(f"{share[s]:.3g}" for s in ESI_STATES) + " |")
        lines.append("| **sum** | " + " | ".join(f"{d.total(s):.3g}" for s in ESI_STATES) + " |")
        lines.append("| **flown** | " + " | ".join(f"{d.flown[s]:.3g}" for s in ESI_STATES) + " |")
        lines.append("")
    return "\n".join(lines)


__all__ = [
    "SOURCES",
    "Decomposition",
    "append_decomposition",
    "decompose",
    "decomposition_markdown",
    "run_decomposition",
    "source_scenarios",
    "with_disturbances",
]
