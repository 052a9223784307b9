"""``quadctl list``: everything flyable by name, built-in and installed."""

from __future__ import annotations

import argparse

HELP = "list controllers, vehicles, scenarios, plants, stages and fault cases (built-in and installed)"
EXAMPLES = """examples:
  quadctl list
  quadctl list --json
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("list", help=HELP, description=HELP + ".", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def entries() -> dict:
    """Everything flyable by name, built-in and installed, with entry points that failed to load."""
    from quadctl.controllers import CONTROLLERS
    from quadctl.faults import FAULT_CASES
    from quadctl.plant import PLANTS, limits_report
    from quadctl.scenarios import SCENARIOS
    from quadctl.stages import STAGES
    from quadctl.vehicles import VEHICLES
    from quadctl import vehicle_scenarios  # noqa: F401  (the scenarios scaled to each vehicle)

    from quadctl.controllers.laws import listing

    controllers = {name: listing(name, entry.summary) for name, entry in CONTROLLERS.items()}
    vehicles = {name: v.summary for name, v in VEHICLES.items()}
    scenarios = SCENARIOS.described(lambda factory: factory().description)  # a factory that raises is a problem listed below
    plants = [name for name, _ in PLANTS.items()]
    stages = {name: f"{cls.kind} stage: {(cls.__doc__ or cls.__name__).strip().splitlines()[0]}" for name, cls in STAGES.items()}
    faults = {name: f"{', '.join(type(f).__name__ for f in fs)} on the {plant} plant" for name, (fs, plant) in FAULT_CASES.items()}
    problems = {f"{reg.kind} {p.name}": f"{p.target}: {p.error}" for reg in (CONTROLLERS, VEHICLES, SCENARIOS, PLANTS, STAGES) for p in reg.problems.values()}
    return {"controllers": controllers, "vehicles": vehicles, "scenarios": scenarios, "plants": plants, "stages": stages, "fault_cases": faults,
            "limits": limits_report(), "entry_point_problems": problems}  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from quadctl.report import dumps_strict

    found = entries()
    if args.json:
        print(dumps_strict(found))
        return 0
    sections = (("controllers", "controllers (quadctl fly --controller NAME):"), ("vehicles", "vehicles (--vehicle NAME):"), ("scenarios", "scenarios (--scenario NAME, or a .toml file):"),
                ("stages", "stages (--stage NAME:param=value,...):"), ("fault_cases", "fault cases (quadctl fly --fault NAME):"))  # fmt: skip
    for key, title in sections:
        print(title)
        for name, text in found[key].items():
            print(f"  {name:<14} {text}")
    print("plants (--plant NAME):")
    print("  " + ", ".join(found["plants"]))
    lim = found["limits"]
    print("input limits (N, N m): " + "; ".join(f"{where} U1 <= {v['u1_max']:.4g}, |U2|, |U3| <= {v['u2_max']:.3g}, |U4| <= {v['u4_max']:.3g}"
                                               for where, v in (("eq. (76)", lim["eq76"]), ("rotors", lim["rotors"]))))  # fmt: skip
    if found["entry_point_problems"]:
        print("installed entry points that failed to load:")
        for name, text in found["entry_point_problems"].items():
            print(f"  {name}: {text}")
    return 0
