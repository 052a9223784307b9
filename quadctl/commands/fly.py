"""``quadctl fly``: one flight, its metrics printed, its files written."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadctl.atomic import check_output, list_written, write_outputs, write_text
from quadctl.commands.options import add_flight_options, parse_size, spec_from_args
from quadctl.errors import ConfigError, require

HELP = "fly one controller through one scenario and print its metrics"
EXAMPLES = """examples:
  quadctl fly --controller pid --scenario 2
  quadctl fly --scenario 2 --json
  quadctl fly --scenario 1 --plant analytic --duration 10
  quadctl fly --scenario 2 --stage torque-limit:channel="u4",limit=0.05,start=20
  quadctl fly --scenario 2 --save f.npz --plot figures --rerun f.rrd --video f.mp4
  quadctl fly --flight my-flight.toml --seed 3
  quadctl compare --controllers ndob-afntsm --ensemble 16   (one controller from 16 starts 1 nm apart)
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("fly", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_flight_options(p, text=("flight", "stages", "gains", "set_gains", "faults", "record_signals"),
                       scenario_help="1, 2, a registered name, or a scenario .toml file (default: the vehicle's scenario 1: 1, or crazyflie-1)")  # fmt: skip
    add_flight_output_options(p)
    return p


def add_flight_output_options(p: argparse.ArgumentParser) -> None:
    """The options of :class:`FlightOutputs` (``quadctl fly``'s files)."""
    out = p.add_argument_group("what to print and write (each output is checked before the flight and written whole)")
    out.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    out.add_argument("--save", type=Path, metavar="FILE.npz", help="write the FlightResult as .npz (quadctl.FlightResult.load reads it)")
    out.add_argument("--save-flight", type=Path, metavar="FILE.toml", help="write the flight's spec as a flight file (quadctl fly --flight reads it)")
    out.add_argument("--plot", type=Path, metavar="DIR", help="write the paper's figures into DIR")
    out.add_argument("--figure-format", default="png", choices=("png", "pdf", "svg"), help="figure file format (default png)")
    out.add_argument("--dpi", type=int, default=None, help="figure resolution, in [10, 1200] (default 120)")
    out.add_argument("--rerun", type=Path, metavar="FILE.rrd", help="write a rerun recording")
    out.add_argument("--video", type=Path, metavar="FILE.mp4", help="render an MP4 video")
    out.add_argument("--camera", default="chase", help="video camera: chase (default) or overview")
    out.add_argument("--fps", type=int, default=30, help="video frames per second (default 30)")
    out.add_argument("--size", default="640x480", help="video WIDTHxHEIGHT (default 640x480)")
    out.add_argument("--no-progress", action="store_true", help="no progress bar on stderr while the video renders")


@dataclass(frozen=True)
class FlightOutputs:
    """The files one flight writes, from the options of :func:`add_flight_output_options`."""

    save: Path | None = None
    save_flight: Path | None = None
    plot: Path | None = None
    figure_format: str = "png"
    dpi: int | None = None
    rerun: Path | None = None
    video: Path | None = None
    camera: str = "chase"
    fps: int = 30
    width: int = 640
    height: int = 480
    progress: bool = True

    @classmethod
    def checked(cls, args: argparse.Namespace, spec: Any) -> FlightOutputs:
        """The outputs ``args`` asks for, each option bounded and each path writable, with room for about
        what it will hold, before ``spec`` (a FlightSpec) flies; the video's camera and OpenGL too."""
        width, height = parse_size(args.size)
        require(args.dpi is None or 10 <= args.dpi <= 1200, "--dpi", "an integer in [10, 1200]", args.dpi)
        if args.rerun and not str(args.rerun).endswith(".rrd"):
            raise ConfigError(f"--rerun must name a .rrd file, got {str(args.rerun)!r}")
        outputs = cls(args.save, args.save_flight, args.plot, args.figure_format, args.dpi, args.rerun, args.video, args.camera, args.fps, width, height,
                      not args.no_progress)  # fmt: skip
        steps, duration = spec.timing.steps, spec.timing.scenario.duration
        if outputs.video:
            from quadctl.video import VIDEO_SUFFIXES, check_options

            check_options(camera=outputs.camera, fps=outputs.fps, width=width, height=height, plant=spec.plant, vehicle=spec.vehicle)
        if outputs.save:
            check_output(outputs.save, "--save", need_bytes=steps * 8 * (12 + 12 + 4 + 4 + 6 + 1 + 64))  # uncompressed arrays: an upper bound
        if outputs.save_flight:
            check_output(outputs.save_flight, "--save-flight", need_bytes=64 * 2**10)
        if outputs.plot:
            check_output(outputs.plot, "--plot", directory=True, need_bytes=8 * 2**20)
        if outputs.rerun:
            check_output(outputs.rerun, "--rerun", need_bytes=steps * 2048)  # ~2 kB a step (scenario 2: 15 MB for 7,778 steps)
        if outputs.video:
            check_output(outputs.video, "--video", need_bytes=int(duration * outputs.fps) * 4096, suffixes=VIDEO_SUFFIXES)  # x.avi: before the flight
            from quadctl.gl_check import check_offscreen_gl

            check_offscreen_gl()
        return outputs

    def write(self, result: Any, spec: Any) -> list[Path]:
        """Write every output of ``result`` (flown from ``spec``), each atomically; the paths written."""
        writers: list[tuple[Path, Callable[[], list[Path]]]] = []
        if self.save:
            writers.append((self.save, lambda: [result.save(self.save)]))
        if self.save_flight:
            writers.append((self.save_flight, lambda: [write_text(self.save_flight, spec.to_toml())]))
        if self.plot:
            from quadctl.plots import write_figures

            writers.append((self.plot, lambda: write_figures({result.controller: result}, self.plot, format=self.figure_format, dpi=self.dpi)))
        if self.rerun:
            from quadctl.recording import record_rerun

            writers.append((self.rerun, lambda: [record_rerun(result, self.rerun)]))
        if self.video:
            from quadctl.video import render_video

            video = dict(camera=self.camera, fps=self.fps, width=self.width, height=self.height, progress=self.progress)
            writers.append((self.video, lambda: [render_video(result, self.video, **video)]))
        return write_outputs(writers)


def run(args: argparse.Namespace) -> int:
    from quadctl import interrupts
    from quadctl.report import flight_text
    from quadctl.runner import fly

    spec = spec_from_args(args, "fly")  # every flight option checked once, in the spec
    outputs = FlightOutputs.checked(args, spec)  # every output option and path, before flying
    with interrupts.dying():  # one flight, nothing written yet: a signal ends it at once, even in compiled code
        result = fly(spec)
    print(flight_text(result, as_json=args.json))
    sys.stdout.flush()  # the result is out before the files: a failed write loses no number
    list_written(outputs.write(result, spec))
    return 0 if result.ok else 1
