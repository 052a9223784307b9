"""Render a stored flight to a video with MuJoCo's offscreen renderer (headless), written by mediapy.

``render_video(result, "flight.mp4")`` never re-flies: for each video frame at t_k = start + k/fps it
takes the stored sample holding at t_k (sample j holds over [time[j], time[j] + dt)), sets the free
joint's qpos from it (position + quaternion of the ZYX Euler angles), runs ``mj_forward`` and renders.
The scene also shows the reference path (wide grey line), the path flown so far (thin blue line), the
current reference point (a green ball, about 2 % of the frame height whatever the camera's distance,
joined to the vehicle by a thin green line: the position error), a legend of those colours (top
right, or under the time on a frame too narrow for both), the time and tracking error (top left) and
the flight's name (bottom right), each on a dark panel measured from MuJoCo's font so it covers its
text at every size (``mjr_overlay``'s own box did not, and ran off frames narrower than 640 px). Cameras: "chase" follows the
vehicle from the direction of the MJCF camera of that name, backing off when the reference point is
far (the climb from the origin) so that both stay in view; "overview" is a free camera aimed at the
middle of the reference and flown paths, far enough back to keep both in view; any other camera of
the model renders as the MJCF defines it.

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
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from quadctl.atomic import atomic_path
from quadctl.errors import ConfigError, require
from quadctl.params import VEHICLE_BODY
from quadctl.result import FlightResult

_BACKENDS = ("egl", "osmesa", "glfw")
_backend: str | None = None

MAX_FPS = 240
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov")
MAX_PATH_SEGMENTS = 250  # reference / flown path drawn with at most this many line segments each
# Lines and balls are lit like the floor: these colours come out as mid grey, blue and green on the
# frame (a lighter grey, 0.75, rendered pure white).
REFERENCE_RGBA = (0.3, 0.3, 0.3, 1.0)
FLOWN_RGBA = (0.05, 0.3, 1.0, 1.0)
TARGET_RGBA = (0.1, 0.85, 0.1, 1.0)
TARGET_FRACTION = 0.02  # the reference ball's radius, as a fraction of the frame height
# The legend's text in the colours those lines and the ball show on the frame (text is not lit).
LEGEND_TEXT = (("reference path", (0.75, 0.75, 0.75)), ("flown path", (0.35, 0.6, 1.0)), ("reference point, error", (0.3, 0.95, 0.3)))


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


def scene_line(scene: mujoco.MjvScene, a: np.ndarray, b: np.ndarray, rgba: np.ndarray, width: float) -> None:
    """Append a line from ``a`` to ``b`` (``width`` pixels) to ``scene``'s geoms; nothing once it is full."""
    if scene.ngeom >= scene.maxgeom:
        return
    geom = mujoco.MjvScene.geoms.fget(scene)[scene.ngeom]  # the whole buffer: dm_control's subclass lists the used part
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, dtype=np.float32))
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
    scene.ngeom += 1


def thinned_path(points: np.ndarray, max_segments: int) -> np.ndarray:
    """Every k-th point of ``points`` (n x 3) for at most about ``max_segments`` segments, and the last."""
    step = max(1, math.ceil(len(points) / max(1, max_segments)))
    kept = points[::step]
    if len(kept) and not np.array_equal(kept[-1], points[-1]):
        kept = np.vstack([kept, points[-1]])
    return kept


