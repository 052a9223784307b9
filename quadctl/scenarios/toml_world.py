"""The world sections of a scenario file: ``[wind]``, ``[[push]]`` and ``[[stage]]``.

::

    [wind]                        # acts through the drag on the air-relative velocity (quadctl.stages.environment)
    mean = [3.0, 0.0, 0.0]        # m/s, world frame (optional)
    drag = [0.25, 0.25, 0.25]     # 1/s, the aerodynamic drag k (optional; default: the vehicle's drag_linear)
    [wind.turbulence]             # Dryden, MIL-F-8785C (quadctl.wind.DrydenTurbulence)
    airspeed = 3.0                # m/s, the mean air speed past the vehicle
    altitude = 2.0                # m above ground
    intensity = "moderate"        # light | moderate | severe, or W20 in m/s
    direction = 0.0               # rad, azimuth of the turbulence's u axis
    [wind.gust]                   # the 1 - cosine discrete gust (quadctl.wind.DiscreteGust)
    amplitude = [2.0, 1.0, 0.0]   # m/s, world frame
    start = 15.0                  # s
    duration = 2.0                # s, the rise

    [[push]]                      # a force through the centre of mass and a body torque, held
    start = 20.0                  # s
    duration = 0.1                # s
    force = [4.0, 0.0, 0.0]       # N, world frame
    torque = [0.0, 0.0, 0.0]      # N m, body frame
    point = [0.225, 0.0, 0.0]     # m, body frame (optional: the force acts there, not at the centre of mass)
                                  # by event instead of start: near = [x, y, z] (m) and radius (m): from the
                                  # first control step the vehicle is within radius of near

    [[stage]]                     # any registered stage by name (quadctl list), with its parameters
    type = "sensor-noise"
    position = 0.01               # or drawn per flight: { uniform = [lo, hi] }, { loguniform = [lo, hi] },
                                  # { choice = [a, b, ...] } (quadctl.stages.draws)

Every value is checked where it is read; errors name the file and the line.
"""

from __future__ import annotations

from typing import Any

from quadctl.errors import ConfigError
from quadctl.scenarios.toml_schema import Checker

WIND_KEYS = ("mean", "drag", "turbulence", "gust")
TURBULENCE_KEYS = ("airspeed", "altitude", "intensity", "direction")
GUST_KEYS = ("amplitude", "start", "duration")
PUSH_KEYS = ("start", "duration", "force", "torque", "point", "near", "radius")


def read_world(checker: Checker, data: dict, duration: float) -> tuple[Any, ...]:
    """The environment and other stages a scenario file declares, in file order: wind, pushes, stages."""
    stages: list[Any] = []
    if "wind" in data:
        stages.append(_placed(checker, ("wind",), _wind(checker, data["wind"])))
    for k, row in enumerate(checker.array(("push",), data["push"], "an array of [[push]] tables") if "push" in data else []):
        stages.append(_placed(checker, ("push", k), _push(checker, ("push", k), row, duration)))
    for k, row in enumerate(checker.array(("stage",), data["stage"], "an array of [[stage]] tables") if "stage" in data else []):
        stages.append(_placed(checker, ("stage", k), _stage(checker, ("stage", k), row)))
    return tuple(stages)


def _placed(checker: Checker, path: tuple, stage: Any) -> Any:
    """``stage`` remembering the file:line it was declared at: what it refuses only once a flight's
    timing is known (quadctl.runner.declared_at) still names its line."""
    object.__setattr__(stage, "declared_at", f"{checker.file}:{checker.where.line(path)}")
    return stage


def _checked(checker: Checker, path: tuple, make: Any) -> Any:
    """``make()``, its ConfigError (a model's own bound check) placed at ``path``'s line."""
    try:
        return make()
    except ConfigError as exc:
        raise checker.error(path, str(exc)) from None


