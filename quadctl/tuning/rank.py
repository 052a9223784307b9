"""The fair ranking (``quadctl rank``): the paper's ranking three ways, on both of a vehicle's scenarios.

1. **today**: NDOB-AFNTSM with the paper's gains (its dataclass defaults) against the baselines'
   defaults for the vehicle (the paper vehicle: the grid rule of docs/baselines.md; a vehicle with
   shipped study gains: those);
2. **one study**: every controller with the winner of the same single-objective study
   (experiments/tune_studies.py: same budget, conditions, objective and guard);
3. **Pareto fronts**: every controller's front of the multi-objective study (weighted ESI against
   torque roughness, training conditions) in one figure.

Ways 1 and 2 are flown on the vehicle's two paper scenarios, from the training starts (both of the
paper's), on held-out Monte Carlo draws (seed :data:`quadctl.tuning.conditions.HELDOUT_SEED`, which
no study flew), the same draws for every controller; each cell is the mean over its flights (draws x
starts) with its 95 % Student-t confidence interval.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

from quadctl.errors import ConfigError
from quadctl.tuning.conditions import HELDOUT_SEED, training_conditions
from quadctl.tuning.evaluate import Entry, Summary, evaluate
from quadctl.atomic import atomic_path, node_kind, write_text

WAYS = ("today", "one study")
#: the recorded studies of a checkout (experiments/tune_studies.py): experiments/studies/VEHICLE beside the
#: package, wherever quadctl is run from (an installed wheel carries none: then ``--studies DIR``)
CHECKOUT_STUDIES = Path(__file__).resolve().parents[2] / "experiments" / "studies"


def studies_dir(vehicle: str, studies: str | Path | None = None) -> Path:
    """The folder of ``vehicle``'s study results: ``studies`` if given, else the checkout's
    :data:`CHECKOUT_STUDIES`/VEHICLE; a missing folder is one line naming ``--studies``."""
    from quadctl.vehicles import get_vehicle

    get_vehicle(vehicle)  # an unknown vehicle is that error, not a missing folder
    if studies is not None:
        if not Path(studies).is_dir():
            raise ConfigError(f"--studies must be a folder of study results NAME.json, got {str(studies)!r} (not a folder)")
        return Path(studies)
    default = CHECKOUT_STUDIES / vehicle
    if not default.is_dir():
        raise ConfigError(f"--studies not given and no recorded studies of vehicle {vehicle!r} at {str(default)!r} (quadctl not run from its checkout): "
                          "give --studies DIR (python experiments/tune_studies.py writes them)")  # fmt: skip
    return default


def _study(studies: Path, controller: str, vehicle: str, mode: str) -> dict[str, Any]:
    """The study result ``studies``/CONTROLLER-VEHICLE-MODE.json, checked to be one (a JSON object with
    its configuration, its winner's overrides and scores and its Pareto front): else one line."""
    path = studies / f"{controller}-{vehicle}-{mode}.json"
    if not os.path.lexists(path):
        raise ConfigError(
            f"no study result {str(path)!r}: run python experiments/tune_studies.py (or quadctl tune {controller} --vehicle {vehicle} --mode {mode})"
        )
    kind = node_kind(path)
    if kind is not None:
        raise ConfigError(f"study result {str(path)!r} is {kind}, not a file of quadctl tune")
    try:
        d = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"study result {str(path)!r} is not UTF-8 text (byte {exc.start}); not a file of quadctl tune") from None
    except ValueError as exc:
        raise ConfigError(f"study result {str(path)!r} is not JSON ({exc}); not a file of quadctl tune") from None
    except OSError as exc:
        raise ConfigError(f"study result {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    problem = _study_problem(d, mode)
    if problem:
        raise ConfigError(f"study result {str(path)!r} is not a study of quadctl tune: {problem}")
    return d


def _study_problem(d: Any, mode: str) -> str | None:
    """What a study result lacks (None: nothing rank reads is missing; the Pareto front: multi studies)."""
    if not isinstance(d, dict):
        return f"a JSON {type(d).__name__}, not an object"
    best = d.get("best")
    if not isinstance(best, dict):
        return "no winner ('best' is missing or not an object)"
    if not isinstance(best.get("overrides"), dict):
        return "its winner has no 'overrides' object"
    if not _is_score(best.get("score")):
        return "its winner has no 'score' with numbers 'esi' and 'roughness'"
    pareto = d.get("pareto")
    if (
        mode == "multi"
        and not isinstance(pareto, list)
        or isinstance(pareto, list)
        and not all(isinstance(p, dict) and _is_score(p.get("score")) for p in pareto)
    ):
        return "'pareto' is not a list of candidates with scores"
    cap = (d.get("config") or {}).get("objective", {}).get("roughness_cap") if isinstance(d.get("config"), dict) else None
    if not isinstance(cap, (int, float)) or isinstance(cap, bool) or not math.isfinite(cap):
        return "no number config.objective.roughness_cap"
    return None


def _is_score(s: Any) -> bool:
    def number(v: Any) -> bool:
        return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))

    return isinstance(s, dict) and isinstance(s.get("esi"), (int, float)) and not isinstance(s.get("esi"), bool) and number(s.get("roughness"))


