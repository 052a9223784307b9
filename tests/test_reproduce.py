"""quadctl reproduce's tables: every method, state and input, finite, beside the paper's values."""

from __future__ import annotations

import math
import re

import pytest

from quadctl.paper_values import DISPLAY_NAMES, TABLE2_ESI, TABLE3_IADU


MEMBERS = 8


def test_a_reproduction_flies_16_members_a_cell_unless_told():
    import inspect

    from quadctl.reproduce import run_reproduction

    assert inspect.signature(run_reproduction).parameters["members"].default == 16


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A short reproduction: both scenarios and timings, every cell an ensemble of MEMBERS (half the
    reproduction's 16), flights cut at 2.5 s (ESI over [2, 2.5) s), no figures, recordings or videos."""
    from quadctl.reproduce import write_reproduction

    out = tmp_path_factory.mktemp("reproduce")
    rep, path = write_reproduction(out, figures=False, recordings=False, videos=False, duration=2.5, processes=2, members=MEMBERS)
    return rep, path


def _rows(section: str) -> list[list[str]]:
    """The body rows of the markdown tables in ``section`` (header and rule lines left out)."""
    lines = section.splitlines()
    body = [line for i, line in enumerate(lines) if line.startswith("| ") and not (i + 1 < len(lines) and lines[i + 1].startswith("|-"))]
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in body]


def _section(md: str, head: str) -> str:
    start = md.index(head)
    nxt = md.find("\n## ", start + len(head))
    return md[start : nxt if nxt >= 0 else len(md)]


def test_tables_carry_both_laws_both_readings_the_run_and_ensemble_cells(short_run):
    rep, path = short_run
    md = path.read_text()
    assert md == rep.markdown and "nan" not in md
    assert sorted(p.name for p in path.parent.iterdir()) == ["ensemble.csv", "tables.md"]  # no figures, recordings or videos
    assert rep.members == MEMBERS and f"{MEMBERS} members per cell" in md
    # the run: date and versions once; the notes once, not under every table
    import mujoco

    assert re.search(r"Run \d{4}-\d\d-\d\d \d\d:\d\d UTC: quadctl \S+, MuJoCo " + re.escape(mujoco.__version__), md)
    assert md.count("**How to read the cells.**") == 1 and "**Bold**:" not in md
    # which law flew: both rows per baseline with its citation, both readings of eq. (15)
    laws = {r[0]: r for r in _rows(_section(md, "## Which law flew"))}
    from quadctl.controllers.laws import LAWS

    for c, law in LAWS.items():
        shown = DISPLAY_NAMES[c]
        assert laws[shown][2] == "shipped" and laws[f"{shown} textbook"][2] == "textbook"
        assert laws[shown][4] == law.citation == laws[f"{shown} textbook"][4]
        assert all(m.name in laws[shown][5] for m in law.modifications)
    assert laws["NDOB-AFNTSM"][3] == "continuous" and laws["NDOB-AFNTSM proof"][3] == "proof"
    # each cell: median [min, max] (p paper), the median that of the ensemble's members
    table2 = _section(md, "## Scenario 1, timing `zoh`")
    rows = {r[0]: r for r in _rows(table2.split("#### Ranking")[0])}
    assert {f"{DISPLAY_NAMES[c]} textbook" for c in LAWS} <= set(rows)
    med, lo, hi, paper = re.match(r"\**([0-9.e-]+) \[([0-9.e-]+), ([0-9.e-]+)\] \(p ([0-9.e-]+)\)", rows["TSMC textbook"][1]).groups()
    e = rep.ensembles[("1", "zoh", "mujoco", "origin", "tsmc-textbook")]
    assert e.size == MEMBERS and float(med) == pytest.approx(e.median("esi_x"), rel=5e-3) and float(lo) <= float(med) <= float(hi)
    assert float(paper) == TABLE2_ESI["1"]["tsmc"]["x"]
    assert "baselines textbook" in table2 and "NDOB-AFNTSM's place" in table2
    # both readings of eq. (15), every cell: 2 scenarios x 2 timings x 12 metrics
    eq15 = _rows(_section(md, "## Eq. (15) at δ = 0"))
    assert len(eq15) == 2 * 2 * 12
    for scen, timing, metric, a, b, ratio, _ in eq15:
        key = f"{metric.split()[0].lower()}_{metric.split()[1]}"
        ea = rep.ensembles[(scen, timing, "mujoco", "origin", "ndob-afntsm")]
        eb = rep.ensembles[(scen, timing, "mujoco", "origin", "ndob-afntsm-proof")]
        assert float(ratio.lstrip("×")) == pytest.approx(eb.median(key) / ea.median(key), rel=5e-3)
    # the plants at zoh: three columns, each row says whether the medians agree
    plants = _rows(_section(md, "## The plants at `zoh`"))
    assert plants and all(r[-2] in ("yes", "no") and r[-1].endswith(" %") for r in plants) and len(plants[0]) == 8
    # the terminal print fits 120 columns
    assert max(len(line) for line in rep.summary.splitlines()) <= 120
    assert "TSMC textbook" in rep.summary and "NDOB-AFNTSM proof" in rep.summary


