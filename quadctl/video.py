"""Render a stored flight to a video with MuJoCo's offscreen renderer (headless), written by mediapy.

``render_video(result, "flight.mp4")`` never re-flies: for each video frame at t_k = start + k/fps it
takes the stored sample holding at t_k (sample j holds over [time[j], time[j] + dt)), sets the free
joint's qpos from it (position + quaternion of the ZYX Euler angles), runs ``mj_forward`` and renders.
The scene also shows the reference path (wide grey line), the path flown so far (thin blue line), the
current reference point (green dot), and an overlay of time and tracking error (MuJoCo's own font,
``mjr_overlay``). Cameras: "chase" is the MJCF camera that follows the vehicle; "overview" is a free
camera aimed at the middle of the reference and flown paths, far enough back to keep both in view.

OpenGL backend. ``mujoco`` freezes its choice of ``MUJOCO_GL`` when it is first imported (quadctl
imports it early), so this module does not depend on that choice: before the first GL context is
created it picks a backend and builds the context from that backend's module (``mujoco.egl``,
``mujoco.osmesa`` or ``mujoco.glfw``) itself. The choice, made once per process:

* ``MUJOCO_GL`` set to egl / osmesa / glfw: that one, as the user asked;
* else ``PYOPENGL_PLATFORM`` already set to egl / osmesa (PyOpenGL can serve only that one): that one;
* else with a ``DISPLAY`` / ``WAYLAND_DISPLAY``: glfw, then egl, then osmesa;
* else (headless): egl, falling back to osmesa.

When there is more than one candidate each is tried in a short subprocess (PyOpenGL cannot switch
platform once imported, so a failed EGL attempt in this process would also break OSMesa); the first
that creates a context wins. ``MUJOCO_GL`` and ``PYOPENGL_PLATFORM`` are then set in ``os.environ`` if
they were unset, so child processes and later ``mujoco`` imports agree. Nothing is changed at import.

Frame count: the video covers [start, start + duration) and has ``ceil(duration * fps)`` frames
(computed with a 1e-9 tolerance, so 2 s at 30 fps is exactly 60 frames); ``duration`` defaults to
the stored flight from ``start`` to its end (the scenario's duration, or the last stored sample + dt
for a diverged flight).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

from quadctl.atomic import atomic_path
from quadctl.errors import ConfigError, require
from quadctl.frames import euler_to_quat
from quadctl.params import VEHICLE_BODY
from quadctl.result import FlightResult

_BACKENDS = ("egl", "osmesa", "glfw")
_backend: str | None = None

MAX_FPS = 240
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov")
MAX_PATH_SEGMENTS = 250  # reference / flown path drawn with at most this many line segments each
REFERENCE_RGBA = (0.75, 0.75, 0.75, 1.0)
FLOWN_RGBA = (0.1, 0.6, 1.0, 1.0)
TARGET_RGBA = (0.2, 0.9, 0.2, 1.0)


def _headless() -> bool:
    return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


# --- OpenGL backend --------------------------------------------------------------------------------------
def gl_backend() -> str:
    """The OpenGL backend offscreen rendering uses in this process (chosen on first call, see module doc)."""
    global _backend
    if _backend is not None:
        return _backend
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if requested:
        if requested not in _BACKENDS:
            raise ConfigError(f"MUJOCO_GL must be one of {', '.join(_BACKENDS)} for offscreen rendering, got {requested!r}")
        candidates = [requested]
    elif platform in ("egl", "osmesa"):
        candidates = [platform]
    elif not _headless():
        candidates = ["glfw", "egl", "osmesa"]
    else:
        candidates = ["egl", "osmesa"]
    chosen = candidates[0]
    if len(candidates) > 1:
        failures = []
        for name in candidates:
            error = _probe(name)
            if error is None:
                chosen = name
                break
            failures.append(f"{name}: {error}")
        else:
            raise ConfigError("no OpenGL backend can render offscreen (" + "; ".join(failures) + "); install EGL or OSMesa, or set MUJOCO_GL")
    os.environ.setdefault("MUJOCO_GL", chosen)
    if chosen in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
    _backend = chosen
    return chosen


def _probe(name: str) -> str | None:
    """None if ``name`` creates a GL context in a fresh interpreter, else the last line of its error."""
    code = f"from mujoco.{name} import GLContext\nc = GLContext(16, 16)\nc.make_current()\nc.free()\n"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["MUJOCO_GL"] = name
    try:
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return str(exc)
    if proc.returncode == 0:
        return None
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {proc.returncode}"


def _gl_context(width: int, height: int):
    backend = gl_backend()
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext(width, height)


class _Offscreen:
    """MjvScene + MjrContext on our own GL context: mujoco.Renderer without its frozen backend choice."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, cam: mujoco.MjvCamera, max_extra: int) -> None:
        self.model, self.width, self.height = model, width, height
        self._gl = _gl_context(width, height)
        self.con = None
        try:
            self._gl.make_current()
            scale = mujoco.mjtFontScale.mjFONTSCALE_150 if width >= 480 else mujoco.mjtFontScale.mjFONTSCALE_100
            self.con = mujoco.MjrContext(model, scale)
        except Exception:
            self.close()
            raise
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + max_extra + 100)
        self.opt = mujoco.MjvOption()
        self.pert = mujoco.MjvPerturb()
        self.cam = cam
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self.reflections, self.shadows = True, True

    def update(self, data: mujoco.MjData) -> None:
        mujoco.mjv_updateScene(self.model, data, self.opt, self.pert, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.reflections
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows

    def add_line(self, a: np.ndarray, b: np.ndarray, rgba: np.ndarray, width: float) -> None:
        if self.scene.ngeom >= self.scene.maxgeom:
            return
        geom = self.scene.geoms[self.scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
        self.scene.ngeom += 1

    def add_sphere(self, p: np.ndarray, radius: float, rgba: np.ndarray) -> None:
        if self.scene.ngeom >= self.scene.maxgeom:
            return
        geom = self.scene.geoms[self.scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0.0, 0.0]), p, np.eye(3).ravel(), rgba)
        self.scene.ngeom += 1

    def render(self, overlays: list[tuple[int, str, str]]) -> np.ndarray:
        mujoco.mjr_render(self.rect, self.scene, self.con)
        for gridpos, left, right in overlays:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, gridpos, self.rect, left, right, self.con)
        mujoco.mjr_readPixels(self._rgb, None, self.rect, self.con)
        return np.flipud(self._rgb).copy()

    def close(self) -> None:
        if self.con is not None:
            self.con.free()
            self.con = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None


