"""The tree is formatted by the project's one formatter, ruff, and passes its checks (pyproject.toml [tool.ruff])."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


FOLDERS = ["quadctl", "tests", "experiments", "examples"]


def _ruff() -> str:
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists():
        pytest.skip("ruff is not installed (the test extra installs it)")
    return ruff


@pytest.mark.system
def test_the_tree_is_formatted():
    ruff = _ruff()
    proc = subprocess.run([ruff, "format", "--check", "quadctl", "tests", "experiments", "examples"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"run `ruff format quadctl tests experiments examples`:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"


@pytest.mark.system
def test_the_tree_passes_ruff_check():
    """No unused import or variable, no undefined name, no statement or syntax error ([tool.ruff.lint])."""
    proc = subprocess.run([_ruff(), "check", "--no-cache", *FOLDERS], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"run `ruff check quadctl tests experiments examples`:\n{proc.stdout[-3000:]}{proc.stderr[-2000:]}"
