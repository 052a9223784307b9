"""``quadctl reproduce``: the paper's comparison, its tables, figures, recordings and videos."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "fly the paper's comparison and write its tables, figures, recordings and videos into --out"
EXAMPLES = """examples:
  quadctl reproduce --out results/reproduce
  quadctl reproduce --out results/quick --quick --no-video
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from quadctl.commands.options import add_flight_options

    p = sub.add_parser("reproduce", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/reproduce"),
        help="the folder of tables.md, figures/, recordings and videos (default results/reproduce; created)",
    )
    add_flight_options(p, ("vehicle",), text=(), title="the flights")
    p.add_argument("--processes", type=int, default=None, help="parallel flights, in [1, 64] (default: all cores)")
    p.add_argument("--quick", action="store_true", help="only the zoh timing and the origin start; small videos (320x240, 10 fps)")
    p.add_argument("--no-video", action="store_true", help="skip the NDOB-AFNTSM videos (the slow part; .rrd recordings are still written)")
    p.add_argument(
        "--full-video",
        action="store_true",
        help="render the NDOB-AFNTSM videos at full quality (640x480, 30 fps, shadows, anti-aliasing: about 3x the draft's time) instead of the draft (480x360, 15 fps)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.add_argument("--ensemble", type=int, default=16, metavar="N", help="members of each cell's ensemble, starts 1 nm apart (default 16)")
    p.add_argument(
        "--rate-study",
        action="store_true",
        help="also fly every controller at control periods 0.0009-0.009 s (rate_study.md, figures/rate_study.png; the heavy part)",
    )
    p.add_argument(
        "--decomposition", action="store_true", help="also split NDOB-AFNTSM's ESI by source (trajectory, d_x, d_y, d_z, attitude disturbances) into tables.md"
    )
    return p


def run(args: argparse.Namespace) -> int:
    from quadctl.atomic import check_output
    from quadctl.bounds import check_processes
    from quadctl.atomic import list_written
    from quadctl.errors import require
    from quadctl.params import PAPER_VEHICLE
    from quadctl.reproduce import FULL_VIDEO_OPTIONS, QUICK_VIDEO_OPTIONS, write_reproduction
    from quadctl.vehicles import get_vehicle

    vehicle = getattr(args, "vehicle", PAPER_VEHICLE)
    processes = check_processes(args.processes, "--processes")
    from quadctl.studies.ensemble import check_members

    check_members(args.ensemble, "--ensemble")
    get_vehicle(vehicle)  # an unknown vehicle: one line, before any flight
    for flag, on in (("--rate-study", args.rate_study), ("--decomposition", args.decomposition)):
        require(not on or vehicle == PAPER_VEHICLE, flag, f"flown with --vehicle {PAPER_VEHICLE} (its study flies the paper's vehicle only)", vehicle)
    require(
        not (args.full_video and (args.quick or args.no_video)),
        "--full-video",
        "given without --quick and --no-video",
        "--quick" if args.quick else "--no-video",
    )
    check_output(args.out, "--out", directory=True, need_bytes=(60 if args.quick else 200) * 2**20)
    if not args.no_video:
        from quadctl.gl_check import check_offscreen_gl

        check_offscreen_gl()
    kwargs = dict(timings=("zoh",), starts=("origin",), video_options=QUICK_VIDEO_OPTIONS) if args.quick else {}
    if args.full_video:
        kwargs["video_options"] = FULL_VIDEO_OPTIONS
    if vehicle != PAPER_VEHICLE:
        kwargs["vehicle"] = vehicle
    try:
        rep, path = write_reproduction(args.out, processes=processes, videos=not args.no_video, progress=not args.no_progress,
                                       rate_study=args.rate_study, decomposition=args.decomposition, members=args.ensemble, **kwargs)  # fmt: skip
    except OSError as exc:  # the device filled up while writing: each file is whole or absent
        from quadctl.atomic import write_failed

        raise write_failed(Path(exc.filename or args.out), exc) from None
    print(rep.summary)
    list_written([path, *sorted(p for p in Path(args.out).glob("*") if p.is_file() and p != path), *sorted((Path(args.out) / "figures").glob("*"))])
    print(
        f"wrote {path}, ensemble.csv, figures/, and per scenario NDOB-AFNTSM .rrd{'' if args.no_video else ' and .mp4'} and an all-methods .rrd (open with: rerun FILE.rrd)"
    )
    return 0
