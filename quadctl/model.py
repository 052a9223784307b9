"""Build the MuJoCo models of models/*.xml, nominal or perturbed, through a validated path.

Perturbed vehicles (mass, inertia, drag) are written into an ``mujoco.MjSpec`` and compiled, so MuJoCo's
own checks (positive mass, inertia triangle inequality) apply; ``model.body_inertia`` is never written.
The one field written after compiling is the free joint's per-dof damping, which MJCF cannot express
(joint damping is one scalar per joint); it is computed from the validated :class:`VehicleParams`.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import mujoco
import numpy as np

from quadctl.errors import ConfigError, UnknownNameError, require
from quadctl.paper_values import PAPER_TIMESTEP  # s, the paper's Simulink fixed step (with RK4)
from quadctl.params import (
    PAPER_VEHICLE,
    DRAG_ANGULAR_FIELD,
    DRAG_LINEAR_FIELD,
    VEHICLE_BODY,
    VehicleParams,
    params_from_model,
)

#: Model variants of the paper's vehicle: name -> MJCF file in models/ (other vehicles: quadctl.vehicles).
MODEL_FILES = {"body": "quadrotor.xml", "rotors": "quadrotor_rotors.xml"}


def models_dir() -> Path:
    """The folder of MJCF files: $QUADCTL_MODELS, else the models/ shipped with the package.

    The shipped folder is quadctl/_data/models in a wheel, the checkout's models/ in an editable install
    (see :mod:`quadctl.resources`); the working directory does not matter.
    """
    override = os.environ.get("QUADCTL_MODELS")
    if override:
        path = Path(override)
        if not path.is_dir():
            raise ConfigError(f"model folder {str(path)!r} does not exist (set QUADCTL_MODELS to the models/ folder)")
        return path
    from quadctl.resources import data_dir

    try:
        return data_dir("models")
    except ConfigError as exc:
        raise ConfigError(f"{exc} (or set QUADCTL_MODELS to a models/ folder)") from None


def drawn_variant(plant: str) -> str:
    """The model variant a flight on ``plant`` is drawn from (videos, recordings): "rotors" for the
    rotors plants ("rotors", "rotors-motors": one model), else "body"."""
    return "rotors" if plant.startswith("rotors") else "body"


def model_path(variant: str = "body", vehicle: str = PAPER_VEHICLE) -> Path:
    """The MJCF file of ``vehicle``'s model ``variant`` (quadctl.vehicles)."""
    from quadctl.vehicles import get_vehicle

    if variant not in MODEL_FILES:
        raise UnknownNameError("model variant", variant, list(MODEL_FILES))
    path = models_dir() / get_vehicle(vehicle).model_file(variant)
    if not path.is_file():
        what = "is not a file" if os.path.lexists(path) else "does not exist"
        raise ConfigError(f"vehicle {vehicle!r} model {variant!r}: {str(path)!r} {what} (the models folder: $QUADCTL_MODELS or quadctl's own)")
    return path


