"""What defines the flights of a sweep, as plain JSON and a hash: the scenario (its file's bytes and
the Scenario it loads to), the seed, the perturbations, every fly option at its effective value, each
controller's gains and code, quadctl's code and the numerical libraries' versions.

A sweep directory records this (sweep.json) and every part file carries its hash, so a resumed sweep
can only add flights of exactly the same definition (quadctl.montecarlo.store).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import inspect
import json
import math
from collections.abc import Iterator, Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

# the libraries whose version can move a flight's numbers
LIBRARIES = ("mujoco", "numba", "numpy")


def canonical(value: Any) -> Any:
    """``value`` as JSON-able data that is equal exactly when the values are: floats by their exact
    repr, arrays by dtype, shape and a hash of their bytes, dataclasses and objects by type and fields."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else repr(f)  # JSON has no inf / nan
    if isinstance(value, enum.Enum):
        return f"{type(value).__qualname__}.{value.name}"
    if isinstance(value, np.ndarray):
        data = np.ascontiguousarray(value)
        return {"array": str(data.dtype), "shape": list(data.shape), "sha256": hashlib.sha256(data.tobytes()).hexdigest()}
    if isinstance(value, Path):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"type": _type_name(value), **fields}
    if isinstance(value, Mapping):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return sorted((canonical(v) for v in value), key=repr)
    if isinstance(value, type) or callable(value):
        return {
            "callable": _type_name(value) if isinstance(value, type) else f"{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', repr(value))}"
        }
    state = getattr(value, "__dict__", None)
    if state is not None:
        return {"type": _type_name(value), **{k: canonical(v) for k, v in sorted(state.items())}}
    return {"type": _type_name(value), "repr": repr(value)}


def _type_name(value: Any) -> str:
    cls = value if isinstance(value, type) else type(value)
    return f"{cls.__module__}.{cls.__qualname__}"