def rank_outputs(vehicle: str, out: str | Path) -> dict[str, Path]:
    """The files ``rank`` writes into ``out``: the tables, the JSON and the Pareto figure."""
    out = Path(out)
    return {"tables": out / f"tables-{vehicle}.md", "json": out / f"rank-{vehicle}.json", "figure": out / f"pareto-{vehicle}.png"}


def check_rank_outputs(vehicle: str, studies: Path, out: str | Path) -> None:
    """Before any flight: ``out`` a folder that can be written, each of its files a regular file or
    absent, none of them one of the study results read, and every study result readable."""
    from quadctl.atomic import check_distinct, check_output
    from quadctl.controllers import BUILTIN_CONTROLLERS

    check_output(out, "--out", directory=True, need_bytes=4 * 2**20)
    files = rank_outputs(vehicle, out)
    for path in files.values():
        check_output(path, "--out", need_bytes=2**20)
    inputs = {}
    for c in BUILTIN_CONTROLLERS:
        for mode in ("single", "multi"):
            _study(Path(studies), c, vehicle, mode)
            inputs[f"--studies file {c}-{vehicle}-{mode}.json"] = Path(studies) / f"{c}-{vehicle}-{mode}.json"
    check_distinct({f"--out {k}": v for k, v in files.items()}, inputs=inputs)


def rank_vehicle(vehicle: str, studies: Path, pool, *, samples: int, out: Path) -> str:
    """Fly ways 1 and 2, draw way 3; write tables.md, rank.json and pareto-VEHICLE.png into ``out``."""
    from quadctl.controllers import BUILTIN_CONTROLLERS, make_gains
    from quadctl.vehicles import get_vehicle

    names = list(BUILTIN_CONTROLLERS)
    single = {c: _study(Path(studies), c, vehicle, "single") for c in names}
    multi = {c: _study(Path(studies), c, vehicle, "multi") for c in names}
    base = training_conditions(vehicle)
    tuned = {c: make_gains(c, **{k: tuple(v) if isinstance(v, list) else v for k, v in single[c]["best"]["overrides"].items()}) for c in names}
    today = {c: (make_gains(c) if c == "ndob-afntsm" else None) for c in names}  # None: the vehicle's defaults, as quadctl fly flies
    entries, keys = [], {}
    for scen in get_vehicle(vehicle).scenarios:
        cond = dataclasses.replace(base, scenarios=(scen,), samples=samples, seed=HELDOUT_SEED)
        for way, gains in (("today", today), ("one study", tuned)):
            for c in names:
                key = (scen, c, repr(gains[c]) if gains[c] is not None else repr(make_gains(c, **_vehicle_defaults(vehicle, c))))
                if key not in keys:  # the same gains on the same flights are flown once
                    keys[key] = len(entries)
                    entries.append(Entry(f"{scen}/{way}/{c}", c, gains[c], cond))
                keys[(scen, way, c)] = keys[key]
    summaries, _ = evaluate(entries, pool)
    result = {scen: {way: {c: summaries[keys[(scen, way, c)]] for c in names} for way in WAYS} for scen in get_vehicle(vehicle).scenarios}
    files = rank_outputs(vehicle, out)
    figure = plot_fronts(multi, single, files["figure"], vehicle)
    from quadctl.controllers.laws import default_laws, law_label

    laws = [f"* today: {line}" for line in default_laws(names, vehicle=vehicle)] + [f"* one study: {c}: {law_label(c, tuned[c]).text()}" for c in names]
    md = ranking_markdown(vehicle, result, samples, base.starts) + "\n\nLaws flown:\n\n" + "\n".join(laws) + f"\n\n![Pareto fronts]({figure.name})\n"
    write_text(files["tables"], md)
    plain = {s: {w: {c: v.to_dict() for c, v in d.items()} for w, d in ways.items()} for s, ways in result.items()}
    write_text(files["json"], json.dumps({"vehicle": vehicle, "samples": samples, "starts": list(base.starts), "seed": HELDOUT_SEED, "ranking": plain,
                                                          "pareto": {c: multi[c]["pareto"] for c in names}}, indent=1) + "\n")  # fmt: skip
    return md