def build_model(
    variant: str = "body",
    *,
    params: VehicleParams | None = None,
    timestep: float = PAPER_TIMESTEP,
    vehicle: str | None = None,
    pictures: bool = True,
) -> tuple[mujoco.MjModel, VehicleParams]:
    """Compile a model variant of a vehicle, optionally with another mass, inertia and drag.

    The vehicle is ``vehicle``, else the one ``params`` names, else the paper's (quadctl.vehicles).
    ``pictures`` False: the model without its textures, which only rendering reads (the floor's
    512 x 512 checker is half of compiling the model; the physics is the same number for number).
    Returns the compiled model and the parameters read back from it (the single copy of the numbers).
    """
    require(np.isfinite(timestep) and timestep > 0.0, "timestep", "> 0 s", timestep)
    name = vehicle if vehicle is not None else (params.name if params is not None else PAPER_VEHICLE)
    if params is not None and params.name != name:
        raise ConfigError(f"params are of vehicle {params.name!r}, the model asked for is {name!r}")
    spec = _parsed(model_path(variant, name))
    spec.option.timestep = float(timestep)
    if not pictures:
        for material in spec.materials:
            material.textures = [""] * len(material.textures)
        for texture in list(spec.textures):
            spec.delete(texture)
    if params is not None:
        body = spec.body(VEHICLE_BODY)
        body.mass = float(params.mass)
        body.inertia = [float(v) for v in params.inertia]
        spec.numeric(DRAG_LINEAR_FIELD).data = [float(v) for v in params.drag_linear]
        spec.numeric(DRAG_ANGULAR_FIELD).data = [float(v) for v in params.drag_angular]
        spec.option.gravity = [0.0, 0.0, -float(params.gravity)]
        if variant == "body":
            for name, low, high in zip(("U1", "U2", "U3", "U4"), params.limits.lower(), params.limits.upper()):
                spec.actuator(name).ctrlrange = [low, high]
    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo's compiler rejects invalid inertia, mass, ...
        raise ConfigError(f"MuJoCo rejected the vehicle model: {exc}") from exc
    read = params_from_model(model)
    _apply_drag(model, read)
    return model, read


_PARSED: dict[str, tuple[int, mujoco.MjSpec]] = {}  # file -> (its version, its parsed spec)
_PARSED_LOCK = threading.Lock()  # a sweep's threads build their vehicles at once


def _parsed(path: Path) -> mujoco.MjSpec:
    """A copy of the MJCF file's ``MjSpec``, each version of the file parsed once (every vehicle of a
    sweep is an edit of the same file); the copy is the caller's to edit and compile."""
    version = path.stat().st_mtime_ns
    with _PARSED_LOCK:
        kept = _PARSED.get(str(path))
        if kept is None or kept[0] != version:
            kept = _PARSED[str(path)] = (version, mujoco.MjSpec.from_file(str(path)))
        return kept[1].copy()


def _apply_drag(model: mujoco.MjModel, params: VehicleParams) -> None:
    """eq. (6) drag as free-joint damping: force -m*k_i*xdot_i (world), torque -k_{3+i}*omega_i (body)."""
    joint = model.body(VEHICLE_BODY).jntadr[0]
    dof = model.jnt_dofadr[joint]
    m = params.mass
    model.dof_damping[dof : dof + 6] = [m * k for k in params.drag_linear] + list(params.drag_angular)


def perturbed_params(
    nominal: VehicleParams,
    rng: np.random.Generator,
    *,
    inertia_variation: float = 0.3,
    mass_variation: float = 0.0,
    max_draws: int = 1000,
) -> VehicleParams:
    """A random vehicle: each principal moment scaled by U(1 - v, 1 + v), mass by U(1 - w, 1 + w).

    The paper's "30% random variation in moment of inertia" is read as independent per-axis uniform
    factors in [0.7, 1.3]. Draws that break the triangle inequality (no real body has them; MuJoCo's
    compiler rejects them) are redrawn from the same stream, so a seed still gives one vehicle.
    """
    require(0.0 <= inertia_variation < 1.0, "inertia_variation", "in [0, 1)", inertia_variation)
    require(0.0 <= mass_variation < 1.0, "mass_variation", "in [0, 1)", mass_variation)
    mass = nominal.mass * (1.0 + rng.uniform(-mass_variation, mass_variation)) if mass_variation else nominal.mass
    for _ in range(max_draws):
        factors = 1.0 + rng.uniform(-inertia_variation, inertia_variation, size=3)
        inertia = tuple(float(j * f) for j, f in zip(nominal.inertia, factors))
        a, b, c = inertia
        if a + b >= c and a + c >= b and b + c >= a:
            return nominal.replace(mass=float(mass), inertia=inertia)
    raise ConfigError(f"inertia_variation {inertia_variation} gave no physical inertia in {max_draws} draws")
