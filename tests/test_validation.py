"""Bad input gets a clear error: the error type and the named parameter, for every public constructor.

(CLI options: tests/test_cli.py; scenario files: tests/scenarios/test_files.py; faults: tests/test_faults.py.)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadctl.controllers import make_controller, make_gains
from quadctl.controllers.filters import CommandFilterGains
from quadctl.controllers.saturation import VirtualLimits
from quadctl.errors import CommandError, ConfigError, QuadctlError, SimulationError, UnknownNameError
from quadctl.model import build_model, perturbed_params
from quadctl.params import ActuatorLimits, VehicleParams
from quadctl.plant import make_plant
from quadctl.stages import SensorStage
from quadctl.runner import SensorNoise, fly, nominal_params
from quadctl.scenarios import Piece, PiecewiseSignal, Sinusoid, get_scenario

SHORT = dataclasses.replace(get_scenario("1"), duration=1.0, transient=0.5)

CASES = [
    # vehicle
    ("mass 0", lambda: VehicleParams(mass=0.0), "mass must be > 0"),
    ("mass nan", lambda: VehicleParams(mass=math.nan), "mass must be finite"),
    ("inertia negative", lambda: VehicleParams(inertia=(-0.02, 0.02, 0.03)), "inertia Jxx must be > 0"),
    ("inertia two values", lambda: VehicleParams(inertia=(0.02, 0.02)), "inertia must be 3 principal moments"),
    ("inertia triangle", lambda: VehicleParams(inertia=(0.01, 0.01, 0.05)), "triangle inequality Jxx + Jyy >= Jzz"),
    ("gravity 0", lambda: VehicleParams(gravity=0.0), "gravity must be > 0"),
    ("drag negative", lambda: VehicleParams(drag_linear=(0.01, -0.01, 0.01)), "drag_linear[1] must be >= 0"),
    ("drag inf", lambda: VehicleParams(drag_angular=(math.inf, 0.0, 0.0)), "drag_angular[0] must be finite"),
    ("cannot lift", lambda: VehicleParams(mass=3.0), "thrust_max must be > m*g = 29.4 N"),
    # actuator limits
    ("thrust max 0", lambda: ActuatorLimits(thrust_max=0.0), "thrust_max must be > 0"),
    ("thrust reversed", lambda: ActuatorLimits(thrust_min=30.0, thrust_max=26.55), "thrust_min must be < thrust_max = 26.55 N"),
    ("torque limit 0", lambda: ActuatorLimits(torque_max=(1.0, 0.0, 1.0)), "torque_max[U3] must be > 0"),
    ("torque limit negative", lambda: ActuatorLimits(torque_max=(-1.0, 1.0, 1.0)), "torque_max[U2] must be > 0"),
    ("virtual limit 0", lambda: VirtualLimits(uz_max=0.0), "uz_max must be > 0"),
    ("filter frequency", lambda: CommandFilterGains(natural_frequency=-1.0), "natural_frequency must be > 0"),
    # NDOB-AFNTSM gains: the paper's stability conditions
    ("c = 2", lambda: make_gains("ndob-afntsm", c=(2.0, 1.5, 1.5)), "c[x] must be in (1, 2)"),
    ("c = 1", lambda: make_gains("ndob-afntsm", c=(1.5, 1.0, 1.5)), "c[y] must be in (1, 2)"),
    ("b = 1", lambda: make_gains("ndob-afntsm", b=(1.1, 1.1, 1.0)), "b[z] must be > 1"),
    ("lambda1 0", lambda: make_gains("ndob-afntsm", lambda1=(0.0, 0.01, 0.1)), "lambda1[x] must be > 0"),
    ("eta negative", lambda: make_gains("ndob-afntsm", eta_position=(2.5, -1.0, 2.5)), "eta_position[y] must be > 0"),
    ("mu 0", lambda: make_gains("ndob-afntsm", mu_position=(0.01, 0.01, 0.0)), "mu_position[z] must be > 0"),
    ("p/q = 2", lambda: make_gains("ndob-afntsm", p=11, q=5), "p/q must be in (1, 2)"),
    ("p even", lambda: make_gains("ndob-afntsm", p=8, q=5), "p must be a positive odd integer"),
    ("m >= n", lambda: make_gains("ndob-afntsm", m=7, n=5), "m must be < n = 5"),
    ("n even", lambda: make_gains("ndob-afntsm", n=6), "n must be a positive odd integer"),
    ("c_bar 0.5", lambda: make_gains("ndob-afntsm", compensator_rate=0.5), "compensator_rate (c_bar) must be > 1/2"),
    ("epsilon 0.5", lambda: make_gains("ndob-afntsm", observer_bandwidth=0.4), "observer_bandwidth (epsilon) must be > 1/2"),
    ("dead zone 0", lambda: make_gains("ndob-afntsm", dead_zone=0.0), "dead_zone must be > 0"),
    ("varphi 0", lambda: make_gains("ndob-afntsm", varphi=(15.0, 0.0, 75.0)), "varphi[theta] must be > 0"),
    ("unknown gain", lambda: make_gains("ndob-afntsm", gamma=1.0), "unknown gain 'gamma' for controller 'ndob-afntsm'; valid:"),
    ("bad switching", lambda: make_controller("ndob-afntsm", params=nominal_params(), dt=0.009, switching="sat"), "unknown switching function 'sat'"),
    (
        "bad compensator",
        lambda: make_controller("ndob-afntsm", params=nominal_params(), dt=0.009, compensator_form="x"),
        "compensator_form must be one of continuous, printed, proof, got 'x'",
    ),
    ("unknown controller", lambda: make_controller("lqr", params=nominal_params(), dt=0.009), "unknown controller 'lqr'; valid:"),
    # model and plant
    ("unknown variant", lambda: build_model("octo"), "unknown model variant 'octo'; valid: body, rotors"),
    ("timestep 0", lambda: build_model(timestep=0.0), "timestep must be > 0 s"),
    ("unknown plant", lambda: make_plant("gazebo"), "unknown plant 'gazebo'; valid:"),
    ("variation 1", lambda: perturbed_params(nominal_params(), np.random.default_rng(0), inertia_variation=1.0), "inertia_variation must be in [0, 1)"),
    ("mass variation", lambda: perturbed_params(nominal_params(), np.random.default_rng(0), mass_variation=-0.1), "mass_variation must be in [0, 1)"),
    # scenarios
    ("unknown scenario", lambda: get_scenario("3"), "unknown scenario '3'; valid: 1, 2"),
    ("nan constant", lambda: Piece(0.0, math.nan), "piece constant must be finite"),
    ("inf amplitude", lambda: Sinusoid(math.inf, 1.0), "sinusoid amplitude must be finite"),
    ("first piece late", lambda: PiecewiseSignal((Piece(1.0, 0.0),)), "first piece start must be 0 s"),
    ("pieces unordered", lambda: PiecewiseSignal((Piece(0.0), Piece(5.0), Piece(3.0))), "piece starts must increase strictly"),
    ("duration 0", lambda: dataclasses.replace(SHORT, duration=0.0), "duration must be in (0, 86400] s, got 0.0"),
    ("transient too long", lambda: dataclasses.replace(SHORT, transient=5.0), "transient must be in [0, duration = 1 s)"),
    # flights
    ("start", lambda: fly("ndob-afntsm", SHORT, start="moon"), "unknown start 'moon'"),
    ("control_dt not a multiple", lambda: fly("ndob-afntsm", SHORT, control_dt=0.01), "control_dt must be a whole multiple of physics_dt = 0.009 s, got 0.01"),
    ("physics_dt nan", lambda: fly("ndob-afntsm", SHORT, physics_dt=math.nan), "physics_dt must be in [1e-06, 0.1] s, got nan"),
    ("disturbance scale", lambda: fly("ndob-afntsm", SHORT, disturbance_scale=-1.0), "disturbance_scale must be >= 0 and finite, got -1.0"),
    ("start offset", lambda: fly("ndob-afntsm", SHORT, start_offset=(0.0,) * 5), "start_offset must be 6 finite values"),
    ("sensor noise", lambda: SensorNoise(attitude=-0.1), "sensor_noise.attitude must be in [0, 1e+06] (a sensor's noise figure in its SI unit), got -0.1"),
]


@pytest.mark.parametrize("label, make, fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_a_config_error_naming_the_parameter(label, make, fragment):
    with pytest.raises(ConfigError) as exc:
        make()
    assert fragment in str(exc.value), str(exc.value)


def test_the_table_is_large():
    assert len(CASES) >= 40


def test_every_error_is_a_quadctl_error():
    assert issubclass(ConfigError, QuadctlError) and issubclass(UnknownNameError, ConfigError)
    assert issubclass(SimulationError, QuadctlError) and issubclass(CommandError, SimulationError)


@pytest.mark.parametrize("plant", ["mujoco", "rotors", "analytic", "newton-euler"])
def test_nan_command_is_caught_before_it_reaches_the_actuators(plant):
    sim = make_plant(plant)
    with pytest.raises(CommandError) as exc:
        sim.apply_command(math.nan, 0.0, 0.0, 0.0)
    assert exc.value.quantity == "U1"


@pytest.mark.parametrize("plant", ["mujoco", "rotors", "analytic", "newton-euler"])
def test_nan_disturbance_is_caught_within_one_step(plant):
    sim = make_plant(plant)
    sim.reset(position=(2, 2, 2))
    sim.apply_command(sim.params.hover_thrust, 0, 0, 0)
    sim.set_disturbance((math.nan, 0.0, 0.0), (0.0, 0.0, 0.0))
    try:
        sim.step()
    except SimulationError as exc:  # MuJoCo plants: its silent reset is caught in this very step
        assert exc.time == pytest.approx(0.0)
        return
    # ODE plants: the NaN is in the very next state, which the runner checks before using it.
    assert any(v != v for v in sim.state())


@dataclasses.dataclass(frozen=True)
class _NanSensor(SensorStage):
    """From ``t_bad`` on, the controller measures x = NaN (as a broken sensor would): a Python stage."""

    t_bad: float

    def apply(self, mem, par, k, t, x):
        if t >= self.t_bad:
            x[0] = math.nan


def test_nan_in_the_measured_state_stops_the_flight_at_that_step():
    result = fly("ndob-afntsm", SHORT, stages=[_NanSensor(0.45)])
    assert result.status == "diverged"
    assert result.failure["quantity"].startswith("U")  # the NaN command is refused by the plant
    assert result.failure["time"] == pytest.approx(0.45, abs=0.0091)
    assert len(result) == pytest.approx(0.45 / 0.009, abs=1.0)
