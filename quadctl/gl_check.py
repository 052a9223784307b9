"""OpenGL checked before a flight, so a flight is never lost to a rendering setup that cannot work.

Two checks, both one :class:`~quadctl.errors.ConfigError` line:

* :func:`check_mujoco_gl_variable`, for every command and before ``mujoco`` is imported: ``mujoco``
  refuses to import at all (a RuntimeError) when ``MUJOCO_GL`` holds a value it does not know.
* :func:`check_offscreen_gl`, for commands that render videos: the backend
  :func:`quadctl.video.gl_backend` picks must create a GL context now (tried in a short subprocess, as
  the backend choice does), e.g. ``MUJOCO_GL=osmesa`` without libOSMesa, or ``glfw`` without a display.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys

from quadctl.errors import ConfigError

# what mujoco/rendering/classic/gl_context.py accepts (mujoco 3.x and 4.x)
_MUJOCO_GL_VALUES = ("", "disable", "disabled", "off", "false", "0", "enable", "enabled", "on", "true", "1", "glfw")
_MUJOCO_GL_BY_SYSTEM = {"Linux": ("glx", "egl", "osmesa"), "Windows": ("wgl",), "Darwin": ("cgl",)}
_verified: set[str] = set()


def check_mujoco_gl_variable() -> None:
    """Refuse a ``MUJOCO_GL`` value that would make ``import mujoco`` fail."""
    value = os.environ.get("MUJOCO_GL", "").lower().strip()
    valid = _MUJOCO_GL_VALUES + _MUJOCO_GL_BY_SYSTEM.get(platform.system(), ())
    if value not in valid:
        names = ", ".join(v for v in valid if v)
        raise ConfigError(f"environment variable MUJOCO_GL must be unset or one of {names}, got {os.environ['MUJOCO_GL']!r}")


def check_offscreen_gl() -> str:
    """The backend videos will render with, shown to make an OpenGL context and MuJoCo's rendering
    context on it (in a short subprocess, once per process); else ConfigError."""
    from quadctl.video import gl_backend

    backend = gl_backend()  # an unknown name, or no candidate that works, is a ConfigError here
    if backend not in _verified:
        error = _probe(backend)
        if error is not None:
            hint = {"glfw": "glfw needs a display (DISPLAY)", "osmesa": "install libOSMesa", "egl": "install EGL (libEGL)"}.get(backend, "")
            raise ConfigError(f"MUJOCO_GL={backend} cannot render offscreen ({error}); {hint}, or choose another MUJOCO_GL (checked before flying)"[:500])
        _verified.add(backend)
    return backend


_PROBE = """
import warnings
warnings.simplefilter("error")  # glfw reports a missing display only as a warning
import mujoco
from mujoco.{name} import GLContext
context = GLContext(16, 16)
context.make_current()
mujoco.MjrContext(mujoco.MjModel.from_xml_string("<mujoco/>"), mujoco.mjtFontScale.mjFONTSCALE_100)
context.free()
"""


def _probe(name: str) -> str | None:
    """None if ``name`` makes a GL context and an MjrContext in a fresh interpreter, else its last error line."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["MUJOCO_GL"] = name
    if name in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = name
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE.format(name=name)], env=env, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return str(exc)
    if proc.returncode == 0:
        return None
    # the first exception's own line (not the traceback's frames, nor a later "Exception ignored in __del__")
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not ln.startswith((" ", "Traceback", "Exception ignored"))]
    return lines[0].strip() if lines else f"exit code {proc.returncode}"


__all__ = ["check_mujoco_gl_variable", "check_offscreen_gl"]
