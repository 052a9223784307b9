"""quadctl.video: headless MuJoCo rendering of a stored flight, decoded back with mediapy.

Frame count: a video of ``duration`` s at ``fps`` has ceil(duration * fps) frames (frame k at
start + k/fps, every frame inside [start, start + duration)); the tests pick durations where the
product is whole (1 s at 30 fps = 30 frames) and one where it is not (the rest of a diverged flight).

mediapy 1.2.7 reads video with ``-vsync``, an option ffmpeg 8 removed (imageio-ffmpeg here ships
ffmpeg 9); the tests point mediapy at a two-line wrapper that passes ``-fps_mode`` instead. Writing
(``render_video``) does not use the option and runs on the real binary.
"""

from __future__ import annotations

import math
import os
import re
import stat
from pathlib import Path

import numpy as np
import pytest

mediapy = pytest.importorskip("mediapy")
imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

from quadctl.errors import ConfigError  # noqa: E402
from quadctl.runner import DivergenceLimits, fly  # noqa: E402
import quadctl.video as video  # noqa: E402
from quadctl.video import check_options, flight_end, frame_times, gl_backend, overview_camera, render_video  # noqa: E402

MIN_STD = 10.0  # grey levels: a blank (single-colour) frame has std ~0; ours show floor, sky, paths, text
MIN_CHANGE = 1.0  # mean |first - last| in grey levels: the chase camera moves with the vehicle


@pytest.fixture(scope="module")
def flight():
    return fly("ndob-afntsm", "1")


@pytest.fixture(scope="module")
def reader(tmp_path_factory):
    """mediapy.read_video on the bundled ffmpeg, with -vsync rewritten to -fps_mode (see module doc)."""
    real = imageio_ffmpeg.get_ffmpeg_exe()
    shim = tmp_path_factory.mktemp("ffmpeg") / "ffmpeg"
    shim.write_text(f'#!/bin/sh\nfor a in "$@"; do shift; [ "$a" = "-vsync" ] && a="-fps_mode"; set -- "$@" "$a"; done\nexec "{real}" "$@"\n')
    shim.chmod(shim.stat().st_mode | stat.S_IXUSR)

    def read(path: Path) -> np.ndarray:
        mediapy.set_ffmpeg(str(shim))
        try:
            return mediapy.read_video(path)
        finally:
            mediapy.set_ffmpeg(real)

    return read


@pytest.fixture(scope="module", autouse=True)
def renderable():
    try:
        gl_backend()
    except ConfigError as exc:
        pytest.skip(f"no OpenGL backend: {exc}")


