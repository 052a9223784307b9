"""Vehicles by name: the MJCF model a flight compiles, the vehicle's own scenarios and default gains.

``--vehicle NAME`` (fly, compare, montecarlo, tune, rank, view, reproduce, ``quadctl.env.load(vehicle=)``) picks one. A
:class:`Vehicle` names its MJCF files per model variant ("body": U1..U4 at the centre of mass;
"rotors": four rotors, where the vehicle has one), its flights of the paper's two scenarios, its
motor model (the rotor speed lag of ``--plant rotors-motors``, where one is published), and a folder of
gains files (``<controller>.toml``, the output of a recorded study, experiments/) that
replace a controller's dataclass defaults when it flies this vehicle. The numbers themselves live only
in the MJCF: :func:`quadctl.params.params_from_model` reads them, and its ``<text
name="quadctl_vehicle">`` says which vehicle a compiled model is, so a perturbed draw of it
(:class:`quadctl.params.VehicleParams` with ``name``) compiles the same file again.

Built in: ``paper`` (Wei & Jiang 2023's 1.5 kg frame, models/quadrotor.xml; the baselines' gains
files gains/paper/ are the grid study of experiments/tune_baselines.py, equal to the dataclass
defaults; NDOB-AFNTSM has none: it flies the paper's gains) and ``crazyflie`` (Bitcraze Crazyflie
2.x, models/crazyflie.xml and its X frame of rotors models/crazyflie_rotors.xml; sources in the
files and docs/vehicles.md; gains/crazyflie/ from experiments/tune_studies.py; its motor model the
time constant identified by Eschmann et al. 2024, docs/vehicles.md). Users add
theirs with :func:`register_vehicle` or the entry-point group ``quadctl.vehicles``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from quadctl.errors import ConfigError, require
from quadctl.mixer import MotorModel
from quadctl.params import PAPER_VEHICLE
from quadctl.registry import Registry

GAINS_DIR = Path(__file__).resolve().parent / "gains"


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """One vehicle: ``models`` variant -> MJCF file name in models/, ``scenarios`` its flights of the
    paper's scenarios 1 and 2, ``gains`` a folder of default gains files (None: the controllers' own),
    ``motors`` the rotor speed dynamics of the "rotors-motors" plant (None: that plant is refused)."""

    name: str
    summary: str
    models: Mapping[str, str]
    scenarios: tuple[str, ...]
    gains: Path | None = None
    motors: MotorModel | None = None

    def model_file(self, variant: str) -> str:
        if variant not in self.models:
            raise ConfigError(f"vehicle {self.name!r} has no {variant!r} model (it has: {', '.join(self.models)})")
        return self.models[variant]

    def gains_file(self, controller: str) -> Path | None:
        """The shipped gains file of ``controller`` for this vehicle, if there is one."""
        if self.gains is None:
            return None
        path = self.gains / f"{controller}.toml"
        return path if path.is_file() else None

    def motor_model(self) -> MotorModel:
        """The motor model of ``--plant rotors-motors``; one line if the vehicle has none."""
        if self.motors is None:
            raise ConfigError(
                f"vehicle {self.name!r} has no motor model: --plant rotors-motors needs a published rotor time constant (docs/vehicles.md); fly --plant rotors"
            )
        return self.motors


def _adapt(name: str, loaded: Any) -> Vehicle:
    if not isinstance(loaded, Vehicle):
        raise ConfigError(f"entry point {name!r} of quadctl.vehicles must name a quadctl.vehicles.Vehicle, got {loaded!r}")
    _check_model_names(loaded)
    return loaded


def _check_model_names(vehicle: Vehicle) -> None:
    """Each model is a file name inside the models folder (quadctl.model.models_dir): a path that
    leads elsewhere (``../``, an absolute path, a folder) is refused when the vehicle is registered."""
    for variant, name in dict(vehicle.models).items():
        ok = isinstance(name, str) and name not in ("", ".", "..") and Path(name).name == name and "\\" not in name and not name.startswith(".")
        if not ok:
            raise ConfigError(f"vehicle {vehicle.name!r} model {variant!r} must be a file name in quadctl's models folder, got {name!r}")


VEHICLES: Registry[Vehicle] = Registry("vehicle", adapt=_adapt)


def register_vehicle(vehicle: Vehicle, *, replace: bool = False) -> Vehicle:
    require(isinstance(vehicle, Vehicle), "vehicle", "a quadctl.vehicles.Vehicle", vehicle)
    require("body" in vehicle.models, f"vehicle {vehicle.name!r} models", 'a "body" variant (U1..U4 actuators)', dict(vehicle.models))
    _check_model_names(vehicle)
    return VEHICLES.register(vehicle.name, vehicle, replace=replace)


def get_vehicle(name: str) -> Vehicle:
    return VEHICLES.get(name)


def vehicle_names() -> list[str]:
    return VEHICLES.names()


register_vehicle(Vehicle(PAPER_VEHICLE, "Wei & Jiang (2023): 1.5 kg, J = (0.0211, 0.0212, 0.0366) kg m^2, eq. (76) limits",
                         {"body": "quadrotor.xml", "rotors": "quadrotor_rotors.xml"}, ("1", "2"), GAINS_DIR / PAPER_VEHICLE, MotorModel()))  # fmt: skip
#: The Crazyflie's rotor speed lag: tau = 0.072 s, the first-order motor time constant identified by Eschmann
#: et al. 2024 (arXiv:2404.07837; RotorPy's value since its PR #35), b = k_f = 2.3e-8 N s^2 (speed_max 2500 rad/s)
CRAZYFLIE_MOTORS = MotorModel(time_constant=0.072, thrust_coefficient=2.3e-8)
register_vehicle(Vehicle("crazyflie", "Bitcraze Crazyflie 2.x: 27 g, J = (16.6, 16.7, 29.3) 1e-6 kg m^2 (Förster 2015), X frame d = 46 mm",
                         {"body": "crazyflie.xml", "rotors": "crazyflie_rotors.xml"}, ("crazyflie-1", "crazyflie-2"), GAINS_DIR / "crazyflie", CRAZYFLIE_MOTORS))  # fmt: skip


__all__ = ["VEHICLES", "Vehicle", "register_vehicle", "get_vehicle", "vehicle_names"]