def _wind(checker: Checker, value: Any) -> Any:
    from quadctl.stages.environment import wind_stage
    from quadctl.wind import ConstantWind, DiscreteGust, DrydenTurbulence

    wind = checker.table(("wind",), value, WIND_KEYS)
    models: list[Any] = []
    if "mean" in wind:
        models.append(ConstantWind(checker.vector(("wind", "mean"), wind["mean"], 3, "m/s")))
    if "turbulence" in wind:
        p = ("wind", "turbulence")
        t = checker.table(p, wind["turbulence"], TURBULENCE_KEYS)
        intensity = t.get("intensity", "light")
        if not isinstance(intensity, str):
            intensity = checker.number(p + ("intensity",), intensity, "m/s")
        args = dict(airspeed=checker.number(p + ("airspeed",), checker.required(p, t, "airspeed", "m/s"), "m/s"),
                    altitude=checker.number(p + ("altitude",), checker.required(p, t, "altitude", "m"), "m"),
                    intensity=intensity, direction=checker.number(p + ("direction",), t.get("direction", 0.0), "rad"))  # fmt: skip
        models.append(_checked(checker, p, lambda: DrydenTurbulence(**args)))
    if "gust" in wind:
        p = ("wind", "gust")
        g = checker.table(p, wind["gust"], GUST_KEYS)
        amplitude = checker.vector(p + ("amplitude",), checker.required(p, g, "amplitude", "m/s"), 3, "m/s")
        start = checker.number(p + ("start",), checker.required(p, g, "start", "s"), "s")
        rise = checker.number(p + ("duration",), checker.required(p, g, "duration", "s"), "s")
        models.append(_checked(checker, p, lambda: DiscreteGust(amplitude, start, rise)))
    if not models:
        raise checker.error(("wind",), "[wind] needs mean = [vx, vy, vz], [wind.turbulence] or [wind.gust]")
    drag = checker.vector(("wind", "drag"), wind["drag"], 3, "1/s") if "drag" in wind else None
    return _checked(checker, ("wind",), lambda: wind_stage(models, drag))


def _push(checker: Checker, path: tuple, value: Any, duration: float) -> Any:
    from quadctl.stages.environment import EventPush, Push

    row = checker.table(path, value, PUSH_KEYS)
    if "near" in row or "radius" in row:  # by event: when the vehicle comes within radius of near
        if "start" in row:
            raise checker.error(path + ("start",), "a push is by time (start) or by event (near, radius), not both")
        near = checker.vector(path + ("near",), checker.required(path, row, "near", "m"), 3, "m")
        radius = checker.number(path + ("radius",), checker.required(path, row, "radius", "m"), "m")
        held = checker.number(path + ("duration",), checker.required(path, row, "duration", "s"), "s")
        force = checker.vector(path + ("force",), row.get("force", [0.0, 0.0, 0.0]), 3, "N")
        torque = checker.vector(path + ("torque",), row.get("torque", [0.0, 0.0, 0.0]), 3, "N m")
        point = checker.vector(path + ("point",), row["point"], 3, "m") if "point" in row else None
        return _checked(checker, path, lambda: EventPush(near, radius, held, force, torque, point))
    start = checker.number(path + ("start",), checker.required(path, row, "start", "s"), "s")
    if not 0.0 <= start < duration:
        raise checker.bound(path + ("start",), f"in [0, duration = {duration:g} s)", start)
    held = checker.number(path + ("duration",), checker.required(path, row, "duration", "s"), "s")
    force = checker.vector(path + ("force",), row.get("force", [0.0, 0.0, 0.0]), 3, "N")
    torque = checker.vector(path + ("torque",), row.get("torque", [0.0, 0.0, 0.0]), 3, "N m")
    point = checker.vector(path + ("point",), row["point"], 3, "m") if "point" in row else None
    return _checked(checker, path, lambda: Push(start, held, force, torque, point))


def _stage(checker: Checker, path: tuple, value: Any) -> Any:
    from quadctl.stages import STAGES
    from quadctl.stages.draws import DrawnStage, distribution_of, drawn_stage

    if not isinstance(value, dict):
        raise checker.wrong_type(path, "a table with type = a registered stage name", value)
    kind = checker.choice(path + ("type",), checker.required(path, value, "type", "a registered stage name"), STAGES.names())
    params = {k: v for k, v in value.items() if k != "type"}
    for key, given in params.items():  # a drawn parameter: its distribution and its support checked at its own line
        distribution = _checked(checker, path + (key,), lambda: distribution_of(given))
        if distribution is not None:
            _checked(checker, path + (key,), lambda: DrawnStage(kind, (), ((key, distribution),)))
    return _checked(checker, path, lambda: drawn_stage(kind, params))


__all__ = ["read_world", "WIND_KEYS", "TURBULENCE_KEYS", "GUST_KEYS", "PUSH_KEYS"]
