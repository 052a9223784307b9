"""The conditions a study trains on and the held-out conditions its gains are judged on.

Training (:func:`training_conditions`): the two training scenarios of the vehicle, neither a paper
scenario — ``tuning`` (a hold, a figure-of-eight and a step) and ``tuning-steps`` (3-D steps of
2.1-2.4 m every 6 s), each with disturbances of its own (``crazyflie-tuning``, ``crazyflie-tuning-steps``:
them scaled like the paper's, quadctl.vehicle_scenarios) — from both of the paper's start states
(``origin``: at rest at the origin; ``reference``: on the first reference point), on ``samples``
Monte Carlo draws of :data:`TRAINING_PERTURBATIONS` (vehicle, disturbance and start) from
``default_rng([seed, sample id])``, the same draws for every candidate and every controller (common
random numbers).

Held out (:func:`heldout_conditions`): the same flights on draws of another seed (other vehicles,
disturbance phases and starts), and the vehicle's two paper scenarios from both starts on those
draws, which no study flies.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

from quadctl.bounds import check_flights
from quadctl.errors import require
from quadctl.montecarlo.sampling import Perturbations
from quadctl.scenarios import Scenario, get_scenario
from quadctl.scenarios.tuning import tuning_scenario  # noqa: F401  (quadctl.tuning.conditions.tuning_scenario, as before)

#: Monte Carlo draws of every training and held-out flight: the paper's 30 % inertia variation, 10 %
#: mass, the disturbance scaled by U(0.5, 1.5) and shifted by U(0, 2 pi) s, the start moved by up to
#: 0.2 m per axis and 0.05 rad (the same on every vehicle).
TRAINING_PERTURBATIONS = Perturbations(
    inertia_variation=0.3, mass_variation=0.1, disturbance_scale=(0.5, 1.5), disturbance_time_shift=(0.0, 2.0 * math.pi),
    start_offset=0.2, attitude_offset=0.05,
)  # fmt: skip
TRAINING_SEED = 20261217
HELDOUT_SEED = 20261218
#: The vehicle's training scenarios (quadctl/scenarios/tuning.py; the Crazyflie's: them scaled,
#: quadctl.vehicle_scenarios), registered scenarios.
TRAINING_SCENARIOS = {"paper": ("tuning", "tuning-steps"), "crazyflie": ("crazyflie-tuning", "crazyflie-tuning-steps")}
#: The paper's two start states, both trained on and both held out.
TRAINING_STARTS = ("origin", "reference")


@dataclasses.dataclass(frozen=True)
class Conditions:
    """Flights of one evaluation: every scenario from every start on sample ids ``0 .. samples-1`` of
    ``seed`` (:meth:`flights`, in that order)."""

    vehicle: str
    scenarios: tuple[str, ...]
    samples: int
    seed: int
    perturbations: Perturbations = TRAINING_PERTURBATIONS
    plant: str = "mujoco"
    starts: tuple[str, ...] = ("origin",)
    control_dt: float | None = None  # None: the physics step, 0.009 s

    def __post_init__(self) -> None:
        require(isinstance(self.samples, int) and self.samples >= 1, "samples", "an integer >= 1", self.samples)
        require(len(self.scenarios) >= 1, "scenarios", "at least one", self.scenarios)
        from quadctl.spec import STARTS

        require(len(self.starts) >= 1 and all(s in STARTS for s in self.starts), "starts", f"one or more of {', '.join(STARTS)}", self.starts)
        per = len(self.scenarios) * len(self.starts)
        check_flights(self.samples * per, "samples", self.samples, per, f"{per} flights a draw: scenarios x starts")
        from quadctl.plant.registry import PLANTS

        PLANTS.get(self.plant)  # an unknown plant (or one whose entry point fails) is one line before any flight, not every flight failing

    def fly_options(self, start: str) -> dict[str, Any]:
        options: dict[str, Any] = {"plant": self.plant, "start": start, "vehicle": self.vehicle}
        if self.control_dt is not None:
            options["control_dt"] = self.control_dt
        return options

    def flights(self) -> list[Flight]:
        """Every flight, in a fixed order (scenario, then start, then sample id); the scenarios as
        objects, so Dask workers need not have registered them."""
        return [Flight(get_scenario(s), start, i) for s in self.scenarios for start in self.starts for i in range(self.samples)]

    def jobs(self, controller: str, gains: Any = None) -> list[tuple]:
        """``quadctl.montecarlo.flight_row``'s arguments for every flight of :meth:`flights` (``gains``
        None: the vehicle's defaults, as ``quadctl fly`` flies them)."""
        extra = {} if gains is None else {"gains": gains}
        return [(controller, f.scenario, self.perturbations, self.seed, f.sample_id, {**self.fly_options(f.start), **extra}) for f in self.flights()]

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["scenarios"], d["starts"] = list(self.scenarios), list(self.starts)
        d["perturbations"] = self.perturbations.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Conditions:
        d = dict(d)
        if "start" in d:  # a study recorded before the conditions had several starts
            d["starts"] = (d.pop("start"),)
        return cls(**{**d, "scenarios": tuple(d["scenarios"]), "starts": tuple(d["starts"]), "perturbations": Perturbations.from_dict(d["perturbations"])})


class Flight(NamedTuple):
    scenario: Scenario
    start: str
    sample_id: int


def training_conditions(vehicle: str = "paper", *, samples: int = 3, seed: int = TRAINING_SEED, plant: str = "mujoco") -> Conditions:
    from quadctl.vehicles import get_vehicle

    get_vehicle(vehicle)
    require(vehicle in TRAINING_SCENARIOS, "vehicle", f"one with training scenarios ({', '.join(TRAINING_SCENARIOS)})", vehicle)
    return Conditions(vehicle=vehicle, scenarios=TRAINING_SCENARIOS[vehicle], samples=samples, seed=seed, plant=plant, starts=TRAINING_STARTS)


def heldout_conditions(training: Conditions, *, samples: int = 10, seed: int = HELDOUT_SEED) -> dict[str, Conditions]:
    """Named held-out evaluations of a study trained on ``training``: its flights on other draws,
    and each of the vehicle's paper scenarios from the training starts on other draws."""
    from quadctl.vehicles import get_vehicle

    require(seed != training.seed, "held-out seed", f"!= the training seed {training.seed}", seed)
    out = {"training flights, other draws": dataclasses.replace(training, samples=samples, seed=seed)}
    for s in get_vehicle(training.vehicle).scenarios:
        out[f"scenario {s}"] = dataclasses.replace(training, scenarios=(s,), samples=samples, seed=seed)
    return out
