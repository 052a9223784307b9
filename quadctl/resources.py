"""The data files that ship with quadctl: the MJCF models and the scenario files, found from the package.

The repository keeps them at its top level, ``models/*.xml`` and ``scenarios/*.toml``; the wheel carries
them inside the package as ``quadctl/_data/models`` and ``quadctl/_data/scenarios`` (pyproject.toml maps
the two folders in). Both are looked up from the imported package through :mod:`importlib.resources`,
so the working directory never matters:

* installed from a wheel (``pip install .`` or ``pip install quadctl-*.whl``): ``quadctl/_data/<folder>``;
* an editable install (``pip install -e .``, a .pth file pointing at the checkout) or a checkout on
  ``PYTHONPATH``: the package folder is the checkout's ``quadctl/``, which has no ``_data/``, so its
  sibling ``<folder>/`` is used, and only when that parent folder is quadctl's own checkout (its
  ``pyproject.toml`` names the project): an installed package never picks up an unrelated top-level
  ``models/`` in site-packages.

:func:`quadctl.model.models_dir` adds the ``$QUADCTL_MODELS`` override on top of :func:`data_dir`.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path

from quadctl.errors import ConfigError, UnknownNameError

#: The shipped folders: name -> the file pattern the wheel carries (pyproject.toml, package-data).
DATA_FOLDERS = {"models": "*.xml", "scenarios": "*.toml"}
_PROJECT_LINE = 'name = "quadctl"'


def _package_root() -> Path:
    root = importlib.resources.files("quadctl")
    if not isinstance(root, Path):  # a zip import or another non-file loader: MuJoCo needs real files
        raise ConfigError(f"the quadctl package at {str(root)!r} is not a folder on disk; install it with pip")
    return root


def _is_checkout(folder: Path) -> bool:
    try:
        return _PROJECT_LINE in (folder / "pyproject.toml").read_text(encoding="utf-8")
    except OSError:
        return False


@functools.cache  # the package does not move while it runs; every flight asks (the model's path)
def data_dir(name: str) -> Path:
    """The shipped folder ``name`` ("models" or "scenarios"): inside the package, or the checkout's."""
    if name not in DATA_FOLDERS:
        raise UnknownNameError("data folder", name, list(DATA_FOLDERS))
    package = _package_root()
    inside = package / "_data" / name
    if inside.is_dir():
        return inside
    checkout = package.parent
    if _is_checkout(checkout) and (checkout / name).is_dir():
        return checkout / name
    raise ConfigError(f"quadctl's {name}/ folder is missing: not in {str(inside)!r} (wheel) nor beside the package in a checkout; reinstall quadctl")


def scenarios_dir() -> Path:
    """The folder of the bundled scenario files (scenarios/paper-1.toml, paper-2.toml, ...)."""
    return data_dir("scenarios")


def bundled_scenarios() -> list[str]:
    """The file names of the bundled scenario files, sorted."""
    return sorted(p.name for p in scenarios_dir().glob(DATA_FOLDERS["scenarios"]) if p.is_file())


def scenario_file(name: str) -> Path:
    """The bundled scenario file ``name`` ("paper-1.toml", or "paper-1"), e.g. to copy and edit it."""
    file = name if name.lower().endswith(".toml") else f"{name}.toml"
    known = bundled_scenarios()
    if file not in known:
        raise UnknownNameError("bundled scenario file", name, known)
    return scenarios_dir() / file


__all__ = ["DATA_FOLDERS", "bundled_scenarios", "data_dir", "scenario_file", "scenarios_dir"]