class _Offscreen:
    """MjvScene + MjrContext on our own GL context: mujoco.Renderer without its frozen backend choice."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, cam: mujoco.MjvCamera, max_extra: int) -> None:
        self.model, self.width, self.height = model, width, height
        self._gl = _gl_context(width, height)
        self.con = None
        try:
            self._gl.make_current()
            self.con = mujoco.MjrContext(model, _font_scale(height))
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
        scene_line(self.scene, a, b, rgba, width)

    def add_sphere(self, p: np.ndarray, radius: float, rgba: np.ndarray) -> None:
        if self.scene.ngeom >= self.scene.maxgeom:
            return
        geom = self.scene.geoms[self.scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0.0, 0.0]), p, np.eye(3).ravel(), rgba)
        self.scene.ngeom += 1

    def eye_distance(self, point: np.ndarray) -> tuple[float, float]:
        """(distance from the camera of the last :meth:`update` to ``point``, tan of its half vertical fov)."""
        gl = self.scene.camera[0]
        return float(np.linalg.norm(np.asarray(gl.pos) - point)), float(gl.frustum_top / gl.frustum_near)

    def render(self, panels: list[Panel]) -> np.ndarray:
        mujoco.mjr_render(self.rect, self.scene, self.con)
        for panel, box in zip(panels, self.layout(panels)):
            self._draw(panel, box)
        mujoco.mjr_readPixels(self._rgb, None, self.rect, self.con)
        return np.flipud(self._rgb).copy()

    def layout(self, panels: list[Panel]) -> list[tuple[int, int, int, int]]:
        """Each panel's box (left, bottom, width, height) in pixels, in order: in its corner, stacked
        beside the earlier ones there, or in its fallback corner if it would cover an earlier one."""
        placed: list[tuple[tuple[str, str], tuple[int, int, int, int]]] = []
        for panel in panels:
            corner = panel.corner
            box = self._place(panel, corner, [b for c, b in placed if c == corner])
            if panel.fallback is not None and any(_overlap(box, other) for _, other in placed):
                corner = panel.fallback
                box = self._place(panel, corner, [b for c, b in placed if c == corner])
            placed.append((corner, box))
        return [box for _, box in placed]

    def _text_width(self, text: str) -> int:
        widths = self.con.charWidth
        return sum(int(widths[ord(c)]) if ord(c) < len(widths) else int(widths[ord("?")]) for c in text)

    def _layout(self, panel: Panel) -> tuple[int, int, list[int]]:
        """(width, height, column widths) of a panel, measured from the font's own character widths."""
        line_h, pad = int(self.con.charHeight), self._pad()
        cols = max(len(row.cells) for row in panel.rows)
        col_w = [max((self._text_width(r.cells[i]) for r in panel.rows if i < len(r.cells)), default=0) for i in range(cols)]
        return sum(col_w) + 2 * pad * (cols - 1) + 2 * pad, line_h * len(panel.rows) + 2 * pad, col_w

    def _pad(self) -> int:
        return max(2, int(self.con.charHeight) // 4)

    def _place(self, panel: Panel, corner: tuple[str, str], same: list[tuple[int, int, int, int]]) -> tuple[int, int, int, int]:
        """(left, bottom, width, height) in ``corner``, below (top) or above (bottom) the boxes ``same``
        already there."""
        w, h, _ = self._layout(panel)
        left = 0 if corner[1] == "left" else self.width - w
        if corner[0] == "top":
            bottom = min([self.height] + [b[1] for b in same]) - h
        else:
            bottom = max([0] + [b[1] + b[3] for b in same])
        return left, bottom, w, h

    def _draw(self, panel: Panel, box: tuple[int, int, int, int]) -> None:
        """A dark box sized from the font's character widths, then the text on it (mjr_overlay's box
        leaves text outside it, or runs off the frame, at some sizes)."""
        left, bottom, w, h = box
        line_h, pad = int(self.con.charHeight), self._pad()
        _, _, col_w = self._layout(panel)
        mujoco.mjr_rectangle(mujoco.MjrRect(left, bottom, w, h), 0.0, 0.0, 0.0, 0.6)  # also makes it the viewport
        for k, row in enumerate(panel.rows):
            y = h - pad - line_h * (k + 1) + line_h // 4  # the text's baseline, a quarter line up
            x = pad
            for i, text in enumerate(row.cells):  # mjr_text's coordinates are relative to the viewport: the box
                mujoco.mjr_text(mujoco.mjtFont.mjFONT_NORMAL, text, self.con, x / w, y / h, *row.rgb)
                x += col_w[i] + 2 * pad

    def close(self) -> None:
        if self.con is not None:
            self.con.free()
            self.con = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None


def _overlap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def _font_scale(height: int) -> int:
    """MuJoCo's font size for a frame (its offscreen fonts come at 100 % and up: smaller asks get 100 %)."""
    return int(mujoco.mjtFontScale.mjFONTSCALE_100 if height < 640 else mujoco.mjtFontScale.mjFONTSCALE_150)


@dataclass(frozen=True)
class PanelRow:
    cells: tuple[str, ...]  # columns, left-aligned, measured so they line up
    rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Panel:
    """Text on a dark box in a corner of the frame; panels in the same corner stack."""

    corner: tuple[str, str]  # ("top" | "bottom", "left" | "right")
    rows: tuple[PanelRow, ...]
    fallback: tuple[str, str] | None = None  # the corner to use when ``corner`` would cover another panel


# --- cameras ----------------------------------------------------------------------------------------------
OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION = 45.0, -40.0  # deg: from the -x/-y side, looking down, like the MJCF camera
VEHICLE_MARGIN = 0.4  # m beyond the framed points: the vehicle's size


def _free_camera(lookat: np.ndarray, distance: float, azimuth: float, elevation: float) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    return cam


def _framing_distance(model: mujoco.MjModel, radius: float) -> float:
    """How far a free camera (the model's global fovy) stands to keep a ball of ``radius`` in view."""
    return radius / math.sin(math.radians(0.5 * float(model.vis.global_.fovy)))


def overview_camera(model: mujoco.MjModel, points: np.ndarray) -> mujoco.MjvCamera:
    """A free camera that keeps every point (reference and flown path) in view for the whole video."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    radius = 0.5 * float(np.linalg.norm(hi - lo)) + VEHICLE_MARGIN
    return _free_camera(0.5 * (lo + hi), _framing_distance(model, radius), OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION)


class ChaseCamera:
    """Follows the vehicle from the direction of the model's "chase" camera, as close as that camera
    (the same framing on the free camera's field of view), backing off and aiming between the vehicle
    and the current reference point when they are far apart, so both stay in view."""

    def __init__(self, model: mujoco.MjModel, name: str = "chase") -> None:
        cid = model.camera(name).id
        offset = np.asarray(model.cam_pos[cid], dtype=float)  # from the tracked vehicle, world-aligned (trackcom)
        self.azimuth = math.degrees(math.atan2(-offset[1], -offset[0]))
        self.elevation = -math.degrees(math.atan2(offset[2], math.hypot(offset[0], offset[1])))
        own, free = math.radians(0.5 * float(model.cam_fovy[cid])), math.radians(0.5 * float(model.vis.global_.fovy))
        self.near = float(np.linalg.norm(offset)) * math.tan(own) / math.tan(free)
        self.model = model
        self.cam = _free_camera(np.zeros(3), self.near, self.azimuth, self.elevation)

    def aim(self, vehicle: np.ndarray, target: np.ndarray) -> mujoco.MjvCamera:
        radius = 0.5 * float(np.linalg.norm(target - vehicle)) + 2 * VEHICLE_MARGIN  # the vehicle whole, not at the edge
        self.cam.lookat[:] = 0.5 * (vehicle + target)
        self.cam.distance = max(self.near, _framing_distance(self.model, radius))
        return self.cam


class _StillCamera:
    """A camera that does not move with the flight (the overview, a model's fixed camera)."""

    def __init__(self, cam: mujoco.MjvCamera) -> None:
        self.cam = cam

    def aim(self, vehicle: np.ndarray, target: np.ndarray) -> mujoco.MjvCamera:
        return self.cam


def _fixed_camera(model: mujoco.MjModel, name: str) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = model.camera(name).id
    return cam


#: Cameras rendered by quadctl's own rule, by model camera name: factory(model, every point of the
#: reference and flown paths) -> an object whose ``aim(vehicle, target)`` returns the frame's camera.
#: A model camera not listed renders as its MJCF says.
CAMERAS = {
    "chase": lambda model, points: ChaseCamera(model),
    "overview": lambda model, points: _StillCamera(overview_camera(model, points)),
}


def camera_for(model: mujoco.MjModel, name: str, points: np.ndarray):
    factory = CAMERAS.get(name)
    return factory(model, points) if factory is not None else _StillCamera(_fixed_camera(model, name))


def check_options(*, camera: str = "chase", fps: int = 30, width: int = 640, height: int = 480, plant: str = "mujoco",
                  vehicle: str = "paper") -> mujoco.MjModel:  # fmt: skip
    """Validate the video options before anything is flown or rendered; return the model to render: the
    flown vehicle's (its own geoms and cameras), with rotors for a rotors plant."""
    from quadctl.model import build_model, drawn_variant

    model, _ = build_model(drawn_variant(plant), vehicle=vehicle)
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
    require(
        isinstance(duration, (int, float)) and math.isfinite(duration) and 0.0 < duration <= room + 1e-9,
        "duration",
        f"in (0, {room:g}] s (start to the end of the stored flight)",
        duration,
    )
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
    progress: bool = False,
) -> Path:
    """Render ``result`` from ``camera`` to ``path``: "chase" (follows the vehicle and keeps the
    reference point in view), "overview" (a free camera framing the whole reference and flown path),
    or any other model camera.

    ``fps``, ``width`` and ``height`` are positive integers, width and height even (H.264) and within
    the model's offscreen buffer (models/quadrotor.xml: 1280 x 720). ``start`` and ``duration`` (s) pick
    a part of the flight (default: all of it). ``crf`` is the H.264 quality (ffmpeg's default when
    None); ``reflections`` turns on the floor's reflection, which doubles the rendering time; ``draft``
    turns off shadows and anti-aliasing (about 3x faster on a software OpenGL such as llvmpipe);
    ``progress`` shows a bar of the frames on stderr (on a terminal only).
    Invalid options raise :class:`ConfigError` naming the parameter, the bound and the value.
    Returns the path.
    """
    import imageio_ffmpeg
    import mediapy

    from quadctl.progress import progress_bar

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:  # before any frame is rendered
        raise ConfigError(f"path must end in one of {', '.join(VIDEO_SUFFIXES)} (H.264), got {str(path)!r}")
    frames = render_frames(result, camera=camera, fps=fps, width=width, height=height, start=start, duration=duration, reflections=reflections, draft=draft)
    n = len(frame_times(result, fps=fps, start=start, duration=duration))
    path.parent.mkdir(parents=True, exist_ok=True)
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    with (
        progress_bar(n, f"video {path.name}", unit="frame", show=progress) as bar,
        atomic_path(path) as tmp,
        mediapy.VideoWriter(tmp, shape=(height, width), fps=fps, crf=crf) as writer,
    ):
        for image in frames:
            writer.add_image(image)
            bar.update(1)
    return path


def render_frame(result: FlightResult, time: float, **options) -> np.ndarray:
    """The video's frame at ``time`` s, an RGB array (height, width, 3), with the options of
    :func:`render_video` (camera, width, height, reflections, draft): a still to look at or save."""
    _check_result(result)
    end = flight_end(result)
    frames = render_frames(result, fps=MAX_FPS, start=time, duration=min(1.0 / MAX_FPS, end - time) if time < end else None, **options)
    try:
        return next(frames)
    finally:
        frames.close()  # frees the GL context now, not when the generator is collected


def render_frames(
    result: FlightResult,
    *,
    camera: str = "chase",
    fps: int = 30,
    width: int = 640,
    height: int = 480,
    start: float = 0.0,
    duration: float | None = None,
    reflections: bool = False,
    draft: bool = False,
) -> Iterator[np.ndarray]:
    """The frames of :func:`render_video`, one RGB array (height, width, 3) at each of
    :func:`frame_times`. Every option is checked before the first frame (a generator's body would
    run only when iterated)."""
    _check_result(result)
    model = check_options(camera=camera, fps=fps, width=width, height=height, plant=result.plant, vehicle=result.vehicle)
    times = frame_times(result, fps=fps, start=start, duration=duration)
    return _frames(result, model, times, camera=camera, fps=fps, width=width, height=height, reflections=reflections, draft=draft)


def _frames(result: FlightResult, model: mujoco.MjModel, times: np.ndarray, *, camera: str, fps: int, width: int, height: int,
            reflections: bool, draft: bool) -> Iterator[np.ndarray]:  # fmt: skip
    # Stored sample holding at each frame time.
    idx = np.clip(np.searchsorted(result.time, times, side="right") - 1, 0, len(result) - 1)
    pos = result.states[:, 0:3]
    ref = result.references[:, 0:3]
    step = max(1, math.ceil(len(result) / MAX_PATH_SEGMENTS))
    ref_pts = thinned_path(ref, MAX_PATH_SEGMENTS)
    flown_idx = np.arange(0, len(result), step)

    data = mujoco.MjData(model)
    joint = model.body(VEHICLE_BODY).jntadr[0]
    qadr = int(model.jnt_qposadr[joint])
    quat = np.zeros(4)
    ref_rgba = np.array(REFERENCE_RGBA, dtype=np.float32)
    flown_rgba = np.array(FLOWN_RGBA, dtype=np.float32)
    target_rgba = np.array(TARGET_RGBA, dtype=np.float32)
    title = f"{result.controller}  scenario {result.scenario}"
    failure_t = result.failure.get("time") if result.failure else None

    view = camera_for(model, camera, np.vstack([pos, ref]))
    if draft:
        model.vis.quality.offsamples = 0  # our own copy of the model, read when the GL context is made
    renderer = _Offscreen(model, width, height, view.cam, max_extra=2 * (MAX_PATH_SEGMENTS + 2) + 6)
    renderer.reflections, renderer.shadows = bool(reflections), not draft
    try:
        for t, j in zip(times, idx):
            s = result.states[j]
            data.qpos[qadr : qadr + 3] = s[0:3]
            mujoco.mju_euler2Quat(quat, s[3:6], "XYZ")  # intrinsic X-Y-Z: R = Rz(psi) Ry(theta) Rx(phi), the state's Euler angles
            data.qpos[qadr + 3 : qadr + 7] = quat
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            renderer.cam = view.aim(pos[j], ref[j])
            renderer.update(data)
            for a, b in zip(ref_pts[:-1], ref_pts[1:]):
                renderer.add_line(a, b, ref_rgba, 5.0)
            trail = flown_idx[flown_idx <= j]
            pts = np.vstack([pos[trail], pos[j]]) if len(trail) else pos[j : j + 1]
            for a, b in zip(pts[:-1], pts[1:]):
                renderer.add_line(a, b, flown_rgba, 2.0)
            distance, tan_half = renderer.eye_distance(ref[j])
            renderer.add_sphere(ref[j], TARGET_FRACTION * 2.0 * distance * tan_half, target_rgba)
            renderer.add_line(pos[j], ref[j], target_rgba, 1.5)
            diverged = failure_t if failure_t is not None and t + 1.0 / fps >= failure_t else None
            yield renderer.render(frame_panels(title, float(t), pos[j] - ref[j], diverged))
    finally:
        renderer.close()


def frame_panels(title: str, t: float, error: np.ndarray, diverged_at: float | None = None) -> list[Panel]:
    """The text of a frame: time and position error (top left), the title (bottom right), DIVERGED
    from the failure on (bottom left), and the legend (top right); on a frame too narrow for two
    panels side by side the last two stack under the time instead."""
    e = error
    panels = [
        Panel(("top", "left"), (PanelRow(("time", f"{t:6.2f} s")), PanelRow(("|e_p|", f"{float(np.linalg.norm(e)):.3f} m")),
                                PanelRow(("e_x e_y e_z", f"{e[0]:+.3f} {e[1]:+.3f} {e[2]:+.3f} m")))),
        Panel(("bottom", "right"), (PanelRow((title,)),)),
    ]  # fmt: skip
    if diverged_at is not None:
        panels.append(Panel(("bottom", "left"), (PanelRow(("DIVERGED", f"t = {diverged_at:.3f} s"), (1.0, 0.3, 0.3)),), fallback=("top", "left")))
    panels.append(Panel(("top", "right"), tuple(PanelRow((text,), rgb) for text, rgb in LEGEND_TEXT), fallback=("top", "left")))
    return panels


def _check_result(result: object) -> None:
    if not isinstance(result, FlightResult):  # a path or an array would fail deep inside MuJoCo
        raise ConfigError(f"result must be a FlightResult, got {type(result).__name__}")


def _check_int(name: str, value: object, low: int, high: int, *, even: bool = False) -> int:
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and low <= int(value) <= high
    if even:
        ok = ok and int(value) % 2 == 0
    bound = f"an {'even ' if even else ''}integer in [{low}, {high}]"
    require(ok, name, bound, value)
    return int(value)


__all__ = ["render_video", "render_frame", "render_frames", "frame_times", "flight_end", "gl_backend", "CAMERAS"]