def digest(value: Any) -> str:
    """The sha256 of ``value``'s canonical JSON."""
    return hashlib.sha256(json.dumps(canonical(value), sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def scenario_record(argument: Any, scenario: Any) -> dict[str, Any]:
    """The scenario as flown (``scenario``: the loaded Scenario) and, for a file, its bytes' hash."""
    record: dict[str, Any] = {"name": scenario.name, "sha256": digest(scenario)}
    from quadctl.scenarios.files import is_scenario_path

    if not isinstance(argument, str) or not is_scenario_path(argument):
        return record
    path = Path(argument)
    try:
        record["file_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:  # loaded a moment ago; vanished since: the loaded Scenario's hash still holds it
        pass
    record["file"] = str(path.resolve())
    return record


def effective_fly_options(fly_options: Mapping[str, Any]) -> dict[str, Any]:
    """Every option of :func:`quadctl.runner.fly` a sweep passes on, at the value the flight will use:
    the defaults filled in and ``control_dt=None`` written as the physics step it means."""
    import dataclasses

    from quadctl.montecarlo.sampling import SAMPLE_ARGUMENTS
    from quadctl.spec import FlightSpec
    from quadctl.stages.sensors import SensorNoise

    out: dict[str, Any] = {}
    for f in dataclasses.fields(FlightSpec):
        if f.name in ("controller", "scenario") or f.name in SAMPLE_ARGUMENTS:
            continue
        out[f.name] = fly_options.get(f.name, f.default)
    if out.get("sensor_noise") is None:  # the spec's None is no noise
        out["sensor_noise"] = SensorNoise()
    if out.get("control_dt") is None:
        out["control_dt"] = out["physics_dt"]
    else:
        out["control_dt"] = float(out["control_dt"])
    out["physics_dt"] = float(out["physics_dt"])
    return out


def controller_record(name: str, fly_options: Mapping[str, Any]) -> str:
    """A hash of the gains controller ``name`` flies with (the defaults, or ``gains`` with
    ``set_gains``) and of the source files of its class and its gains' class."""
    from quadctl.controllers import make_gains
    from quadctl.controllers.base import controller_entry

    entry = controller_entry(name)
    gains = make_gains(name, fly_options.get("gains"), **dict(fly_options.get("set_gains") or {}))
    sources = sorted({_source_hash(entry.factory), _source_hash(entry.gains_type)})
    return digest({"gains": gains, "sources": sources})


def _source_hash(obj: Any) -> str:
    try:
        path = inspect.getsourcefile(obj)
    except TypeError:  # built in: no file
        path = None
    return _file_hash(path) if path else _type_name(obj)


@lru_cache(maxsize=256)
def _file_hash(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return f"unreadable:{path}"


#: Where a flight's code starts: every quadctl module it imports, at any depth, defines its numbers.
FLIGHT_ENTRY = "quadctl.runner"
#: Packages a flight reaches only to draw its result (FlightResult.plot): they cannot move a number.
DRAWING_ONLY = ("quadctl.plots",)


def _statements(tree: Any) -> Iterator[Any]:
    """Every statement of a parsed module, in function, class and block bodies too (an import is a
    statement: the expressions between them need no visit)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        yield node
        for block in ("body", "orelse", "finalbody", "handlers", "cases"):
            stack.extend(getattr(node, block, ()))


def _source_file(root: Path, name: str) -> Path | None:
    """The ``.py`` file of module ``name`` of the package in ``root`` (None: no such module, or not
    Python source)."""
    base = root.joinpath(*name.split(".")[1:])
    for path in (base / "__init__.py", base.with_name(base.name + ".py")) if "." in name else (base / "__init__.py",):
        if path.is_file():
            return path
    return None


def flight_modules(entry: str = FLIGHT_ENTRY) -> list[str]:
    """The modules of ``entry``'s package that it imports, directly or through another, anywhere in their bodies
    (function-level imports too): read from the source files, importing nothing but the top package's
    location (``find_spec`` of a submodule would import its packages, figures and all). Commands,
    figures, videos and reports are not among them, so an edit to them leaves a sweep resumable."""
    import ast
    import importlib.util

    top = entry.split(".")[0]
    spec = importlib.util.find_spec(top)
    root = Path(spec.origin).parent if spec is not None and spec.origin and spec.submodule_search_locations else None

    def source(name: str) -> Path | None:
        return _source_file(root, name) if root is not None and name.split(".")[0] == top else None

    seen: set[str] = set()
    todo = [entry]
    while todo:
        name = todo.pop()
        path = source(name)
        if name in seen or name.startswith(DRAWING_ONLY) or path is None:
            continue
        seen.add(name)
        parts = name.split(".")
        for i in range(1, len(parts)):  # a module's packages run their __init__ first
            todo.append(".".join(parts[:i]))
        tree = ast.parse(path.read_text(encoding="utf-8"))
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in _statements(tree):
            if isinstance(node, ast.Import):
                todo += [a.name for a in node.names if a.name.split(".")[0] == top]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
                if base.split(".")[0] != top:
                    continue
                todo.append(base)
                todo += [f"{base}.{a.name}" for a in node.names if source(f"{base}.{a.name}") is not None]
    return sorted(seen)


@lru_cache(maxsize=1)
def code_record() -> dict[str, Any]:
    """quadctl's version, a hash of each module a flight runs (:func:`flight_modules`, by path in the
    package) and of each MJCF model file, and the versions of :data:`LIBRARIES`."""
    import importlib.metadata

    import quadctl

    root = Path(quadctl.__file__).parent
    files = {}
    for name in flight_modules():
        path = _source_file(root, name)
        files[path.relative_to(root).as_posix()] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    from quadctl.model import models_dir

    models = models_dir()  # the MJCF files: a changed inertia or actuator moves every MuJoCo flight
    for path in sorted(models.rglob("*.xml")):
        files[f"models/{path.relative_to(models).as_posix()}"] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    libraries = {}
    for lib in LIBRARIES:
        try:
            libraries[lib] = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            libraries[lib] = "absent"
    return {"quadctl": quadctl.__version__, "libraries": libraries, "files": dict(sorted(files.items()))}


def sweep_definition(scenario_argument: Any, scenario: Any, seed: int, perturbations: Any, fly_options: Mapping[str, Any]) -> dict[str, Any]:
    """What every flight of a sweep shares (controllers and sample ids aside), as plain JSON."""
    return {
        "scenario": scenario_record(scenario_argument, scenario),
        "seed": int(seed),
        "perturbations": canonical(perturbations),
        "fly_options": canonical(effective_fly_options(fly_options)),
        "code": code_record(),
    }


def differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """The dotted paths at which two JSON values differ (at most the first few of a big change)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            out += differences(old.get(key), new.get(key), f"{prefix}.{key}" if prefix else str(key))
        return out
    return [] if old == new else [prefix or "(all)"]
