"""The conditions a study trains on and the held-out conditions its gains are judged on.

Training (:func:`training_conditions`): the ``tuning`` scenario (neither paper scenario: a hold, a
figure-of-eight and a step with disturbances of their own; ``crazyflie-tuning`` is it scaled like the
paper's, quadctl.vehicles.scaling), on ``samples`` Monte Carlo draws of :data:`TRAINING_PERTURBATIONS`
(vehicle, disturbance and start) from ``default_rng([seed, sample id])``, the same draws for every
candidate and every controller (common random numbers).

Held out (:func:`heldout_conditions`): the same scenario on draws of another seed (other vehicles,
disturbance phases and starts), and the vehicle's two paper scenarios, which no study flies.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from quadctl.errors import require
from quadctl.montecarlo.sampling import Perturbations
from quadctl.scenarios import Piece, PiecewiseSignal, Scenario, Sinusoid, cosine, get_scenario

#: Monte Carlo draws of every training and held-out flight: the paper's 30 % inertia variation, 10 %
#: mass, the disturbance scaled by U(0.5, 1.5) and shifted by U(0, 2 pi) s, the start moved by up to
#: 0.2 m per axis and 0.05 rad (the same on every vehicle).
TRAINING_PERTURBATIONS = Perturbations(
    inertia_variation=0.3, mass_variation=0.1, disturbance_scale=(0.5, 1.5), disturbance_time_shift=(0.0, 2.0 * math.pi),
    start_offset=0.2, attitude_offset=0.05,
)  # fmt: skip
TRAINING_SEED = 20261217
HELDOUT_SEED = 20261218
#: The vehicle's training scenario (the paper vehicle's, or it scaled).
TRAINING_SCENARIOS = {"paper": "tuning", "crazyflie": "crazyflie-tuning"}


def tuning_scenario() -> Scenario:
    """Hold (1.5, -1, 1.5) m to 4 s; a figure-of-eight to 20 s; a step to (0, 0.5, 2.5) m held to 30 s.

    psi_d = -20 deg. Disturbances: sinusoids of other amplitudes, frequencies and phases than eqs. (78)/(79)
    to 12 s, then biases with ripple (the constant pieces test integral action / robustness). The
    scenario of experiments/tune_baselines.py (docs/baselines.md), moved here.
    """
    x = PiecewiseSignal((Piece(0.0, 1.5), Piece(4.0, 1.5, (Sinusoid(1.0, 0.8, -3.2),)), Piece(20.0, 0.0)))
    y = PiecewiseSignal((Piece(0.0, -1.0), Piece(4.0, -1.0, (Sinusoid(0.6, 1.6, -6.4),)), Piece(20.0, 0.5)))
    z = PiecewiseSignal((Piece(0.0, 1.5), Piece(4.0, 1.5, (Sinusoid(0.4, 0.5, -2.0),)), Piece(20.0, 2.5)))
    disturbance = (
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.6, 0.9, 0.4),)), Piece(12.0, 0.6, (Sinusoid(0.2, 1.3),)))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.6, 0.6),)), Piece(12.0, -0.5, (Sinusoid(0.3, 0.7),)))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.7, 1.2, 1.0),)), Piece(12.0, 0.6))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.4, 0.8),)), Piece(12.0, 0.4))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.4, 0.6),)), Piece(12.0, -0.4))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.4, 1.1),)), Piece(12.0, 0.3))),
    )
    return Scenario(
        name="tuning",
        description="Tuning: hold, figure-of-eight, step; own disturbances; 30 s (neither paper scenario)",
        duration=30.0,
        position=(x, y, z),
        yaw=PiecewiseSignal.constant(math.radians(-20.0)),
        disturbance=disturbance,
    )


# "tuning" and "crazyflie-tuning" (it scaled) are registered scenarios: quadctl.vehicles.scaling.


@dataclasses.dataclass(frozen=True)
class Conditions:
    """Flights of one evaluation: every scenario on sample ids ``0 .. samples-1`` of ``seed``."""

    vehicle: str
    scenarios: tuple[str, ...]
    samples: int
    seed: int
    perturbations: Perturbations = TRAINING_PERTURBATIONS
    plant: str = "mujoco"
    start: str = "origin"
    control_dt: float | None = None  # None: the physics step, 0.009 s

    def __post_init__(self) -> None:
        require(isinstance(self.samples, int) and self.samples >= 1, "samples", "an integer >= 1", self.samples)
        require(len(self.scenarios) >= 1, "scenarios", "at least one", self.scenarios)

    def fly_options(self) -> dict[str, Any]:
        options: dict[str, Any] = {"plant": self.plant, "start": self.start, "vehicle": self.vehicle}
        if self.control_dt is not None:
            options["control_dt"] = self.control_dt
        return options

    def flights(self) -> list[tuple[Scenario, int]]:
        """(scenario, sample id) of every flight, in a fixed order; the scenarios as objects, so Dask
        workers need not have registered them."""
        return [(get_scenario(s), i) for s in self.scenarios for i in range(self.samples)]

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["scenarios"] = list(self.scenarios)
        d["perturbations"] = self.perturbations.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Conditions:
        return cls(**{**d, "scenarios": tuple(d["scenarios"]), "perturbations": Perturbations.from_dict(d["perturbations"])})


def training_conditions(vehicle: str = "paper", *, samples: int = 3, seed: int = TRAINING_SEED, plant: str = "mujoco") -> Conditions:
    from quadctl.vehicles import get_vehicle

    get_vehicle(vehicle)
    require(vehicle in TRAINING_SCENARIOS, "vehicle", f"one with a training scenario ({', '.join(TRAINING_SCENARIOS)})", vehicle)
    return Conditions(vehicle=vehicle, scenarios=(TRAINING_SCENARIOS[vehicle],), samples=samples, seed=seed, plant=plant)


def heldout_conditions(training: Conditions, *, samples: int = 10, seed: int = HELDOUT_SEED) -> dict[str, Conditions]:
    """Named held-out evaluations of a study trained on ``training``: its scenarios on other draws,
    and each of the vehicle's paper scenarios on other draws."""
    from quadctl.vehicles import get_vehicle

    require(seed != training.seed, "held-out seed", f"!= the training seed {training.seed}", seed)
    out = {"training scenario, other draws": dataclasses.replace(training, samples=samples, seed=seed)}
    for s in get_vehicle(training.vehicle).scenarios:
        out[f"scenario {s}"] = dataclasses.replace(training, scenarios=(s,), samples=samples, seed=seed)
    return out
