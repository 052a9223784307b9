"""quadctl reproduce's tables: every method, state and input, finite, beside the paper's values."""

from __future__ import annotations

import re

import pytest

from quadctl.metrics import ESI_STATES
from quadctl.paper_values import DISPLAY_NAMES, TABLE2_ESI
from quadctl.reproduce import controllers_in_paper_order, run_reproduction


def test_tables_hold_every_method_state_and_input_with_finite_values():
    rep = run_reproduction(scenarios=("1",), timings=("zoh",), starts=("origin",), processes=2)
    md = rep.markdown
    assert "nan" not in md
    header = next(line for line in md.splitlines() if line.startswith("| row "))
    for c in controllers_in_paper_order():
        assert DISPLAY_NAMES.get(c, c) in header
    rows = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ") and not line.startswith("| row ")}
    for row in (*ESI_STATES, "u2", "u3", "u4"):
        assert row in rows, row
    # each x cell is "ours (paper)" and the paper's NDOB-AFNTSM value is the one of Table 2
    assert rows["x"].split("|")[2].strip() == "m² s"  # the unit column
    x_cells = rows["x"].split("|")[3:8]
    ours, paper = re.match(r"\s*\**([0-9.e-]+) \(([0-9.e-]+)\)", x_cells[0]).groups()
    assert float(paper) == TABLE2_ESI["1"]["ndob-afntsm"]["x"]
    assert float(ours) == pytest.approx(rep.results[("1", "zoh", "origin", "ndob-afntsm")].metrics().esi["x"], rel=5e-3)  # three significant figures
    assert rows["x"].rstrip(" |").split("|")[-1].strip() in ("yes", "no")
