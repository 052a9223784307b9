"""quadctl as a dm_control environment (and a Gymnasium one): learn on, or fly live, the paper's flights.

``quadctl.env.load(scenario, ..., action="wrench" | "rates" | "attitude")`` is the
``dm_control.rl.control.Environment`` of one scenario (its action at that command level,
:mod:`quadctl.env.levels`), on
the model, vehicle draw, disturbances, control step and divergence limits of ``quadctl fly``
(:mod:`quadctl.env.task`, :mod:`quadctl.env.physics`). ``quadctl.env.policy(name)`` flies a registered
controller through it (``quadctl.env.vector_policy(name, venv)``: one per vehicle of a vector environment), ``quadctl.env.record_episode(env, policy)`` stores any policy's episode as a
``FlightResult`` (:mod:`quadctl.env.policies`). Gymnasium: ``gymnasium.make("quadctl/Track-v0",
scenario="2")`` (registered when this package is imported; :mod:`quadctl.env.gym`), and N of it stepped
in one compiled call: ``gymnasium.make_vec("quadctl/Track-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` (:mod:`quadctl.env.vector`). A live flight in
dm_control's viewer: ``quadctl view`` (:mod:`quadctl.env.viewer`).
"""

from __future__ import annotations

from quadctl.env.physics import QuadrotorPhysics
from quadctl.env.policies import ControllerPolicy, RandomPolicy, VectorPolicy, policy, random_policy, record_episode, vector_policy
from quadctl.env.levels import load  # the task's load, with the action at a command level
from quadctl.env.task import OBSERVATIONS, PREVIEW, Reward, TrackingEnvironment, TrackingTask

GYM_ID = "quadctl/Track-v0"


def _register_gym() -> None:
    try:
        import gymnasium
    except ModuleNotFoundError:  # the 'gym' extra is not installed: importing quadctl.env.gym says so
        return

    if GYM_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ID, entry_point="quadctl.env.gym:TrackEnv", vector_entry_point="quadctl.env.vector:make_vector",
                           disable_env_checker=False)  # fmt: skip


_register_gym()

__all__ = ["load", "policy", "vector_policy", "VectorPolicy", "random_policy", "record_episode", "QuadrotorPhysics", "TrackingTask", "TrackingEnvironment", "Reward",
           "ControllerPolicy", "RandomPolicy", "OBSERVATIONS", "PREVIEW", "GYM_ID"]  # fmt: skip