def _vehicle_defaults(vehicle: str, controller: str) -> dict[str, Any]:
    from quadctl.controllers import shipped_gain_overrides

    return shipped_gain_overrides(vehicle, controller)


def ranking_markdown(vehicle: str, result: dict[str, dict[str, dict[str, Summary]]], samples: int, starts: tuple[str, ...] = ("origin",)) -> str:
    """Per scenario: the weighted ESI (x + y + z) and roughness of every controller both ways, mean ±
    95 % CI over ``samples`` held-out draws from each of ``starts``, with each way's rank (1 = least
    ESI; failed flights last)."""
    flights = f"{samples} draws x {len(starts)} starts ({', '.join(starts)}) = {samples * len(starts)} flights" if len(starts) > 1 else f"{samples} draws"
    lines = [f"### {vehicle}: the ranking two ways, held-out draws ({flights} per cell, mean ± 95 % CI)"]
    for scen, ways in result.items():
        lines += ["", f"Scenario {scen}", "",
                  "| controller | today: ESI x+y+z | rank | roughness | one study: ESI x+y+z | rank | roughness |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        ranks = {w: _ranks(ways[w]) for w in WAYS}
        for c in ways["today"]:
            cells = []
            for w in WAYS:
                s = ways[w][c]
                failed = f" ({s.failed} failed)" if s.failed else ""
                cells += [f"{s.esi}{failed}", str(ranks[w][c]), str(s.roughness)]
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
    lines.append(
        "\nroughness: full-scale torque swings per second (max over u2..u4; the guard is 2). A controller with failed flights ranks after those without."
    )
    return "\n".join(lines)


def _ranks(d: dict[str, Summary]) -> dict[str, int]:
    order = sorted(d, key=lambda c: (d[c].failed, d[c].esi.mean))
    return {c: i + 1 for i, c in enumerate(order)}


def plot_fronts(multi: dict[str, dict], single: dict[str, dict], path: Path, vehicle: str) -> Path:
    """Every controller's Pareto front (training ESI against roughness) in one figure; the single
    study's winner of each marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    for i, (c, rep) in enumerate(multi.items()):
        pts = sorted((p["score"]["roughness"], p["score"]["esi"]) for p in rep["pareto"])
        color = f"C{i}"
        if pts:
            ax.step([p[0] for p in pts], [p[1] for p in pts], where="post", color=color, label=f"{c} ({len(pts)} on the front)")
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o", color=color, ms=4)
        b = single[c]["best"]["score"]
        ax.plot([b["roughness"]], [b["esi"]], "*", color=color, ms=12, mec="k")
    cap = next(iter(single.values()))["config"]["objective"]["roughness_cap"]
    ax.axvline(cap, color="0.5", ls="--", lw=1, label=f"guard: {cap:g} swings/s")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("torque roughness: max over u2..u4 of IADU / (U_max T) (full-scale swings per second)")
    ax.set_ylabel("weighted ESI x + y + z (m² s), eq. (80)")
    ax.set_title(f"Pareto fronts of the multi-objective studies, {vehicle} vehicle, training conditions\n(★: the single-objective study's winner)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path