# --- cameras ----------------------------------------------------------------------------------------------
OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION = 45.0, -40.0  # deg: from the -x/-y side, looking down, like the MJCF camera


def overview_camera(model: mujoco.MjModel, points: np.ndarray) -> mujoco.MjvCamera:
    """A free camera that keeps every point (reference and flown path) in view for the whole video."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    radius = 0.5 * float(np.linalg.norm(hi - lo)) + 0.4  # + the vehicle's size
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = 0.5 * (lo + hi)
    cam.distance = radius / math.sin(math.radians(0.5 * float(model.vis.global_.fovy)))
    cam.azimuth, cam.elevation = OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION
    return cam


def _fixed_camera(model: mujoco.MjModel, name: str) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = model.camera(name).id
    return cam


def check_options(*, camera: str = "chase", fps: int = 30, width: int = 640, height: int = 480, plant: str = "mujoco") -> mujoco.MjModel:
    """Validate the video options before anything is flown or rendered; return the model to render."""
    from quadctl.model import build_model

    model, _ = build_model("rotors" if plant == "rotors" else "body")
    _check_int("fps", fps, 1, MAX_FPS)
    _check_int("width", width, 2, int(model.vis.global_.offwidth), even=True)
    _check_int("height", height, 2, int(model.vis.global_.offheight), even=True)
    cameras = [model.camera(i).name for i in range(model.ncam)]
    if camera not in cameras:
        raise ConfigError(f"camera must be one of {', '.join(cameras)}, got {camera!r}")
    return model


# --- the video ---------------------------------------------------------------------------------------------
def frame_times(result: FlightResult, *, fps: int = 30, start: float = 0.0, duration: float | None = None) -> np.ndarray:
    """The times of the video frames: start + k/fps for k = 0 .. ceil(duration*fps) - 1 (see module doc)."""
    end = flight_end(result)
    fps = _check_int("fps", fps, 1, MAX_FPS)
    require(isinstance(start, (int, float)) and math.isfinite(start) and 0.0 <= start < end, "start", f"in [0, {end:g}) s (the stored flight)", start)
    if duration is None:
        duration = end - start
    room = end - start
    require(isinstance(duration, (int, float)) and math.isfinite(duration) and 0.0 < duration <= room + 1e-9, "duration", f"in (0, {room:g}] s (start to the end of the stored flight)", duration)
    n = max(1, math.ceil(duration * fps - 1e-9))
    return start + np.arange(n) / fps


def flight_end(result: FlightResult) -> float:
    """End of the stored flight: the scenario duration, or the last stored sample + dt if it diverged."""
    if len(result) == 0:
        raise ConfigError("the flight has no samples to render (it diverged at its first step)")
    end = float(result.time[-1]) + float(result.dt)
    planned = result.info.get("duration")
    if planned is not None:
        end = min(end, float(planned))
    return end


def render_video(
    result: FlightResult,
    path: str | Path,
    *,
    camera: str = "chase",
    fps: int = 30,
    width: int = 640,
    height: int = 480,
    start: float = 0.0,
    duration: float | None = None,
    crf: float | None = None,
    reflections: bool = False,
    draft: bool = False,
) -> Path:
    """Render ``result`` from ``camera`` to ``path``: "chase" (the MJCF camera that follows the vehicle),
    "overview" (a free camera framing the whole reference and flown path), or any other model camera.

    ``fps``, ``width`` and ``height`` are positive integers, width and height even (H.264) and within
    the model's offscreen buffer (models/quadrotor.xml: 1280 x 720). ``start`` and ``duration`` (s) pick
    a part of the flight (default: all of it). ``crf`` is the H.264 quality (ffmpeg's default when
    None); ``reflections`` turns on the floor's reflection, which doubles the rendering time; ``draft``
    turns off shadows and anti-aliasing (about 3x faster on a software OpenGL such as llvmpipe).
    Invalid options raise :class:`ConfigError` naming the parameter, the bound and the value.
    Returns the path.
    """
    import imageio_ffmpeg
    import mediapy

    if not isinstance(result, FlightResult):
        raise ConfigError(f"result must be a FlightResult, got {type(result).__name__}")
    model = check_options(camera=camera, fps=fps, width=width, height=height, plant=result.plant)
    times = frame_times(result, fps=fps, start=start, duration=duration)
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(f"path must end in one of {', '.join(VIDEO_SUFFIXES)} (H.264), got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)

    # Stored sample holding at each frame time.
    idx = np.clip(np.searchsorted(result.time, times, side="right") - 1, 0, len(result) - 1)
    pos = result.states[:, 0:3]
    ref = result.references[:, 0:3]
    err = np.linalg.norm(pos - ref, axis=1)
    step = max(1, math.ceil(len(result) / MAX_PATH_SEGMENTS))
    ref_pts = ref[::step]
    if len(ref_pts) and not np.array_equal(ref_pts[-1], ref[-1]):
        ref_pts = np.vstack([ref_pts, ref[-1]])
    flown_idx = np.arange(0, len(result), step)

    data = mujoco.MjData(model)
    joint = model.body(VEHICLE_BODY).jntadr[0]
    qadr = int(model.jnt_qposadr[joint])
    ref_rgba = np.array(REFERENCE_RGBA, dtype=np.float32)
    flown_rgba = np.array(FLOWN_RGBA, dtype=np.float32)
    target_rgba = np.array(TARGET_RGBA, dtype=np.float32)
    title = f"{result.controller}  scenario {result.scenario}"
    failure_t = result.failure.get("time") if result.failure else None

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    cam = overview_camera(model, np.vstack([pos, ref])) if camera == "overview" else _fixed_camera(model, camera)
    if draft:
        model.vis.quality.offsamples = 0  # our own copy of the model, read when the GL context is made
    renderer = _Offscreen(model, width, height, cam, max_extra=2 * (MAX_PATH_SEGMENTS + 2) + 4)
    renderer.reflections, renderer.shadows = bool(reflections), not draft
    try:
        with atomic_path(path) as tmp, mediapy.VideoWriter(tmp, shape=(height, width), fps=fps, crf=crf) as writer:
            for t, j in zip(times, idx):
                s = result.states[j]
                data.qpos[qadr : qadr + 3] = s[0:3]
                data.qpos[qadr + 3 : qadr + 7] = euler_to_quat(float(s[3]), float(s[4]), float(s[5]))
                data.qvel[:] = 0.0
                mujoco.mj_forward(model, data)
                renderer.update(data)
                for a, b in zip(ref_pts[:-1], ref_pts[1:]):
                    renderer.add_line(a, b, ref_rgba, 5.0)
                trail = flown_idx[flown_idx <= j]
                pts = np.vstack([pos[trail], pos[j]]) if len(trail) else pos[j : j + 1]
                for a, b in zip(pts[:-1], pts[1:]):
                    renderer.add_line(a, b, flown_rgba, 2.0)
                renderer.add_sphere(ref[j], 0.03, target_rgba)
                e = pos[j] - ref[j]
                left = "time\n|e_p|\ne_x e_y e_z"
                right = f"{t:6.2f} s\n{err[j]:.3f} m\n{e[0]:+.3f} {e[1]:+.3f} {e[2]:+.3f} m"
                overlays = [(int(mujoco.mjtGridPos.mjGRID_TOPLEFT), left, right), (int(mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT), title, "")]
                if failure_t is not None and t + 1.0 / fps >= failure_t:
                    overlays.append((int(mujoco.mjtGridPos.mjGRID_BOTTOMLEFT), "DIVERGED", f"t = {failure_t:.3f} s"))
                writer.add_image(renderer.render(overlays))
    finally:
        renderer.close()
    return path


def _check_int(name: str, value: object, low: int, high: int, *, even: bool = False) -> int:
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and low <= int(value) <= high
    if even:
        ok = ok and int(value) % 2 == 0
    bound = f"an {'even ' if even else ''}integer in [{low}, {high}]"
    require(ok, name, bound, value)
    return int(value)


__all__ = ["render_video", "frame_times", "flight_end", "gl_backend"]
