"""Every command in the README's fenced ``bash`` blocks runs as written, and its ``python`` blocks run too.

The commands run in order, in one temporary directory (so a file one command writes is there for the
next: the gains file `quadctl tune` writes is the one `quadctl fly --gains` reads), through `bash -c`
with the command's text unchanged. `quadctl` and `python` on the PATH are this checkout's (a wrapper
runs ``python -m quadctl`` with the checkout first on PYTHONPATH). What differs from a user's shell is
stated here and nowhere else:

* SETUP: the two set-up commands are not run (they install into the running environment, and the
  second runs this suite); `.ci/run` runs the second verbatim.
* SHORTER: a documented command whose flight or budget is long runs with a smaller one; the table maps
  the documented text to what runs, and each entry must still be in the README (a stale entry fails).
* pip: `python` is a virtual environment of this test over the running interpreter's packages, so a
  `pip install` of the examples installs there (PIP_NO_DEPS: their dependency, quadctl, is the
  checkout); the README runs it from the checkout's root, so the temporary directory holds a copy of
  ``examples/``.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

SETUP = {
    "python -m pip install -e . && quadctl reproduce --out results/reproduce": "installs into the test's environment; reproduce is tested in tests/test_reproduce.py",
    "python -m pip install -e '.[test]' && python -m pytest -q": "installs into the test's environment and runs this suite (.ci/run runs it verbatim)",
}

#: documented command -> the command run: only a duration, a sample count (flights, frames a second) or a budget changes.
SHORTER = {
    # a 70 s flight's video is 2,100 frames of software rendering: 3 s of it at 10 frames a second
    "quadctl fly --scenario 2 --rerun flight.rrd --video flight.mp4": "quadctl fly --scenario 2 --rerun flight.rrd --video flight.mp4 --duration 3 --fps 10",
    # 20 samples x 5 controllers: 2 samples each
    "quadctl montecarlo --controllers all --scenario 2 --runs 20 --seed 7 --out results/montecarlo/s2":
        "quadctl montecarlo --controllers all --scenario 2 --runs 2 --seed 7 --out results/montecarlo/s2 --no-plots",
    # 16 candidates x 4 training flights and a held-out evaluation: 2 candidates, no evaluation
    "quadctl tune pid --trials 16 --samples 1 --out my-pid.toml": "quadctl tune pid --trials 2 --batch 2 --startup 2 --samples 1 --heldout-samples 0 --out my-pid.toml",
}  # fmt: skip

#: a documented command's exit status other than 0 (the README says so beside it).
EXITS = {"quadctl fly --scenario 2 --fault rotor1-half": 1}  # NDOB-AFNTSM diverges at 20.6 s: exit 1

#: files a command must leave in the working directory (checked after it ran).
WRITES = {
    "quadctl fly --scenario 2 --save flight.npz --plot figs": ["flight.npz", "figs"],
    "quadctl fly --scenario 2 --rerun flight.rrd --video flight.mp4": ["flight.rrd", "flight.mp4"],
    "quadctl montecarlo --controllers all --scenario 2 --runs 20 --seed 7 --out results/montecarlo/s2": ["results/montecarlo/s2/results.parquet"],
    "quadctl tune pid --trials 16 --samples 1 --out my-pid.toml": ["my-pid.toml"],
}


def fenced_blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M)


def shell_commands(block: str) -> list[str]:
    """One command per line, a trailing backslash joining lines; comments and blank lines dropped."""
    commands, pending = [], ""
    for line in block.splitlines():
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1]
            continue
        line = pending + line
        pending = ""
        words = shlex.split(line, comments=True)  # the comment stripped by the shell's own rule
        if words:
            commands.append(line[: _comment_start(line)].strip())
    return commands


def _comment_start(line: str) -> int:
    """Where an unquoted `#` that starts a word begins (len(line) if none)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return i
    return len(line)


def readme_commands() -> list[str]:
    text = README.read_text(encoding="utf-8")
    return [c for block in fenced_blocks(text, "bash") for c in shell_commands(block)]


def test_the_parser_reads_comments_continuations_and_quotes():
    block = "quadctl a --x 1   # a comment\n\nquadctl b \\\n    --y '#not a comment'\n# only a comment\n"
    assert shell_commands(block) == ["quadctl a --x 1", "quadctl b     --y '#not a comment'"]


def test_the_readme_has_the_setup_commands_first_and_no_bracket_notation():
    commands = readme_commands()
    assert commands[:2] == list(SETUP)
    head = README.read_text(encoding="utf-8").splitlines()[:40]
    assert all(c in head for c in SETUP), "both set-up commands within the README's first 40 lines"
    assert len(README.read_text(encoding="utf-8").splitlines()) <= 300
    for command in commands[2:]:
        assert not re.search(r"\[(--|-[a-z]|[A-Z]+\])", command), f"bracket notation is not pasteable: {command}"
    for documented in list(SHORTER) + list(WRITES) + list(EXITS):
        assert documented in commands, f"test table entry not in the README any more: {documented}"


@pytest.fixture(scope="module")
def shell(tmp_path_factory):
    """A working directory with a copy of examples/, and an environment whose `python` is a virtual
    environment's over this interpreter's packages (what `pip install` there installs stays there) and
    whose `quadctl` is this checkout's."""
    work = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "examples", work / "examples", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "build"))
    venv = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True, timeout=120)
    bin_dir = venv / "bin"
    python = bin_dir / "python"
    (bin_dir / "quadctl").write_text(f'#!/bin/sh\nexec "{python}" -m quadctl "$@"\n')
    (bin_dir / "quadctl").chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "PIP_NO_DEPS": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}  # fmt: skip
    env.pop("VIRTUAL_ENV", None)
    env.pop("MUJOCO_GL", None)  # the video picks its own headless backend, as for a user
    return work, env


def test_every_readme_command_runs(shell):
    work, env = shell
    ran = []
    for documented in readme_commands():
        if documented in SETUP:
            continue  # SETUP says why
        command = SHORTER.get(documented, documented)
        proc = subprocess.run(["bash", "-c", command], cwd=work, env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == EXITS.get(documented, 0), f"{command!r} exited {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        for path in WRITES.get(documented, []):
            assert (work / path).exists(), f"{command!r} did not write {path}"
        ran.append(command)
    assert len(ran) >= 10, ran  # the tour's commands, not an empty parse


def test_every_readme_python_block_runs(shell):
    work, env = shell
    blocks = fenced_blocks(README.read_text(encoding="utf-8"), "python")
    assert blocks
    for code in blocks:
        proc = subprocess.run([sys.executable, "-c", code], cwd=work, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{code}\n{proc.stderr[-2000:]}"