def check_video(frames: np.ndarray, n: int, width: int, height: int) -> None:
    assert frames.shape == (n, height, width, 3)
    for k in (0, n // 2, n - 1):
        assert frames[k].std() > MIN_STD, k
    change = np.abs(frames[0].astype(float) - frames[-1].astype(float)).mean()
    assert change > MIN_CHANGE, change


def test_chase_video_decodes_with_expected_frames(flight, reader, tmp_path):
    path = render_video(flight, tmp_path / "chase.mp4", fps=30, start=10.0, duration=1.0)
    assert path.is_file() and path.stat().st_size > 1000
    frames = reader(path)
    check_video(frames, 30, 640, 480)
    assert frames.metadata.fps == pytest.approx(30)


def test_overview_video_other_size(flight, reader, tmp_path):
    path = render_video(flight, tmp_path / "overview.mp4", camera="overview", fps=12, width=320, height=240, start=20.0, duration=1.5)
    check_video(reader(path), 18, 320, 240)


def test_diverged_flight_renders_to_its_last_sample(reader, tmp_path):
    r = fly("ndob-afntsm", "1", limits=DivergenceLimits(max_tilt=0.2))
    assert r.status == "diverged"
    end = flight_end(r)
    assert end == pytest.approx(r.time[-1] + r.dt)
    start = max(0.0, round(end - 1.45, 3))  # the last ~1.45 s: a frame count that is not whole
    path = render_video(r, tmp_path / "diverged.mp4", fps=10, width=160, height=120, start=start)
    n = math.ceil((end - start) * 10 - 1e-9)
    assert len(frame_times(r, fps=10, start=start)) == n
    check_video(reader(path), n, 160, 120)


def test_frame_times():
    r = fly("ndob-afntsm", "1")
    t = frame_times(r, fps=30)
    assert len(t) == 40 * 30 and t[0] == 0.0 and t[-1] < 40.0  # the scenario's 40 s, not the 40.005 s of samples
    assert len(frame_times(r, fps=30, start=39.0)) == 30
    assert len(frame_times(r, fps=7, duration=1.0)) == 7


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fps": 0}, r"fps must be an integer in \[1, 240\], got 0"),
        ({"fps": 29.97}, r"fps must be an integer .* got 29.97"),
        ({"width": 1282}, r"width must be an even integer in \[2, 1280\], got 1282"),
        ({"width": 641}, r"width must be an even integer .* got 641"),
        ({"height": 722}, r"height must be an even integer in \[2, 720\], got 722"),
        ({"height": -2}, r"height must be .* got -2"),
        ({"camera": "top"}, r"camera must be one of .*chase.* got 'top'"),
        ({"start": 40.0}, r"start must be in \[0, 40\) s .* got 40.0"),
        ({"duration": 0.0}, r"duration must be in \(0, 40\] s .* got 0.0"),
        ({"start": 39.0, "duration": 2.0}, r"duration must be in \(0, 1\] s .* got 2.0"),
    ],
)
def test_options_are_validated(flight, tmp_path, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        render_video(flight, tmp_path / "x.mp4", **kwargs)
    assert not (tmp_path / "x.mp4").exists()


def test_bad_path_and_result(flight, tmp_path):
    with pytest.raises(ConfigError, match=r"path must end in one of \.mp4"):
        render_video(flight, tmp_path / "x.gif", duration=0.1)
    with pytest.raises(ConfigError, match="FlightResult"):
        render_video("flight.npz", tmp_path / "x.mp4")


def test_renders_from_stored_states_without_flying(flight, reader, tmp_path, monkeypatch):
    import quadctl.runner

    def no_flying(*args, **kwargs):
        raise AssertionError("render_video must not fly")

    monkeypatch.setattr(quadctl.runner, "fly", no_flying)
    # A result whose vehicle is pinned at the origin, level: the chase camera sees the same scene in every frame
    # except the overlay (time, error) and the trail, so first and last frames differ far less than when flying.
    import dataclasses

    still = dataclasses.replace(flight, states=np.zeros_like(flight.states))
    frames = reader(render_video(still, tmp_path / "still.mp4", fps=10, width=320, height=240, start=10.0, duration=1.0))
    moving = reader(render_video(flight, tmp_path / "moving.mp4", fps=10, width=320, height=240, start=10.0, duration=1.0))
    d_still = np.abs(frames[0].astype(float) - frames[-1].astype(float)).mean()
    d_moving = np.abs(moving[0].astype(float) - moving[-1].astype(float)).mean()
    assert d_still < d_moving


def test_result_method_renders_overview(flight, reader, tmp_path):
    path = render_video(flight, tmp_path / "method.mp4", camera="overview", fps=5, width=160, height=120, duration=2.0)
    check_video(reader(path), 10, 160, 120)


def _angles_from_axis(cam, points: np.ndarray) -> np.ndarray:
    """Degrees between a free camera's viewing axis and the rays to ``points`` (from its azimuth,
    elevation, distance and lookat, as MuJoCo places it)."""
    az, el = np.radians(cam.azimuth), np.radians(cam.elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    eye = np.asarray(cam.lookat) - cam.distance * forward
    rays = np.atleast_2d(points) - eye
    return np.degrees(np.arccos(np.clip(rays @ forward / np.linalg.norm(rays, axis=1), -1, 1)))


@pytest.mark.parametrize("scenario", ["1", "2"])
def test_cameras_keep_what_they_show_in_view(scenario):
    """Overview: the whole flight, all the time. Chase: the vehicle and the current reference point at
    every frame, including the climb from the origin (up to 2.7 m apart), and as close as the MJCF
    chase camera when they are together."""
    r = fly("ndob-afntsm", scenario)
    model = check_options(camera="overview")
    half_fovy = 0.5 * float(model.vis.global_.fovy)  # the narrower half-angle of a 4:3 frame
    points = np.vstack([r.position, r.reference_position])
    angle = _angles_from_axis(overview_camera(model, points), points)
    assert angle.max() < half_fovy, (angle.max(), half_fovy)
    assert angle.max() > 0.5 * half_fovy  # and not a speck in the middle of the frame

    chase = video.ChaseCamera(model)
    cid = model.camera("chase").id
    mjcf = np.linalg.norm(model.cam_pos[cid]) * np.tan(np.radians(model.cam_fovy[cid] / 2)) / np.tan(np.radians(half_fovy))
    assert chase.near == pytest.approx(mjcf)  # the same framing as the MJCF camera, on the free camera's fov
    worst, distances = 0.0, []
    for j in range(0, len(r), 33):  # every 0.3 s
        cam = chase.aim(r.position[j], r.reference_position[j])
        worst = max(worst, _angles_from_axis(cam, np.vstack([r.position[j], r.reference_position[j]])).max())
        distances.append(cam.distance)
    assert worst < half_fovy - 3.0, worst  # both inside the frame, with a margin for the vehicle's size
    assert max(distances) > 1.5 * chase.near  # it backed off during the climb ...
    assert np.median(distances) == pytest.approx(chase.near)  # ... and is back close while tracking


def _green(img: np.ndarray) -> int:
    img = img.astype(int)
    return int(((img[..., 1] > 150) & (img[..., 0] < 120) & (img[..., 2] < 120)).sum())


@pytest.mark.parametrize("camera", ["chase", "overview"])
def test_reference_marker_is_visible_and_the_legend_names_the_colours(flight, camera):
    frame = video.render_frame(flight, 10.0, camera=camera, width=640, height=480)
    assert frame.shape == (480, 640, 3) and frame.std() > MIN_STD
    # the reference ball, about 2 % of the frame height in radius whatever the camera's distance
    # (the old 3 cm ball showed 2 to 34 green pixels on these frames): away from the text panels
    assert _green(frame[60:420]) > 80
    # the legend, top right, writes each name in its colour: blue text for the flown path
    corner = frame[:60, 440:].astype(int)
    blue_text = (corner[..., 2] > 180) & (corner[..., 0] < 140)
    assert blue_text.sum() > 20


@pytest.mark.parametrize(("width", "height"), [(320, 240), (640, 480), (1280, 720)])
def test_text_panels_fit_the_frame_without_covering_each_other(flight, width, height):
    model = check_options(camera="overview", width=width, height=height)
    screen = video._Offscreen(model, width, height, overview_camera(model, flight.position), max_extra=0)
    try:
        panels = video.frame_panels("ndob-afntsm  scenario 1", 12.34, np.array([-0.9, -0.959, -2.341]), diverged_at=5.0)
        boxes = screen.layout(panels)
        widest = max(screen._text_width("e_x e_y e_z") + screen._text_width("-0.900 -0.959 -2.341 m"), 1)
    finally:
        screen.close()
    for left, bottom, w, h in boxes:
        assert 0 <= left and left + w <= width and 0 <= bottom and bottom + h <= height
    assert boxes[0][2] > widest  # the status box is wider than its widest line
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not video._overlap(a, b), (a, b)


def test_render_video_shows_frame_progress_on_a_terminal(flight, tmp_path, monkeypatch):
    import io
    import sys

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    render_video(flight, tmp_path / "bar.mp4", fps=4, width=64, height=48, duration=1.0, draft=True, progress=True)
    assert re.search(r"video bar\.mp4: +0%\| +\| 0/4 ", terminal.getvalue())
    render_video(flight, tmp_path / "quiet.mp4", fps=4, width=64, height=48, duration=1.0, draft=True)
    assert "quiet.mp4" not in terminal.getvalue()  # progress is off unless asked for


@pytest.mark.parametrize(
    ("env", "probe_ok", "expected"),
    [
        ({}, {"egl"}, "egl"),  # headless: EGL first
        ({}, {"osmesa"}, "osmesa"),  # headless without EGL: OSMesa
        ({"MUJOCO_GL": "osmesa"}, set(), "osmesa"),  # asked for: used as is, not probed
        ({"DISPLAY": ":0"}, {"glfw", "egl", "osmesa"}, "glfw"),  # with a display: GLFW first
    ],
)
def test_backend_choice(monkeypatch, env, probe_ok, expected):
    for name in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.setenv(name, "x")  # so monkeypatch restores the real value (or its absence) afterwards
        monkeypatch.delenv(name)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setattr(video, "_backend", None)
    monkeypatch.setattr(video, "_probe", lambda name: None if name in probe_ok else "no such library")
    assert video.gl_backend() == expected
    assert os.environ["MUJOCO_GL"] == (env.get("MUJOCO_GL") or expected)


def test_no_backend_is_one_clear_error(monkeypatch):
    for name in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.setenv(name, "x")
        monkeypatch.delenv(name)
    monkeypatch.setattr(video, "_backend", None)
    monkeypatch.setattr(video, "_probe", lambda name: "missing")
    with pytest.raises(ConfigError, match="egl: missing; osmesa: missing"):
        video.gl_backend()


def test_cli_fly_writes_rrd_and_mp4(reader, tmp_path, capsys):
    from quadctl.cli import main

    rrd, mp4 = tmp_path / "f.rrd", tmp_path / "f.mp4"
    argv = ["fly", "--scenario", "1", "--duration", "10", "--rerun", str(rrd), "--video", str(mp4), "--camera", "overview", "--fps", "2", "--size", "160x120"]
    assert main(argv) == 0
    assert rrd.stat().st_size > 100_000
    check_video(reader(mp4), 20, 160, 120)  # the whole flight (cut at 10 s) at 2 fps


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--size", "641x480"], "width must be an even integer in [2, 1280], got 641"),
        (["--camera", "top"], "camera must be one of"),
        (["--fps", "0"], "fps must be an integer in [1, 240], got 0"),
    ],
)
def test_cli_video_options_checked_before_flying(tmp_path, capsys, monkeypatch, extra, message):
    import quadctl.runner
    from quadctl.cli import main

    monkeypatch.setattr(quadctl.runner, "fly", lambda *a, **k: pytest.fail("flew before checking the video options"))
    assert main(["fly", "--video", str(tmp_path / "x.mp4"), *extra]) == 2
    assert message in capsys.readouterr().err


