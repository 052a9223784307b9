"""MujocoPlant's models: every plant owns its model, whether its vehicle was compiled for it or kept."""

from __future__ import annotations

import numpy as np

from quadctl.params import VehicleParams
from quadctl.plant import MujocoPlant


def test_every_plant_owns_its_model() -> None:
    """Plants of one vehicle, flown once, twice and more (compiled for the plant, then kept and copied),
    never share a model: a write into one plant's model reaches no other plant, built before or after."""
    vehicle = VehicleParams(mass=1.61, inertia=(0.0203, 0.0227, 0.0351))  # a vehicle no other test flies
    plants = [MujocoPlant(params=vehicle) for _ in range(4)]
    assert len({id(p.model) for p in plants}) == 4
    assert all(p.params == vehicle for p in plants)
    plants[0].model.body_mass[1] = 9.0
    plants[2].model.opt.gravity[2] = -1.0
    later = MujocoPlant(params=vehicle)
    for plant in (plants[1], plants[3], later):
        assert plant.model.body_mass[1] == vehicle.mass
        np.testing.assert_array_equal(plant.model.opt.gravity, [0.0, 0.0, -vehicle.gravity])
    assert later.model.ntex == 0  # a plant renders nothing: its model leaves the textures out
