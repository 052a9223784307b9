"""What a flight and a comparison print: the metrics as a table or as strict JSON, Tables 2 and 3.

Strict JSON is JSON that every parser reads: NaN and infinities (a quantity not available) are
written as null.
"""

from __future__ import annotations

import json
import math
from typing import Any


def dumps_strict(obj: Any) -> str:
    """JSON that every parser reads: NaN and infinities as null (``allow_nan=False`` proves none is left)."""
    return json.dumps(strict(obj), allow_nan=False)


def strict(obj: Any) -> Any:
    """``obj`` as strict JSON: NaN and infinities (a quantity not available) become null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    return obj


def flight_text(result: Any, *, as_json: bool = False) -> str:
    """What ``quadctl fly`` prints of one flight: its metrics table, or one strict JSON object."""
    return dumps_strict(metrics_json(result)) if as_json else format_metrics_table(result)


def metrics_json(result: Any) -> dict:
    info = result.info
    return strict({
        "controller": result.controller,
        "scenario": result.scenario,
        "plant": result.plant,
        "status": result.status,
        "failure": result.failure,
        "metrics": result.metrics().to_dict(),
        "wall_s": info["wall_s"],
        "compile_s": info.get("compile_s", 0.0),
        "seed": info.get("seed"),
        "gains": info.get("gains"),
        "law": info.get("law"),
        "spec": info.get("spec"),
        "stages": info.get("stages"),
        "loop": info.get("loop"),
        "versions": info.get("versions"),
    })  # fmt: skip


def _number(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else "n/a"


def format_metrics_table(result: Any) -> str:
    from quadctl.controllers.laws import flight_label

    m = result.metrics()
    lines = [f"{result.controller} on scenario {result.scenario} ({result.plant} plant): {result.status}", f"  law: {flight_label(result).text()}"]
    if result.failure:
        lines.append(f"  failure: {result.failure['message']}")
    lines.append("  ESI (eq. 80):  " + "  ".join(f"{k}={_number(v)}" for k, v in m.esi.items()))
    lines.append("  IAU (eq. 81):  " + "  ".join(f"{k}={_number(v)}" for k, v in m.iau.items()))
    lines.append("  IADU (eq. 81): " + "  ".join(f"{k}={_number(v)}" for k, v in m.iadu.items()))
    saturated = f"{100 * m.saturated_fraction:.1f}% of steps"
    if m.saturated_fraction != m.saturated_fraction:
        saturated = "n/a (no sample)" if len(result) == 0 else f"n/a ({result.unavailable_reason('unsaturated_command', 'virtual_input_unsaturated')})"
    compiling = result.info.get("compile_s", 0.0)
    timing = f"flight {result.info['wall_s']:.2f} s wall" + (f" (+{compiling:.2f} s compiling or loading its step once)" if compiling > 0.05 else "")
    lines.append(f"  max position error {_number(m.max_position_error)} m, saturated {saturated}, {timing}")
    if m.esi["x"] != m.esi["x"]:  # position errors always exist: no sample fell in a steady window
        lines.append("  n/a: no sample in the steady windows (Remark 6): the flight ended before them")
    elif any(v != v for v in m.esi.values()):
        lines.append(f"  n/a: {result.unavailable_reason('desired_attitude')}")
    if not result.info.get("loop", {}).get("compiled", True):
        lines.append("  flown on the Python loop: " + "; ".join(result.info["loop"]["python_parts"]))
    return "\n".join(lines)


def format_comparison(results: dict) -> str:
    """Table 2 (ESI per state, methods as columns) and Table 3 (IAU/IADU of u2..u4, methods as rows),
    the paper's layout, marking the best (smallest) per row of Table 2 and per column of Table 3."""
    from quadctl.metrics import ESI_STATES, UNITS
    from quadctl.paper_values import DISPLAY_NAMES
    from quadctl.tables import Column, Table, best

    names = list(results)
    metrics = {n: r.metrics() for n, r in results.items()}

    def marked(values: list[float]) -> list[object]:
        finite = [v for v in values if v == v]
        low = min(finite) if finite else None
        return [best(v) if v == low else v for v in values]

    scenario = next(iter(results.values())).scenario
    esi = Table(f"Table 2: ESI (eq. 80), scenario {scenario}", [Column("state", align="left"), Column("unit", align="left"), *(Column(DISPLAY_NAMES.get(n, n)) for n in names)],
                [[s, UNITS["esi"][s], *marked([metrics[n].esi[s] for n in names])] for s in ESI_STATES],
                notes=["three significant figures; n/a: not available"], best_means="the smallest of its row")  # fmt: skip
    cols = [(kind, u) for kind in ("iau", "iadu") for u in ("u2", "u3", "u4")]
    per_col = [marked([getattr(metrics[n], kind)[u] for n in names]) for kind, u in cols]
    inputs = Table("Table 3: IAU and IADU (eq. 81) of the applied torques", [Column("method", align="left"), *(Column(f"{k.upper()} {u}", UNITS[k][u]) for k, u in cols)],
                   [[DISPLAY_NAMES.get(n, n), *(col[i] for col in per_col)] for i, n in enumerate(names)], best_means="the smallest of its column")  # fmt: skip
    from quadctl.controllers.laws import flight_laws

    text = esi.text() + "\n\n" + inputs.text() + "\n\nlaws flown:\n  " + "\n  ".join(flight_laws(results))
    bad = [f"{n}: {r.failure['message']}" for n, r in results.items() if not r.ok]
    return text + ("\n\ndiverged: " + "; ".join(bad) if bad else "")


__all__ = ["dumps_strict", "strict", "flight_text", "metrics_json", "format_metrics_table", "format_comparison"]