def test_ensemble_csv_has_every_flight_of_every_cell(short_run):
    import csv

    rep, path = short_run
    rows = list(csv.DictReader((path.parent / "ensemble.csv").open()))
    assert len(rows) == MEMBERS * len(rep.ensembles)
    cells: dict[tuple, list] = {}
    for r in rows:
        cells.setdefault((r["scenario"], r["timing"], r["plant"], r["start"], r["key"]), []).append(r)
    assert set(cells) == set(rep.ensembles)
    for key, members in cells.items():
        assert [int(m["member"]) for m in members] == list(range(MEMBERS))
        e = rep.ensembles[key]
        assert [float(m["esi_x"]) for m in members] == [m.metrics["esi_x"] for m in e.members]
        assert float(members[3]["start_offset_x"]) == 3 * 1e-9
    laws = {(r["key"], r["law"], r["eq15"]) for r in rows}
    assert ("tsmc-textbook", "textbook", "") in laws and ("ndob-afntsm-proof", "paper", "proof") in laws
    assert {r["plant"] for r in rows} == {"mujoco", "newton-euler", "analytic"}
    # member 0 of a cell is the cell's flight itself (start offset 0)
    from quadctl.montecarlo.table import metric_columns

    first = rep.results[("2", "zoh", "origin", "pid")]
    assert metric_columns(first) == rep.ensembles[("2", "zoh", "mujoco", "origin", "pid")].members[0].metrics


def test_rate_study_flies_every_period_and_finds_the_yaw_limit_cycle(tmp_path):
    """Two controllers, scenario 1 cut at 4 s, control periods 0.0009 and 0.009 s on the 0.0009 s
    physics and 0.009 s on the 0.009 s physics (a period shorter than the physics step is not flown):
    3 flights each. NDOB-AFNTSM's yaw loop limit-cycles at 0.009 s (docs/paper-notes.md #15): its u4
    IADU grows past ONSET_FACTOR x the 0.0009 s value, so the onset of u4 is 0.009 s; PID's does not."""
    from quadctl.studies.rate_study import ONSET_FACTOR, chattering_onsets, rate_study_markdown, run_rate_study, write_rate_figure

    points = run_rate_study(["ndob-afntsm", "pid"], "1", periods=(0.0009, 0.009), duration=4.0, processes=2)
    assert [(p.controller, p.physics_dt, p.control_dt) for p in points] == [
        (c, ph, pe) for c in ("ndob-afntsm", "pid") for ph, pe in ((0.0009, 0.0009), (0.0009, 0.009), (0.009, 0.009))
    ]
    assert all(p.status == "ok" and all(math.isfinite(v) for v in p.iadu.values()) for p in points)
    by = {(p.controller, p.physics_dt, p.control_dt): p for p in points}
    ratio = by[("ndob-afntsm", 0.0009, 0.009)].iadu["u4"] / by[("ndob-afntsm", 0.0009, 0.0009)].iadu["u4"]
    print(f"[NDOB-AFNTSM u4 IADU 0.009 s / 0.0009 s] {ratio:.1f} (onset factor {ONSET_FACTOR:g})")
    onsets = chattering_onsets(points)
    assert onsets["ndob-afntsm"]["u4"] == 0.009
    assert onsets["pid"]["u4"] is None
    md = rate_study_markdown(points, "1")
    assert md.count("| ndob-afntsm | 0.0009 |") == 2 and "onset u4" in md
    png = write_rate_figure(points, tmp_path / "figures" / "rate_study.png")
    assert png.stat().st_size > 10_000 and not list(png.parent.glob(".*.tmp"))


def test_the_paper_matched_variant_is_scored_held_out_from_the_flown_ensembles(short_run):
    """The variant's section: its overrides, its training (scenario 1) and held-out (scenario 2)
    distances recomputed from the ensembles' medians over both starts, and the verdict line."""
    from quadctl.reproduce import PAPER_MATCHED, VARIANT_KEY, distance_over

    rep, path = short_run
    md = path.read_text()
    section = _section(md, "## NDOB-AFNTSM, paper-matched variant")
    for key, value in PAPER_MATCHED.items():
        assert f"`{key} = {value!r}`" in section
    assert set(rep.variant) == {(s, t) for s in ("1", "2") for t in ("zoh", "fast")}
    assert all(all(r.info["gains"][k] == v for k, v in PAPER_MATCHED.items()) for r in rep.variant.values())
    rows = {(r[0], r[1]): r for r in _rows(section)}
    for timing in ("zoh", "fast"):
        for label, key in (("paper's", "ndob-afntsm"), ("paper-matched", VARIANT_KEY)):
            for scen, column in (("1", 2), ("2", 3)):
                es = [rep.ensembles[(scen, timing, "mujoco", st, key)] for st in ("origin", "reference")]
                expected = distance_over([(scen, {s: e.median(f"esi_{s}") for s in "xyz"}) for e in es])
                assert float(rows[(timing, label)][column]) == pytest.approx(expected, abs=5e-3)
        iadu = rows[(timing, "paper-matched")][7]  # scenario 1 IADU u2 / paper
        e = rep.ensembles[("1", timing, "mujoco", "origin", VARIANT_KEY)]
        assert float(iadu.lstrip("×")) == pytest.approx(e.median("iadu_u2") / TABLE3_IADU["1"]["ndob-afntsm"]["u2"], rel=0.06)
    assert "Held out on scenario 2: `zoh` " in section and "`fast` " in section


@pytest.mark.parametrize("other", ["--quick", "--no-video"])
def test_full_video_with_quick_or_no_video_is_one_line_before_any_flight(tmp_path, capsys, other):
    """reproduce's videos are drafts unless --full-video; asking for full videos and for small or no
    videos at once is refused before anything is flown or written."""
    from quadctl.cli import main

    assert main(["reproduce", "--full-video", other, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"quadctl: error: --full-video must be given without --quick and --no-video, got '{other}'"]
    assert not (tmp_path / "out").exists()
