"""The perturbations of a sweep and the draw of one sample from its own random stream.

Sample ``i`` of a sweep with seed ``s`` draws every perturbation from ``default_rng([s, i])``, so a
sample replays alone and exactly (:func:`fly_sample`), whatever the number of samples, their order or
the worker that flew them. The same id gives every controller the same vehicle, disturbance and start
(common random numbers: controllers are compared pairwise, on identical conditions).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from quadctl.errors import ConfigError, require
from quadctl.params import VehicleParams
from quadctl.result import FlightResult
from quadctl.runner import SensorNoise, fly, nominal_params, vehicle_for_flight

# the fly() arguments a sample sets: run_montecarlo(**fly_options) and fly_sample(**fly_options) refuse them
SAMPLE_ARGUMENTS = (
    "inertia_variation",
    "mass_variation",
    "seed",
    "disturbance_scale",
    "disturbance_time_shift",
    "start_offset",
    "sensor_noise",
    "stages",
)


@dataclasses.dataclass(frozen=True)
class Perturbations:
    """The random perturbations of a sweep; each sample draws every one of them (:func:`draw_sample`).

    ``inertia_variation`` v: each principal moment scaled by U(1 - v, 1 + v) (per axis, independent;
    the paper's 30 % is 0.3), ``mass_variation`` w: the mass by U(1 - w, 1 + w); both in [0, 1).
    ``disturbance_scale`` (lo, hi): every disturbance multiplied by U(lo, hi), 0 <= lo <= hi.
    ``disturbance_time_shift`` (lo, hi) s: the disturbance played as d(t + U(lo, hi)), its phase
    (e.g. (0, 2 pi) s covers a full period of the 1 rad/s terms). ``start_offset`` M m: the start
    position moved by U(-M, M) per axis; ``attitude_offset`` A rad: roll, pitch and yaw by U(-A, A)
    each, A < pi/2. ``sensor_noise``: standard deviations of the noise on the measured state
    (:class:`quadctl.runner.SensorNoise`, or a mapping / 4 values position, attitude, velocity, rate),
    times U(``noise_scale``) per sample.
    The world (quadctl.stages.Wind, quadctl.wind): a horizontal mean wind of speed U(``wind_speed``)
    m/s from a direction U(0, 2 pi); Dryden turbulence of intensity W20 = U(``turbulence``) m/s at
    ``wind_altitude`` m, met at the mean wind's speed (at least 1 m/s); a 1 - cosine gust of amplitude
    U(``gust``) m/s, horizontal, direction U(0, 2 pi), starting at U(``gust_time``) s, rising over
    ``gust_rise`` s; all through the drag ``wind_drag`` 1/s on the air-relative velocity (None: the
    vehicle's drag_linear). Zero ranges (the defaults) add no wind: the flights of earlier sweeps.
    A scalar where a range is expected means (x, x): no randomness.
    """

    inertia_variation: float = 0.3
    mass_variation: float = 0.0
    disturbance_scale: tuple[float, float] = (1.0, 1.0)
    disturbance_time_shift: tuple[float, float] = (0.0, 0.0)
    start_offset: float = 0.0
    attitude_offset: float = 0.0
    sensor_noise: SensorNoise = SensorNoise()
    noise_scale: tuple[float, float] = (1.0, 1.0)
    wind_speed: tuple[float, float] = (0.0, 0.0)
    turbulence: tuple[float, float] = (0.0, 0.0)
    gust: tuple[float, float] = (0.0, 0.0)
    gust_time: tuple[float, float] = (0.0, 0.0)
    gust_rise: float = 2.0
    wind_altitude: float = 2.0
    wind_drag: float | None = None

    def __post_init__(self) -> None:
        def set_(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        for name in ("inertia_variation", "mass_variation"):
            value = _number(name, getattr(self, name))
            require(0.0 <= value < 1.0, name, "in [0, 1)", value)
            set_(name, value)
        lo, hi = _range("disturbance_scale", self.disturbance_scale)
        require(0.0 <= lo <= hi, "disturbance_scale", "a range (lo, hi) with 0 <= lo <= hi", (lo, hi))
        set_("disturbance_scale", (lo, hi))
        lo, hi = _range("disturbance_time_shift", self.disturbance_time_shift)
        require(lo <= hi, "disturbance_time_shift", "a range (lo, hi) s with lo <= hi", (lo, hi))
        set_("disturbance_time_shift", (lo, hi))
        value = _number("start_offset", self.start_offset)
        require(value >= 0.0, "start_offset", ">= 0 m (offsets are drawn in [-M, M] per axis)", value)
        set_("start_offset", value)
        value = _number("attitude_offset", self.attitude_offset)
        require(0.0 <= value < math.pi / 2.0, "attitude_offset", "in [0, pi/2) rad", value)
        set_("attitude_offset", value)
        set_("sensor_noise", _sensor_noise(self.sensor_noise))
        for name, unit in (("noise_scale", ""), ("wind_speed", " m/s"), ("turbulence", " m/s (W20)"), ("gust", " m/s"), ("gust_time", " s")):
            lo, hi = _range(name, getattr(self, name))
            require(0.0 <= lo <= hi, name, f"a range (lo, hi){unit} with 0 <= lo <= hi", (lo, hi))
            set_(name, (lo, hi))
        for name in ("gust_rise", "wind_altitude"):
            value = _number(name, getattr(self, name))
            require(value > 0.0, name, "> 0", value)
            set_(name, value)
        if self.wind_drag is not None:
            value = _number("wind_drag", self.wind_drag)
            require(value >= 0.0, "wind_drag", ">= 0 1/s", value)
            set_("wind_drag", value)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        for name in ("disturbance_scale", "disturbance_time_shift", "noise_scale", "wind_speed", "turbulence", "gust", "gust_time"):
            d[name] = list(getattr(self, name))
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Perturbations:
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(d) - set(valid))
        if unknown:
            raise ConfigError(f"unknown perturbation(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def _number(name: str, value: Any) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    require(math.isfinite(value), name, "finite", value)
    return value


def _range(name: str, value: Any) -> tuple[float, float]:
    if isinstance(value, (int, float, np.floating, np.integer)):
        value = (value, value)
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number or a range (lo, hi), got {value!r}") from None
    return _number(name, lo), _number(name, hi)


def _sensor_noise(value: Any) -> SensorNoise:
    if isinstance(value, SensorNoise):
        return value
    if isinstance(value, Mapping):
        valid = [f.name for f in dataclasses.fields(SensorNoise)]
        unknown = sorted(set(value) - set(valid))
        if unknown:
            raise ConfigError(f"unknown sensor_noise field(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
        return SensorNoise(**{k: _number(f"sensor_noise.{k}", v) for k, v in value.items()})
    try:
        values = [float(v) for v in value]
    except (TypeError, ValueError):
        values = []
    require(len(values) == 4, "sensor_noise", "a SensorNoise, a mapping or 4 values (position, attitude, velocity, rate)", value)
    return SensorNoise(*values)


def index(name: str, value: Any) -> int:
    """``value`` as a sample id / seed / count: an integer >= 0, else a ConfigError naming ``name``."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 0
    require(ok, name, "an integer >= 0", value)
    return int(value)


@functools.lru_cache(maxsize=4)
def _nominal(vehicle: str = "paper") -> VehicleParams:
    return nominal_params(vehicle)


def draw_sample(perturbations: Perturbations, seed: int, sample_id: int, vehicle: str = "paper") -> dict[str, Any]:
    """Every perturbation of sample ``sample_id``, from the stream ``default_rng([seed, sample_id])``.

    The draws come in a fixed order and all of them are always drawn (a zero range gives its lower
    bound), so changing one range leaves the other draws of a sample unchanged. ``flight_seed``, the
    first draw, seeds the inertia/mass draw and the sensor noise inside :func:`quadctl.runner.fly`;
    the drawn vehicle (mass, J_xx, J_yy, J_zz) is recorded as fly will build it.
    """
    p = perturbations
    require(isinstance(p, Perturbations), "perturbations", "a Perturbations", p)
    seed, sample_id = index("seed", seed), index("sample_id", sample_id)
    rng = np.random.default_rng([seed, sample_id])
    flight_seed = int(rng.integers(0, 2**62))
    scale = float(rng.uniform(*p.disturbance_scale))
    shift = float(rng.uniform(*p.disturbance_time_shift))
    offset = rng.uniform(-p.start_offset, p.start_offset, size=3)
    attitude = rng.uniform(-p.attitude_offset, p.attitude_offset, size=3)
    vehicle = vehicle_for_flight(_nominal(vehicle), inertia_variation=p.inertia_variation, mass_variation=p.mass_variation, seed=flight_seed)
    # the world's draws come after the others: adding them left every earlier sweep's samples as they were
    noise_scale = float(rng.uniform(*p.noise_scale))
    wind_speed, wind_direction = float(rng.uniform(*p.wind_speed)), float(rng.uniform(0.0, 2.0 * math.pi))
    turbulence = float(rng.uniform(*p.turbulence))
    gust, gust_direction, gust_time = float(rng.uniform(*p.gust)), float(rng.uniform(0.0, 2.0 * math.pi)), float(rng.uniform(*p.gust_time))
    noise = p.sensor_noise
    return {
        "flight_seed": flight_seed,
        "inertia_variation": p.inertia_variation,
        "mass_variation": p.mass_variation,
        "mass": float(vehicle.mass),
        "J_xx": float(vehicle.inertia[0]),
        "J_yy": float(vehicle.inertia[1]),
        "J_zz": float(vehicle.inertia[2]),
        "disturbance_scale": scale,
        "disturbance_time_shift": shift,
        **{f"start_d{k}": float(v) for k, v in zip(("x", "y", "z"), offset)},
        **{f"start_d{k}": float(v) for k, v in zip(("phi", "theta", "psi"), attitude)},
        "noise_position": noise.position * noise_scale,
        "noise_attitude": noise.attitude * noise_scale,
        "noise_velocity": noise.velocity * noise_scale,
        "noise_rate": noise.rate * noise_scale,
        "wind_speed": wind_speed,  # m/s
        "wind_direction": wind_direction,  # rad, the direction the wind blows toward, from +x
        "turbulence_w20": turbulence,  # m/s
        "gust_amplitude": gust,  # m/s
        "gust_direction": gust_direction,  # rad
        "gust_time": gust_time,  # s
    }


def sample_stages(perturbations: Perturbations, sample: Mapping[str, Any]) -> list[Any]:
    """The wind of a drawn ``sample`` as a flight stage (none when the sample has no wind)."""
    speed, direction = float(sample["wind_speed"]), float(sample["wind_direction"])
    if speed <= 0.0 and float(sample["turbulence_w20"]) <= 0.0 and float(sample["gust_amplitude"]) <= 0.0:
        return []  # no wind: nothing to import (quadctl.wind's Dryden filters import scipy.linalg)
    from quadctl.stages.environment import wind_stage
    from quadctl.wind import ConstantWind, DiscreteGust, DrydenTurbulence

    p, models = perturbations, []
    if speed > 0.0:
        models.append(ConstantWind((speed * math.cos(direction), speed * math.sin(direction), 0.0)))
    if float(sample["turbulence_w20"]) > 0.0:
        models.append(DrydenTurbulence(max(speed, 1.0), p.wind_altitude, float(sample["turbulence_w20"]), direction))
    gust, heading = float(sample["gust_amplitude"]), float(sample["gust_direction"])
    if gust > 0.0:
        models.append(DiscreteGust((gust * math.cos(heading), gust * math.sin(heading), 0.0), float(sample["gust_time"]), p.gust_rise))
    stage = wind_stage(models, None if p.wind_drag is None else (p.wind_drag,) * 3)
    return [] if stage is None else [stage]


def sample_fly_arguments(perturbations: Perturbations, sample: Mapping[str, Any]) -> dict[str, Any]:
    """The keyword arguments of :func:`quadctl.runner.fly` that fly a drawn ``sample``."""
    p = perturbations
    return {
        "inertia_variation": p.inertia_variation,
        "mass_variation": p.mass_variation,
        "seed": int(sample["flight_seed"]),
        "disturbance_scale": float(sample["disturbance_scale"]),
        "disturbance_time_shift": float(sample["disturbance_time_shift"]),
        "start_offset": tuple(float(sample[f"start_d{k}"]) for k in ("x", "y", "z", "phi", "theta", "psi")),
        "sensor_noise": SensorNoise(*(float(sample[f"noise_{k}"]) for k in ("position", "attitude", "velocity", "rate"))),
        "stages": sample_stages(p, sample),
    }


def check_fly_options(fly_options: Mapping[str, Any]) -> None:
    """Refuse fly options that each sample sets itself (they belong in :class:`Perturbations`)."""
    taken = sorted(set(fly_options) & set(SAMPLE_ARGUMENTS))
    if taken:
        raise ConfigError(f"fly option(s) {', '.join(taken)} are set by each sample; set them through Perturbations")


def fly_sample(
    controller: str,
    scenario: str,
    perturbations: Perturbations,
    seed: int,
    sample_id: int,
    **fly_options: Any,
) -> FlightResult:
    """Fly sample ``sample_id`` of a sweep alone: the same flight as its row of :func:`run_montecarlo`.

    ``fly_options`` (plant, start, physics_dt, control_dt, gains, limits, faults) go to :func:`fly`
    unchanged and must be the sweep's.
    """
    check_fly_options(fly_options)
    sample = draw_sample(perturbations, seed, sample_id, fly_options.get("vehicle", "paper"))
    return fly(controller, scenario, **sample_fly_arguments(perturbations, sample), **fly_options)
