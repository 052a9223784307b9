"""``quadctl explain``: what a flight is made of, before it flies."""

from __future__ import annotations

import argparse
from pathlib import Path

from quadctl.commands.options import add_flight_options, spec_from_args

HELP = "print a flight's spec, the parts chosen (compiled or Python, and why) and the emitted loop's source"
EXAMPLES = """examples:
  quadctl explain --controller pid --scenario 2
  quadctl explain --scenario 2 --stage sensor-noise:position=0.01 --no-source
  quadctl explain --controller pid --write-gains my-pid.toml    # then: quadctl fly --controller pid --gains my-pid.toml
  quadctl explain --scenario 2 --seed 3 --write-flight my-flight.toml    # then: quadctl fly --flight my-flight.toml
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("explain", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_flight_options(p, text=("flight", "stages", "gains", "set_gains", "faults"))
    out = p.add_argument_group("what to print and write")
    out.add_argument("--no-source", action="store_true", help="leave out the emitted source")
    out.add_argument("--write-gains", type=Path, metavar="FILE.toml", help="write the controller's flown gains as a gains file (quadctl fly --gains reads it)")
    out.add_argument("--write-flight", type=Path, metavar="FILE.toml", help="write the spec as a flight file (quadctl fly --flight reads it)")
    return p


def run(args: argparse.Namespace) -> int:
    from quadctl.atomic import atomic_path, check_output
    from quadctl.atomic import list_written, write_outputs
    from quadctl.runner import Flight

    spec = spec_from_args(args, "explain")
    for path, option in ((args.write_gains, "--write-gains"), (args.write_flight, "--write-flight")):
        if path is not None:
            check_output(path, option, need_bytes=64 * 2**10)
    flight = Flight(spec)
    explanation = flight.explain()
    text = explanation.text()
    if args.no_source:
        text = text.split("\n\nemitted source:")[0]
    print(f"# the flight (quadctl fly --flight FILE reads this)\n{spec.to_toml()}" if _writable(spec) else f"flight: {spec.controller_name} on {spec.scenario}")
    print(text)

    def write(path: Path, content: str):  # noqa: ANN202
        def writer() -> list[Path]:
            with atomic_path(path) as tmp:
                tmp.write_text(content)
            return [path]

        return path, writer

    writers = []
    if args.write_gains is not None:
        from quadctl.gains import gains_file_text

        header = (
            f"the gains {spec.controller_name} flies on vehicle {spec.vehicle} (quadctl explain); quadctl fly --controller {spec.controller_name} --gains FILE"
        )
        writers.append(write(args.write_gains, gains_file_text(spec.controller_name, flight.flown_gains, header=header, vehicle=spec.vehicle)))
    if args.write_flight is not None:
        writers.append(write(args.write_flight, spec.to_toml()))
    list_written(write_outputs(writers))
    return 0


def _writable(spec) -> bool:  # noqa: ANN001
    from quadctl.errors import ConfigError

    try:
        spec.to_dict()
    except ConfigError:
        return False
    return True
