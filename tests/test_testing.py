"""quadctl.testing: the conformance checks pass for every built-in part, and each broken contract
fails with one message naming it."""

from __future__ import annotations

import dataclasses
import math

import pytest

from quadctl.controllers import BUILTIN_CONTROLLERS, Controller
from quadctl.controllers.pid import Pid, PidGains
from quadctl.errors import ConfigError
from quadctl.plant.analytic import Eq6Plant
from quadctl.signals import Signal
from quadctl.state import Command
from quadctl.testing import ContractError, check_controller, check_plant, check_stage

pytestmark = pytest.mark.flight

#: Each built-in stage with parameters that make it act within the checks' 2.5 s flight.
BUILTIN_STAGES = {
    "sensor-noise": {"position": 0.01, "rate": 0.01},
    "sensor-bias": {"bias": {"z": 0.05, "phi": 0.01}},
    "sensor-dropout": {"start": 0.5, "end": 1.0},
    "sensor-drift": {"position": 0.01},
    "sensor-latency": {"steps": 2},
    "sensor-rate": {"period": 0.018},
    "stuck-actuator": {"channel": "u2", "start": 1.0},
    "torque-limit": {"channel": "u3", "limit": 0.1, "start": 1.0},
    "push": {"start": 1.0, "duration": 0.2, "force": (1.0, 0.0, 0.0)},
    "event-push": {"near": (0.0, 0.0, 0.0), "radius": 0.5, "duration": 0.2, "force": (1.0, 0.0, 0.0)},
}


@pytest.mark.parametrize("name", BUILTIN_CONTROLLERS)
def test_every_builtin_controller_keeps_every_contract(name):
    report = check_controller(name)
    assert report.contracts == ("signals", "gains", "commands", "reset", "seed", "compiled")


def test_every_builtin_stage_is_listed():
    from importlib import metadata

    from quadctl.stages import STAGES

    # an installed package's stages (pip install examples/motor-lag) are the registry's too, not built-ins
    installed = {ep.name for ep in metadata.entry_points(group=STAGES.group)}
    # the onboard sensors and the estimators that fuse them are checked together in tests/test_estimation.py
    assert set(BUILTIN_STAGES) | {"rotor-thrust", "imu", "mocap", "ekf", "complementary"} == set(STAGES.names()) - installed


@pytest.mark.parametrize("name", sorted(BUILTIN_STAGES))
def test_every_builtin_stage_keeps_every_contract(name):
    from quadctl.stages import STAGES

    report = check_stage(name, BUILTIN_STAGES[name])
    compiled = STAGES.get(name).kernel is not None
    assert report.contracts == ("parameters", "commands", "reset", "seed") + (("compiled",) if compiled else ())


def test_the_rotor_fault_keeps_its_contracts_on_the_rotors_plant():
    report = check_stage("rotor-thrust", {"rotor": 2, "fraction": 0.8, "start": 1.0}, plant="rotors")
    assert report.contracts == ("parameters", "commands", "reset", "seed")  # a Python stage: no kernel to compare


BUILTIN_PLANTS = ("mujoco", "mujoco-generalized", "rotors", "rotors-motors", "analytic", "newton-euler")


@pytest.mark.parametrize("name", BUILTIN_PLANTS)
def test_every_builtin_plant_keeps_every_contract(name):
    from quadctl.plant import make_plant
    from quadctl.plant.registry import PLANTS

    assert set(BUILTIN_PLANTS) <= set(PLANTS.names())
    compiled = make_plant(name).compiled_kernels() is not None  # the rotors variant mixes in Python
    assert check_plant(name).contracts == ("factory", "commands", "reset", "seed") + (("compiled",) if compiled else ())


@dataclasses.dataclass(frozen=True)
class LevelGains:
    kz: float = 3.0

    def __post_init__(self):
        if not self.kz > 0:
            raise ConfigError(f"kz must be > 0, got {self.kz!r}")


class Level(Controller):
    """A user's Python controller: hover thrust on a z PD, level attitude."""

    gains_type = LevelGains
    signal_spec = (Signal("e_z", "integral", "z", "m s"),)

    def __init__(self, *, params, dt, gains=None):
        self.g, self.weight, self.m, self.dt = gains or LevelGains(), params.mass * params.gravity, params.mass, dt
        self.integral = 0.0

    def reset(self):
        self.integral = 0.0

    def update(self, t, s, r):
        self.integral += (s.z - r.z) * self.dt
        u1 = self.weight + self.m * (-self.g.kz * (s.z - r.z) - 2.0 * (s.vz - r.vz) - 0.5 * self.integral)
        return Command(u1, -0.05 * s.phi - 0.01 * s.dphi, -0.05 * s.theta - 0.01 * s.dtheta, -0.05 * s.psi - 0.01 * s.dpsi)

    def signals(self):
        return (self.integral,)


