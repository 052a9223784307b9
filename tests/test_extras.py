"""Optional extras: a feature whose package is missing says, in one line and exit 2, which extra installs
it; the core (threads sweeps included) works without any of them; pyproject.toml and quadctl.extras
name the same extras. A missing package is made by setting ``sys.modules[name] = None`` in a fresh
interpreter, which makes every import of it fail as an uninstalled one does (ModuleNotFoundError)."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from quadctl.extras import EXTRAS, MissingExtraError, require_extra

ROOT = Path(__file__).resolve().parent.parent


def without(modules: list[str], code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter where none of ``modules`` is installed: importing one (or a
    submodule) raises ModuleNotFoundError, as an absent package does (``sys.modules[name] = None``
    would not: pyarrow's probe for pandas reads such a None as a module and fails)."""
    prelude = (
        "import importlib.abc, sys\n"
        "class _Absent(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        f"        if name.partition('.')[0] in {set(modules)!r}:\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
        "sys.meta_path.insert(0, _Absent())\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    return subprocess.run([sys.executable, "-c", prelude + code], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def cli_without(modules: list[str], args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return without(modules, f"from quadctl.cli import main\nsys.exit(main({args!r}))", cwd)


def errors(proc: subprocess.CompletedProcess) -> list[str]:
    return [line for line in proc.stderr.splitlines() if not line.startswith("quadctl: compiling")]


def test_the_message_names_the_feature_and_the_extra():
    with pytest.raises(MissingExtraError) as info:
        require_extra("quadctl_no_such_package", "tune", "quadctl tune")
    assert str(info.value) == "quadctl tune needs the 'tune' extra: pip install 'quadctl[tune]'"
    assert require_extra("json", "tune", "anything").dumps([1]) == "[1]"  # an installed module comes back
    with pytest.raises(ValueError, match="unknown extra"):
        require_extra("json", "no-such-extra", "x")


def test_pyproject_declares_every_extra_and_the_test_extra_installs_all_of_them():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    optional = project["optional-dependencies"]
    assert set(EXTRAS) <= set(optional)
    assert "quadctl[all]" in optional["test"]
    (all_spec,) = optional["all"]
    assert set(all_spec[all_spec.index("[") + 1 : all_spec.index("]")].split(",")) == set(EXTRAS)
    core = " ".join(project["dependencies"])
    for package in ("optuna", "dask", "gymnasium"):
        assert package not in core, f"{package} belongs to an extra, not the core"
    for package in ("mujoco", "dm-control", "numpy", "mediapy", "rerun-sdk"):
        assert package in core, f"{package} is a core dependency"


@pytest.mark.system  # a fresh interpreter without the packages
def test_tune_without_optuna_is_one_line_naming_the_tune_extra(tmp_path):
    proc = cli_without(["optuna"], ["tune", "pid", "--trials", "1"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert errors(proc) == ["quadctl: error: quadctl tune needs the 'tune' extra: pip install 'quadctl[tune]'"]
    assert not (tmp_path / "results").exists()  # nothing flown or written


@pytest.mark.system  # a fresh interpreter without the packages
@pytest.mark.parametrize("command", [["montecarlo", "--scheduler", "local", "--runs", "1"], ["tune", "pid", "--scheduler", "local", "--trials", "1"]])
def test_a_dask_scheduler_without_distributed_names_the_cluster_extra(tmp_path, command):
    proc = cli_without(["dask", "distributed"], command, tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert errors(proc) == ["quadctl: error: --scheduler local needs the 'cluster' extra: pip install 'quadctl[cluster]'"]


@pytest.mark.system  # a fresh interpreter without the packages
def test_montecarlo_and_to_pandas_without_pandas_name_the_montecarlo_extra(tmp_path):
    proc = cli_without(["pandas"], ["montecarlo", "--runs", "1", "--out", "mc"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert errors(proc) == ["quadctl: error: quadctl montecarlo needs the 'montecarlo' extra: pip install 'quadctl[montecarlo]'"]
    assert not (tmp_path / "mc").exists()
    code = "from quadctl.runner import fly\ntry:\n    fly('pid', '1', duration=3).to_pandas()\nexcept Exception as exc:\n    print(exc)"
    proc = without(["pandas"], code, tmp_path)
    assert proc.stdout.strip() == "FlightResult.to_pandas needs the 'montecarlo' extra: pip install 'quadctl[montecarlo]'", proc.stderr


@pytest.mark.system  # a fresh interpreter without the packages
def test_a_threads_sweep_and_the_environment_need_no_extra_but_their_own(tmp_path):
    """montecarlo's default scheduler flies without dask; quadctl.env imports without gymnasium, whose
    adapter then names the gym extra."""
    proc = cli_without(["dask", "distributed", "optuna", "gymnasium"],
                       ["montecarlo", "--controllers", "pid", "--scenario", "1", "--runs", "2", "--no-plots", "--no-progress", "--out", "mc"], tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "mc" / "results.parquet").is_file()
    proc = without(
        ["gymnasium"], "import quadctl.env\ntry:\n    import quadctl.env.gym\nexcept Exception as exc:\n    print(type(exc).__name__, exc)", tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "MissingExtraError quadctl.env.gym (quadctl/Track-v0) needs the 'gym' extra: pip install 'quadctl[gym]'"


@pytest.mark.system  # a fresh interpreter without the packages
def test_the_main_job_needs_no_extra(tmp_path):
    """The reproduction (one scenario and timing here, flights cut at 6 s: the same code path as
    `quadctl reproduce`) flies, writes its tables, figures and recordings with every extra's packages missing."""
    code = (
        "from quadctl.reproduce import write_reproduction\n"
        "write_reproduction('out', videos=False, scenarios=('1',), timings=('zoh',), starts=('origin',), processes=1, members=2, duration=6.0)\n"
        "print(sorted(m for m in ('optuna', 'dask', 'distributed', 'pandas', 'gymnasium') if sys.modules.get(m)))"
    )
    proc = without(["optuna", "dask", "distributed", "pandas", "gymnasium"], code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Warning" not in proc.stderr, proc.stderr  # the recordings' blueprint too (rerun's arrow arrays, no pandas)
    assert proc.stdout.strip().splitlines()[-1] == "[]"
    written = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"tables.md", "figures", "scenario1_ndob-afntsm.rrd", "scenario1_all_methods.rrd"} <= written, written
