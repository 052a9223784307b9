"""A live flight in dm_control's interactive viewer: ``quadctl view --controller ndob-afntsm --scenario 2``.

The viewer runs the environment of :func:`quadctl.env.load` in real time with a controller's policy
(:func:`quadctl.env.policy`), the flight ``quadctl fly`` flies with the same arguments. The scene shows
the scenario's reference path (a light line) and the camera follows the vehicle,
from the distance at which the whole path fits the view. It opens paused:
space runs and pauses, backspace resets the episode (a new environment, the policy reset), the
right arrow steps once while paused, F1 lists the other keys; a mouse drag turns the camera, and a
double click on the vehicle then ctrl+drag pushes it. The episode stops at the scenario's end or on
divergence; backspace flies it again.

dm_control's viewer needs a window (a display) and renders with GLFW: with no ``DISPLAY`` or
``WAYLAND_DISPLAY``, or with dm_control already on another OpenGL backend, :func:`view` raises
:class:`quadctl.errors.ConfigError` (one line on the command line, exit 2) before opening anything.
"""

from __future__ import annotations

import logging
import math
import os
import sys
from typing import Any

import numpy as np

from quadctl.errors import ConfigError

NO_DISPLAY = ("no display: quadctl view opens a window, but neither DISPLAY nor WAYLAND_DISPLAY is set "
              "(run it under xvfb-run, or record the flight with quadctl fly --video)")  # fmt: skip


def check_display() -> None:
    """Raise :class:`ConfigError` unless a window can be opened here, and make dm_control render with GLFW."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(NO_DISPLAY)
    render = sys.modules.get("dm_control._render")
    if render is None:
        os.environ["MUJOCO_GL"] = "glfw"  # dm_control's viewer draws its window with GLFW: it needs GLFW offscreen too
    elif render.BACKEND != "glfw":
        raise ConfigError(f"dm_control renders with {render.BACKEND!r} in this process; its viewer needs glfw (unset MUJOCO_GL)")


OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION = 45.0, -40.0  # deg, quadctl.video's overview camera
VIEWER_ZOOM = 1.5  # dm_control's viewer opens at distance 1.5 * model.stat.extent (its _FULL_SCENE_ZOOM_FACTOR)


def frame_path(env: Any) -> Any:
    """Point the viewer's opening camera at the scenario (its ``zoom_to_scene`` frames ``model.stat``):
    at the centre of the reference path and the start, from the direction and distance at which
    ``quadctl.video``'s overview camera keeps them in view. Only the picture changes, never the physics."""
    task = env.task
    points = np.vstack([task.references[: task.steps, 0:3], np.array(task.pose[:3])])
    lo, hi = points.min(axis=0), points.max(axis=0)
    stat = env.physics.model.ptr.stat
    stat.center[:] = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo)) + 0.4
    view = env.physics.model.ptr.vis.global_
    view.azimuth, view.elevation = OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION
    stat.extent = radius / math.sin(math.radians(0.5 * float(view.fovy))) / VIEWER_ZOOM  # the viewer's distance: the video's
    return env


#: The reference path's colour in the viewer: light, against dm_control's dark blue floor (the video's grey
#: is drawn on a light one).
VIEWER_REFERENCE_RGBA = (0.85, 0.85, 0.85, 1.0)


def reference_path_drawer(current: list) -> Any:
    """A dm_control scene callback ``(model, data, scene)`` that adds the reference path of the
    environment ``current[0]`` (the one the viewer flies: a reset replaces it) to every rendered scene,
    as a line of at most ``quadctl.video.MAX_PATH_SEGMENTS`` segments, fewer if the scene has less room."""
    from quadctl.video import MAX_PATH_SEGMENTS, scene_line, thinned_path

    cache: dict[int, np.ndarray] = {}

    def draw(model: Any, data: Any, scene: Any) -> None:
        task = current[0].task
        room = min(MAX_PATH_SEGMENTS, scene.maxgeom - scene.ngeom - 1)
        if room < 1:
            return
        key = id(task) * 100_003 + room
        if key not in cache:
            cache.clear()
            cache[key] = thinned_path(np.asarray(task.references[: task.steps, 0:3], dtype=float), room)
        points = cache[key]
        for a, b in zip(points[:-1], points[1:]):
            scene_line(scene, a, b, VIEWER_REFERENCE_RGBA, 5.0)

    return draw