def test_quick_reproduction_writes_recordings_and_videos(reader, tmp_path):
    """Per scenario (scenario 2 here): NDOB-AFNTSM's .rrd and .mp4, and one .rrd with every registered method
    (tiny draft videos; flights cut at 6 s, which keeps the every-method recording small enough for
    `rerun rrd verify` to read in seconds). A reproduction without media: tests/test_reproduce.py."""
    import shutil
    import subprocess
    import sys

    from rerun.chunk import RrdReader

    from quadctl.controllers import controller_names
    from quadctl.reproduce import write_reproduction

    tiny = {"fps": 1, "width": 64, "height": 48, "draft": True}
    seconds = 6
    # the recordings and videos are of member 0 of each cell: two members exercise the ensembles' path
    write_reproduction(
        tmp_path, figures=False, scenarios=("2",), timings=("zoh",), starts=("origin",), processes=2, video_options=tiny, members=2, duration=seconds
    )
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["ensemble.csv"] + [f"scenario2_{kind}" for kind in ("all_methods.rrd", "ndob-afntsm.mp4", "ndob-afntsm.rrd")] + ["tables.md"]
    check_video(reader(tmp_path / "scenario2_ndob-afntsm.mp4"), seconds, 64, 48)  # 1 frame per second
    everyone = tmp_path / "scenario2_all_methods.rrd"
    rerun_cli = Path(sys.executable).with_name("rerun")
    rerun_cli = str(rerun_cli) if rerun_cli.exists() else shutil.which("rerun") or pytest.skip("no rerun CLI")
    proc = subprocess.run([rerun_cli, "rrd", "verify", str(everyone)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    labels = {c.entity_path.split("/")[2] for c in RrdReader(everyone).stream() if c.entity_path.startswith("/flights/")}
    assert labels == set(controller_names()) and len(labels) >= 5


def test_backend_choice_is_recorded():
    backend = gl_backend()
    assert backend in ("egl", "osmesa", "glfw")
    assert os.environ.get("MUJOCO_GL")


def test_a_crazyflie_flight_is_rendered_with_the_crazyflies_model():
    """The video of a flight draws the flown vehicle (its geoms and its cameras, scaled to its size),
    with rotors for a rotors plant: the hub is models/crazyflie.xml's 15 mm box, not the paper frame's."""
    r = fly("pid", "crazyflie-1", vehicle="crazyflie", duration=3.0)
    assert r.vehicle == "crazyflie"
    for plant in ("mujoco", "rotors"):
        model = check_options(camera="chase", plant=plant, vehicle=r.vehicle)
        assert model.body("quadrotor").mass[0] == pytest.approx(0.027, rel=1e-12)
        assert model.geom("hub").size[0] == pytest.approx(0.015, rel=1e-12)
        assert (model.actuator(0).name == "T1") == (plant == "rotors")  # the rotors model for a rotors plant
    paper_chase = check_options(camera="chase").cam_pos[0]
    cf_chase = check_options(camera="chase", vehicle="crazyflie")
    assert np.linalg.norm(cf_chase.cam_pos[cf_chase.camera("chase").id]) < 0.3 * np.linalg.norm(paper_chase)  # its own, closer chase camera
