"""What a study minimises, from the Monte Carlo rows of one candidate's flights.

* **ESI** (tracking): the mean over the flights of sum_s w_s ESI_s (eq. (80), Remark 6's steady
  windows), weights :attr:`Objective.weights` (default 1 on x, y, z and 0 on the angles: position
  tracking, which the paper ranks first). A flight that diverges or errs counts as
  :attr:`Objective.failed_esi` (1000 m^2 s by default, a mean error of 5.8 m over the 30 s tuning
  flight: worse than any flight that stays up), so the optimiser
  sees how many failed, and the candidate is infeasible.
* **Roughness** (input smoothness, eq. (81)): IADU_i / (U_i,max T) of the torques u2..u4, the number of
  full-scale torque swings per second of flight, scale-free across vehicles; the largest of the three
  channels, averaged over the flights.
* **The guard**: a candidate is feasible when no flight failed and its roughness is at most
  :attr:`Objective.roughness_cap` (2 swings/s; on the paper vehicle's tuning flights the grid-tuned
  PID, TSMC and FGTSMC make 0.9-1.8, NTSMC 7-10 and the paper-gain NDOB-AFNTSM 6.5-6.9, its yaw
  limit cycle at the 0.009 s step): chattering is not rewarded.

Single-objective studies minimise ESI with the guard as Optuna's constraint (TPE); CMA-ES takes no
constraints, so it minimises the :func:`penalised` ESI instead (the guard as a graded penalty).
Multi-objective ones minimise (ESI, roughness) and keep the Pareto front of the flights that did not fail.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from quadctl.errors import require
from quadctl.metrics import ESI_STATES

TORQUES = ("u2", "u3", "u4")


@dataclasses.dataclass(frozen=True)
class Objective:
    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)  # on ESI x, y, z, phi, theta, psi
    roughness_cap: float = 2.0  # full-scale torque swings per second (max over u2..u4)
    failed_esi: float = 1000.0  # m^2 s: the weighted ESI a failed flight counts as

    def __post_init__(self) -> None:
        require(len(self.weights) == len(ESI_STATES), "weights", f"{len(ESI_STATES)} values ({', '.join(ESI_STATES)})", self.weights)
        require(all(math.isfinite(w) and w >= 0.0 for w in self.weights) and sum(self.weights) > 0.0, "weights", ">= 0, not all 0", self.weights)
        require(math.isfinite(self.roughness_cap) and self.roughness_cap > 0.0, "roughness_cap", "> 0 swings/s", self.roughness_cap)
        require(math.isfinite(self.failed_esi) and self.failed_esi > 0.0, "failed_esi", "> 0", self.failed_esi)

    def to_dict(self) -> dict[str, Any]:
        return {"weights": list(self.weights), "roughness_cap": self.roughness_cap, "failed_esi": self.failed_esi}


@dataclasses.dataclass(frozen=True)
class Score:
    esi: float  # mean weighted ESI (failed flights counted as failed_esi)
    roughness: float  # mean over the flights that did not fail (inf when all failed)
    failed: int  # flights that diverged or raised
    flights: int
    feasible: bool

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def weighted_esi(row: Mapping[str, Any], weights: Sequence[float]) -> float:
    return float(sum(w * float(row[f"esi_{s}"]) for s, w in zip(ESI_STATES, weights) if w))


def roughness(row: Mapping[str, Any], torque_max: Sequence[float], duration: float) -> float:
    """max over u2..u4 of IADU_i / (U_i,max T): full-scale torque swings per second."""
    return max(float(row[f"iadu_{u}"]) / (lim * duration) for u, lim in zip(TORQUES, torque_max))


def score(rows: Sequence[Mapping[str, Any]], objective: Objective, *, torque_max: Sequence[float], durations: Sequence[float]) -> Score:
    """The :class:`Score` of one candidate from its flights' rows (``durations``: each flight's, s)."""
    require(len(rows) >= 1 and len(rows) == len(durations), "rows", "one per flight, at least one", len(rows))
    esi, rough, failed = [], [], 0
    for row, duration in zip(rows, durations):
        if row["status"] == "ok":
            esi.append(weighted_esi(row, objective.weights))
            rough.append(roughness(row, torque_max, duration))
        else:
            failed += 1
            esi.append(objective.failed_esi)
    mean_rough = sum(rough) / len(rough) if rough else math.inf
    feasible = failed == 0 and mean_rough <= objective.roughness_cap
    return Score(esi=sum(esi) / len(esi), roughness=mean_rough, failed=failed, flights=len(rows), feasible=feasible)


def penalised(s: Score, objective: Objective) -> float:
    """The guard as a penalty, for a sampler without constraints (CMA-ES): the weighted ESI plus
    ``failed_esi`` per relative excess of the roughness over the cap,
    ESI + failed_esi * max(0, roughness - cap) / cap.

    Failed flights are in the ESI already (each counts ``failed_esi``); the roughness term is graded, so
    the sampler is pulled back inside the guard (1 % over the cap costs 10 m^2 s at the default 1000,
    more than any flight that stays up makes), and it is 0 for every feasible candidate, whose value is
    its ESI. The winner is still the feasible candidate of least ESI (the penalty steers, it does not
    choose). All flights failed (roughness inf): the ESI alone, failed_esi."""
    over = s.roughness - objective.roughness_cap
    return s.esi + (objective.failed_esi * over / objective.roughness_cap if math.isfinite(over) and over > 0.0 else 0.0)