def follow_vehicle(camera: Any, physics: Any) -> None:
    """Latch dm_control's scene camera onto the vehicle's body: it turns around it and keeps its distance
    (the one :func:`frame_path` gives the opening view)."""
    from quadctl.params import VEHICLE_BODY

    camera.set_tracking_mode(physics.model.name2id(VEHICLE_BODY, "body"))


def _application(title: str, width: int, height: int, draw: Any) -> Any:
    """dm_control's viewer application, its scene drawing the reference path and its camera following the
    vehicle after every (re)load of the environment."""
    from dm_control.viewer import application

    class FollowingApplication(application.Application):
        def __init__(self) -> None:
            super().__init__(title=title, width=width, height=height)
            # dm_control's Viewer takes a scene callback, which Application does not pass on: set it before
            # the first environment is loaded (each load builds its camera from it)
            self._viewer._scene_callback = draw

        def _perform_deferred_reload(self, params: Any) -> None:
            super()._perform_deferred_reload(params)
            follow_vehicle(self._viewer.camera, self._environment.physics)

    return FollowingApplication()


def view(controller: Any = "ndob-afntsm", scenario: Any = "2", *, width: int = 1024, height: int = 768, **flight: Any) -> None:
    """Fly a flight live: ``view(spec)`` with a :class:`~quadctl.spec.FlightSpec`, or ``view(controller,
    scenario, **flight)`` with :func:`quadctl.fly`'s keywords. The spec's controller, with its gains,
    is the policy (:func:`quadctl.env.policy`); the rest is the environment of :func:`quadctl.env.load`.
    The scene draws the reference path and the camera follows the vehicle."""
    from quadctl.errors import require
    from quadctl.spec import FlightSpec

    spec = controller if isinstance(controller, FlightSpec) else FlightSpec(controller=controller, scenario=scenario, **flight)
    require(isinstance(width, int) and 64 <= width <= 8192, "width", "an integer in [64, 8192] pixels", width)
    require(isinstance(height, int) and 64 <= height <= 8192, "height", "an integer in [64, 8192] pixels", height)
    check_display()
    from quadctl.env.policies import policy
    from quadctl.env.task import environment

    flown = spec.replace(gains=None, set_gains=None)  # the policy flies the gains; the environment is the rest

    def build():  # the viewer draws MuJoCo's derived fields: keep them current (legacy_step)
        return frame_path(environment(flown, legacy_step=True))

    env = build()  # built once here, so a bad argument fails before any window opens
    pol = policy(spec.controller, env=env, gains=spec.gains, set_gains=spec.set_gains)
    first, current = [env], [env]

    def loader():  # the viewer calls it on start and on every reset (backspace)
        current[0] = first.pop() if first else build()
        return current[0]

    import glfw

    glfw_errors = _keep_glfw_errors(glfw)
    if not glfw.init():
        display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        raise ConfigError(f"cannot open a window on display {display!r} (GLFW failed to initialise{': ' + glfw_errors[-1] if glfw_errors else ''})")
    title = f"quadctl: {pol.name} on scenario {env.task.scenario.name} (space: run/pause, backspace: reset, F1: help)"
    try:
        _application(title, width, height, reference_path_drawer(current)).launch(environment_loader=loader, policy=pol)
    except RuntimeError as exc:  # dm_control: "Failed to create window", a GL context that would not start
        raise ConfigError(f"dm_control's viewer could not start: {exc}{' (GLFW: ' + glfw_errors[-1] + ')' if glfw_errors else ''}") from exc


def _keep_glfw_errors(glfw: Any) -> list[str]:
    """GLFW's error callback set to keep each error's text in the list returned (and in the "glfw" log
    at DEBUG level): pyGLFW's own prints each as a GLFWError warning on stderr, before the one line
    that says what failed and quotes the last of them."""
    errors: list[str] = []

    def keep(code: int, description: bytes) -> None:
        text = description.decode(errors="replace") if isinstance(description, bytes) else str(description)
        errors.append(text)
        logging.getLogger("glfw").debug("GLFW error %s: %s", code, text)

    glfw.set_error_callback(keep)
    return errors


__all__ = ["view", "check_display", "follow_vehicle", "reference_path_drawer", "NO_DISPLAY"]
