"""The two tables of docs/reproduction.md (the README shows columns of the first), from the flights
`quadctl reproduce` flies (origin start, seed 0): NDOB-AFNTSM beside the paper (ours, x ratio) and
the winner of every row among the five methods ("=" the paper's winner; where PID wins, the winner
among the paper's methods in brackets).

    python experiments/readme_tables.py          # ~1 min on 2 cores; prints markdown
"""

from __future__ import annotations

from quadctl.batch import fly_many
from quadctl.paper_values import PAPER_ORDER, TABLE2_ESI, TABLE3_IADU, TABLE3_IAU
from quadctl.reproduce import TIMINGS

CASES = [(s, t) for s in ("1", "2") for t in ("zoh", "fast")]
SHORT = {"ndob-afntsm": "NDOB", "ntsmc": "NTSMC", "pid": "PID", "tsmc": "TSMC", "fgtsmc": "FGTSMC"}


def fmt(v: float) -> str:
    return f"{v:.4f}" if v < 0.1 else (f"{v:.2f}" if v < 10 else (f"{v:.1f}" if v < 100 else f"{v:.0f}"))


def ratio(v: float) -> str:
    return f"×{v:.2f}" if v < 1 else (f"×{v:.1f}" if v < 10 else f"×{v:.0f}")


def main() -> None:
    jobs = [dict(controller=c, scenario=s, start="origin", seed=0, **TIMINGS[t]) for s, t in CASES for c in PAPER_ORDER]
    results = iter(fly_many(jobs))
    metrics = {(s, t): {c: next(results).metrics() for c in PAPER_ORDER} for s, t in CASES}
    esi_rows, inputs = ("x", "y", "z", "phi", "theta"), ("u2", "u3", "u4")
    print(
        "| scenario | timing | "
        + " | ".join(f"ESI {a.replace('phi', 'φ').replace('theta', 'θ')}" for a in esi_rows)
        + " | "
        + " | ".join(f"IAU {u}" for u in inputs)
        + " | "
        + " | ".join(f"IADU {u}" for u in inputs)
        + " |"
    )
    print("|---" * 13 + "|")
    for s in ("1", "2"):
        paper = (
            [TABLE2_ESI[s]["ndob-afntsm"][a] for a in esi_rows]
            + [TABLE3_IAU[s]["ndob-afntsm"][u] for u in inputs]
            + [TABLE3_IADU[s]["ndob-afntsm"][u] for u in inputs]
        )
        print(f"| {s} | paper | " + " | ".join(fmt(v) for v in paper) + " |")
        for t in ("zoh", "fast"):
            m = metrics[(s, t)]["ndob-afntsm"]
            ours = [m.esi[a] for a in esi_rows] + [m.iau[u] for u in inputs] + [m.iadu[u] for u in inputs]
            print(f"| {s} | {t} | " + " | ".join(f"{fmt(o)} ({ratio(o / p)})" for o, p in zip(ours, paper)) + " |")
    print()
    print("| scenario, timing | ESI x | y | z | φ | θ | ψ | IAU u2 | u3 | u4 | IADU u2 | u3 | u4 |")
    print("|---" * 13 + "|")
    for s, t in CASES:
        cells = []
        m = metrics[(s, t)]
        for kind, key in [("esi", a) for a in ("x", "y", "z", "phi", "theta", "psi")] + [(k, u) for k in ("iau", "iadu") for u in inputs]:
            table = TABLE2_ESI if kind == "esi" else (TABLE3_IAU if kind == "iau" else TABLE3_IADU)
            paper_methods = [c for c in PAPER_ORDER if c in table[s]]
            value = {c: getattr(m[c], kind)[key] for c in PAPER_ORDER}
            best = min(PAPER_ORDER, key=value.get)
            paper_best = min(paper_methods, key=lambda c: table[s][c][key])
            among = min(paper_methods, key=value.get)
            cell = SHORT[best] + (" =" if best == paper_best else "")
            if best not in paper_methods:
                cell += f" ({SHORT[among]}{' =' if among == paper_best else ''})"
            cells.append(cell)
        print(f"| {s}, {t} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