def test_a_user_python_controller_passes_without_the_compiled_contract():
    assert check_controller(Level).contracts == ("signals", "gains", "commands", "reset", "seed")


def test_a_controller_commanding_nan_fails_with_one_message_naming_the_contract():
    class NanThrust(Level):
        def update(self, t, s, r):
            cmd = super().update(t, s, r)
            return Command(math.nan if t > 1.0 else cmd[0], *cmd[1:])

    with pytest.raises(ContractError) as caught:
        check_controller(NanThrust)
    assert caught.value.contract == "commands" and caught.value.part == "NanThrust"
    message = str(caught.value)
    assert message.startswith("NanThrust: breaks the 'commands' contract: ") and "nan" in message.lower() and "\n" not in message


def test_a_controller_whose_reset_does_not_reset_fails_the_reset_contract():
    class Forgetful(Level):
        def reset(self):
            pass  # the integral of the last flight is kept

    with pytest.raises(ContractError, match=r"^Forgetful: breaks the 'reset' contract: .* differ: ") as caught:
        check_controller(Forgetful)
    assert caught.value.contract == "reset"


def test_a_compiled_controller_whose_reset_leaves_its_memory_fails_the_reset_contract():
    class KeepsMemory(Pid):
        gains_type = PidGains

        def reset(self):
            pass

    with pytest.raises(ContractError) as caught:
        check_controller(KeepsMemory)
    assert caught.value.contract == "reset"


def test_gains_that_accept_nan_fail_the_gains_contract():
    @dataclasses.dataclass(frozen=True)
    class LaxGains:
        kz: float = 3.0  # no check at all

    class Lax(Level):
        gains_type = LaxGains

    with pytest.raises(ContractError, match=r"^Lax: breaks the 'gains' contract: LaxGains\.kz = nan was accepted"):
        check_controller(Lax)


def test_a_controller_drawing_from_a_global_stream_fails_the_seed_contract():
    import numpy as np

    class Unseeded(Level):
        def reset(self):
            super().reset()
            self.offset = float(np.random.default_rng().normal(0.0, 1e-3))  # not from the flight's seed

        def update(self, t, s, r):
            cmd = super().update(t, s, r)
            return Command(cmd[0] + self.offset, *cmd[1:])

    with pytest.raises(ContractError) as caught:
        check_controller(Unseeded)
    assert caught.value.contract in ("reset", "seed")  # the second flight already differs from the first


def test_signals_with_an_invalid_role_fail_the_signals_contract():
    class Duplicated(Level):
        signal_spec = (Signal("e_z", "integral", "z"), Signal("e_z2", "integral", "z"))

        def signals(self):
            return (self.integral, self.integral)

    with pytest.raises(ContractError) as caught:
        check_controller(Duplicated)
    assert caught.value.contract == "signals" and "integral" in str(caught.value)


def test_a_plant_whose_methods_differ_from_its_kernels_fails_the_compiled_contract():
    """The Python path steps a plant through its step(), the compiled loop through its physics kernel."""

    class Overdriven(Eq6Plant):
        kernel_implements = Eq6Plant.kernel_implements  # states the contract itself: keeps the kernels

        def step(self):
            super().step()
            self.x[2] += 1e-12  # what the physics kernel does not do

    def overdriven(params, timestep):
        return Overdriven(params, timestep=timestep)

    with pytest.raises(ContractError, match=r"^overdriven: breaks the 'compiled' contract: the compiled kernels' flight and the Python path's differ: "):
        check_plant(overdriven)


def test_a_plant_that_accepts_nan_commands_fails_the_commands_contract():
    class Trusting(Eq6Plant):
        def apply_command(self, u1, u2, u3, u4):
            self._write_command(u1, u2, u3, u4)

    def factory(params, timestep):
        return Trusting(params, timestep=timestep)

    with pytest.raises(ContractError, match=r"^factory: breaks the 'commands' contract: apply_command\(nan"):
        check_plant(factory)


def test_a_plant_whose_reset_keeps_its_clock_fails_the_reset_contract():
    class Clockwork(Eq6Plant):
        def reset(self, **kwargs):
            steps = self._clock[0]
            super().reset(**kwargs)
            self._clock[0] = steps

    def clockwork(params, timestep):
        return Clockwork(params, timestep=timestep)

    with pytest.raises(ContractError, match=r"^clockwork: breaks the 'reset' contract: after reset\(\) its time is 0\.44999"):
        check_plant(clockwork)


def test_a_part_that_is_no_part_is_refused_by_kind():
    with pytest.raises(ContractError, match="'kind' contract"):
        check_controller(dict)
    with pytest.raises(ContractError, match="'kind' contract"):
        check_stage(dict)
