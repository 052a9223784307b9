"""Reading a checked scenario file into a :class:`Scenario`: the trajectory (waypoints, pieces per axis or
a named trajectory of :mod:`quadctl.trajectories`), the desired yaw, the disturbances and the timing,
each value checked where it is read."""

from __future__ import annotations

import math
from typing import Any

from quadctl.bounds import MAX_DURATION, MAX_WAVE_FREQUENCY
from quadctl.errors import ConfigError
from quadctl.scenarios.scenario import Scenario, signal_is_finite
from quadctl.scenarios.toml_lines import KeyPath
from quadctl.scenarios.toml_schema import (
    AXES,
    DEFAULT_TRANSIENT,
    DISTURBANCE_UNITS,
    DISTURBANCES,
    PIECE_KEYS,
    REQUIRED,
    TOP_KEYS,
    TRAJECTORY_KEYS,
    TRAJECTORY_TYPES,
    WAVE_KEYS,
    WAYPOINT_KEYS,
    Checker,
    parameter_name,
)
from quadctl.trajectories.signals import Piece, PiecewiseSignal, Sinusoid, cosine


class ScenarioReader(Checker):
    """The parts of a scenario, read from the parsed TOML data with the checks of :class:`Checker`."""

    def starts(self, path: KeyPath, start: float, previous: float | None, duration: float, what: str) -> None:
        """Rules shared by piece starts and waypoint times: first 0, increasing, inside the flight."""
        if previous is None and start != 0.0:
            raise self.bound(path, f"0 s (the first {what} starts the flight)", start)
        if previous is not None and not start > previous:
            raise self.bound(path, f"> {previous:g} s (the previous {what}'s; they must increase)", start)
        if not start < duration:
            raise self.bound(path, f"< duration = {duration:g} s", start)

    def signal(self, path: KeyPath, value: Any, unit: str, duration: float, *, degrees: bool = False) -> PiecewiseSignal:
        """A number (a constant) or an array of pieces; ``degrees``: constants and amplitudes in deg."""
        scale = math.radians if degrees else float
        if not isinstance(value, list):
            if isinstance(value, dict):
                name = parameter_name(path)
                raise self.wrong_type(path, f"a number ({unit}) or an array of pieces (write [[{name}]], not [{name}])", value)
            return PiecewiseSignal.constant(scale(self.number(path, value, unit)))
        pieces = []
        previous = None
        hint = f" ([[{parameter_name(path)}]] or {{start = ..., constant = ...}})"
        for k, entry in enumerate(self.array(path, value, "an array of pieces")):
            p = path + (k,)
            entry = self.table(p, entry, PIECE_KEYS, hint)
            start = self.number(p + ("start",), entry.get("start", 0.0), "s")
            self.starts(p + ("start",), start, previous, duration, "piece")
            previous = start
            constant = scale(self.number(p + ("constant",), entry.get("constant", 0.0), unit))
            waves: list[Sinusoid] = []
            for key, make in (("sinusoids", Sinusoid), ("cosines", cosine)):
                if key in entry:
                    items = entry[key]
                    if not isinstance(items, list):
                        raise self.wrong_type(p + (key,), "an array of {amplitude, frequency, phase} tables", items)
                    for j, wave in enumerate(items):
                        w = p + (key, j)
                        wave = self.table(w, wave, WAVE_KEYS, " {amplitude = ..., frequency = ..., phase = ...}")
                        amplitude = scale(self.number(w + ("amplitude",), self.required(w, wave, "amplitude", unit), unit))
                        frequency = self.number(w + ("frequency",), self.required(w, wave, "frequency", "rad/s"), "rad/s")
                        if not abs(frequency) <= MAX_WAVE_FREQUENCY:
                            raise self.bound(w + ("frequency",), f"in [-{MAX_WAVE_FREQUENCY:g}, {MAX_WAVE_FREQUENCY:g}] rad/s", frequency)
                        phase = self.number(w + ("phase",), wave.get("phase", 0.0), "rad")
                        waves.append(make(amplitude, frequency, phase))
            pieces.append(Piece(start, constant, tuple(waves)))
        signal = PiecewiseSignal(tuple(pieces))
        if not signal_is_finite(signal, duration):
            raise self.error(path, f"{parameter_name(path)} must stay finite with its first two time derivatives on [0, {duration:g}] s "
                             "(amplitude x frequency^2 overflows)")  # fmt: skip
        return signal

    def waypoints(self, value: Any, duration: float) -> tuple[PiecewiseSignal, ...]:
        path: KeyPath = ("waypoint",)
        if isinstance(value, dict):
            raise self.wrong_type(path, "an array of tables (write [[waypoint]], not [waypoint])", value)
        rows = self.array(path, value, "an array of tables ([[waypoint]])")
        columns: dict[str, list[Piece]] = {axis: [] for axis in AXES}
        previous = None
        for k, row in enumerate(rows):
            p = path + (k,)
            row = self.table(p, row, WAYPOINT_KEYS, " ([[waypoint]] with t, x, y, z)")
            t = self.number(p + ("t",), self.required(p, row, "t", "s"), "s")
            self.starts(p + ("t",), t, previous, duration, "waypoint")
            previous = t
            for axis in AXES:
                columns[axis].append(Piece(t, self.number(p + (axis,), self.required(p, row, axis, "m"), "m")))
        return tuple(PiecewiseSignal(tuple(columns[axis])) for axis in AXES)

    def named_trajectory(self, table: dict, duration: float) -> tuple[Any, Any, Any]:
        """[trajectory] type = "..." with its parameters (TRAJECTORY_TYPES): the trajectory's three axis signals."""
        from quadctl.trajectories import Circle, FigureEight, Helix, Lissajous, MinimumSnap, SmoothStep

        path: KeyPath = ("trajectory",)
        kind = self.choice(path + ("type",), table["type"], list(TRAJECTORY_TYPES))
        spec = TRAJECTORY_TYPES[kind]
        self.table(path, table, ("type",) + tuple(key for key, *_ in spec), of=f" of type = {kind!r}")
        args: dict[str, Any] = {}
        for key, what, unit, default in spec:
            p = path + (key,)
            if key not in table:
                if default is REQUIRED:
                    raise self.error(path, f"missing required key {parameter_name(p)!r} ({unit}) of type = {kind!r}")
                args[key] = default
                continue
            value = table[key]
            if what in ("vector3", "vector2"):
                args[key] = self.vector(p, value, int(what[-1]), unit)
            elif what == "boolean":
                args[key] = self.boolean(p, value)
            elif what == "waypoints":
                args[key] = self.snap_waypoints(value, duration)
            else:
                number = self.number(p, value, unit)
                if what == "positive" and not number > 0.0:
                    raise self.bound(p, f"> 0 {unit}", number)
                if what == "start" and not 0.0 <= number < duration:
                    raise self.bound(p, f"in [0, duration = {duration:g} s)", number)
                args[key] = number
        try:
            if kind == "circle":
                trajectory = Circle(args["center"], args["radius"], args["period"], args["phase"], args["clockwise"], args["start"])
            elif kind == "helix":
                trajectory = Helix(args["center"], args["radius"], args["period"], args["climb_rate"], args["phase"], args["clockwise"], args["start"])
            elif kind == "lissajous":
                trajectory = Lissajous(args["center"], args["amplitude"], args["frequency"], args["phase"], args["start"])
            elif kind == "figure-eight":
                trajectory = FigureEight(args["center"], args["amplitude"], args["period"], args["start"])
            elif kind == "smooth-step":
                trajectory = SmoothStep(args["from"], args["to"], args["start"], args["duration"])
            else:
                times, points = args["waypoint"]
                trajectory = MinimumSnap(points, times)
        except ConfigError as exc:  # every bound is checked above; this is a safety net with the table's line
            raise self.error(path, f"trajectory (type = {kind!r}): {exc}") from None
        return trajectory.axes

    def snap_waypoints(self, value: Any, duration: float) -> tuple[tuple[float, ...], tuple[tuple[float, float, float], ...]]:
        """The [[trajectory.waypoint]] tables of a minimum-snap trajectory: (times, points)."""
        path: KeyPath = ("trajectory", "waypoint")
        if isinstance(value, dict):
            raise self.wrong_type(path, "an array of tables (write [[trajectory.waypoint]], not [trajectory.waypoint])", value)
        rows = self.array(path, value, "an array of tables ([[trajectory.waypoint]])")
        if len(rows) < 2:
            raise self.error(path, f"{parameter_name(path)} must be at least 2 tables ([[trajectory.waypoint]] with t, x, y, z), got {len(rows)}")
        times: list[float] = []
        points = []
        for k, row in enumerate(rows):
            p = path + (k,)
            row = self.table(p, row, WAYPOINT_KEYS, " ([[trajectory.waypoint]] with t, x, y, z)")
            t = self.number(p + ("t",), self.required(p, row, "t", "s"), "s")
            if not times and not t >= 0.0:
                raise self.bound(p + ("t",), ">= 0 s", t)
            if times and not t > times[-1]:
                raise self.bound(p + ("t",), f"> {times[-1]:g} s (the previous waypoint's; they must increase)", t)
            if not t <= duration:
                raise self.bound(p + ("t",), f"<= duration = {duration:g} s", t)
            times.append(t)
            points.append(tuple(self.number(p + (axis,), self.required(p, row, axis, "m"), "m") for axis in AXES))
        return tuple(times), tuple(points)  # type: ignore[return-value]

    def scenario(self, data: dict, default_name: str) -> Scenario:
        self.table((), data, TOP_KEYS)
        duration = self.number(("duration",), self.required((), data, "duration", "s, > 0"), "s")
        if not 0.0 < duration <= MAX_DURATION:
            raise self.bound(("duration",), f"in (0, {MAX_DURATION:g}] s", duration)
        if "transient" in data:
            transient = self.number(("transient",), data["transient"], "s")
            if not 0.0 <= transient < duration:
                raise self.bound(("transient",), f"in [0, duration = {duration:g} s)", transient)
        else:
            transient = DEFAULT_TRANSIENT
            if not transient < duration:
                raise self.error(("duration",), f"duration = {duration:g} s leaves no steady window after the default "
                                 f"transient = {transient:g} s (Remark 6): set transient in [0, {duration:g}) s")  # fmt: skip
        name = data.get("name", default_name)
        if not isinstance(name, str) or not name.strip():
            raise self.bound(("name",), "a non-empty string", name)
        if _control_characters(name):  # printed on every table and line: an escape sequence would reach the terminal raw
            raise self.bound(("name",), "printable text (no control characters)", name)
        description = data.get("description", "")
        if not isinstance(description, str):
            raise self.bound(("description",), "a string", description)
        if _control_characters(description, allowed="\n\t"):
            raise self.bound(("description",), "printable text (no control characters but newlines and tabs)", description)

        if "psi_d" in data and "yaw" in data:
            raise self.error(("yaw",), "give the desired yaw once: psi_d (a constant, deg) or [[yaw]] (pieces), not both")
        if "yaw" in data:
            yaw = self.signal(("yaw",), data["yaw"], "deg", duration, degrees=True)
        else:
            yaw = PiecewiseSignal.constant(math.radians(self.number(("psi_d",), data.get("psi_d", 0.0), "deg")))

        if "waypoint" in data and "trajectory" in data:
            raise self.error(("trajectory",), "give the trajectory once: [[waypoint]] tables or [trajectory] (pieces per axis "
                             "or a named type), not both")  # fmt: skip
        if "waypoint" in data:
            position = self.waypoints(data["waypoint"], duration)
        elif "trajectory" in data:
            value = data["trajectory"]
            if isinstance(value, dict) and "type" in value:
                position = self.named_trajectory(value, duration)
            else:
                traj = self.table(("trajectory",), value, TRAJECTORY_KEYS)
                position = tuple(self.signal(("trajectory", axis), self.required(("trajectory",), traj, axis, "m"), "m", duration) for axis in AXES)
        else:
            raise self.error((), "missing the trajectory: give [[waypoint]] tables (t, x, y, z), [[trajectory.x]], "
                             "[[trajectory.y]], [[trajectory.z]] pieces, or [trajectory] type = one of "
                             f"{', '.join(TRAJECTORY_TYPES)}")  # fmt: skip

        dist = self.table(("disturbance",), data.get("disturbance", {}), DISTURBANCES)
        disturbance = tuple(
            self.signal(("disturbance", key), dist[key], DISTURBANCE_UNITS[key], duration) if key in dist else PiecewiseSignal.constant(0.0)
            for key in DISTURBANCES
        )
        from quadctl.scenarios.toml_world import read_world

        stages = read_world(self, data, duration)
        try:
            return Scenario(name, description, duration, position, yaw, disturbance, transient, stages)  # type: ignore[arg-type]
        except ConfigError as exc:  # e.g. amplitude * frequency^2 overflowing to inf
            raise self.error((), str(exc)) from None


def _control_characters(text: str, allowed: str = "") -> bool:
    """Whether ``text`` holds a control or format character (escape sequences, bidirectional overrides)."""
    import unicodedata

    return any(unicodedata.category(c) in ("Cc", "Cf") and c not in allowed for c in text)
