"""The source decomposition of the ESI (quadctl/studies/decomposition.py)."""

from __future__ import annotations

import dataclasses

import pytest

from quadctl.batch import fly_many
from quadctl.metrics import ESI_STATES
from quadctl.scenarios import get_scenario
from quadctl.studies.decomposition import RESIDUAL, SOURCES, TRAJECTORY, decompose, decomposition_markdown, source_scenarios, with_disturbances


def _flights(scenario, **options):
    variants = source_scenarios(scenario)
    results = fly_many([dict(controller="ndob-afntsm", scenario=s, **options) for s in variants.values()], processes=2)
    return dict(zip(variants, results))


@pytest.fixture(scope="module")
def scenario1_from_reference():
    flights = _flights(get_scenario("1"), start="reference")
    return flights, decompose(flights, "ndob-afntsm", "1")


def test_shares_add_up_to_the_flown_esi_of_eq80(scenario1_from_reference):
    flights, d = scenario1_from_reference
    metrics = flights["full"].metrics().esi  # the flight's own eq. (80), computed by quadctl.metrics
    assert set(d.shares) == {TRAJECTORY, *SOURCES, RESIDUAL}
    for state in ESI_STATES:
        assert d.flown[state] == pytest.approx(metrics[state], rel=1e-12)
        assert d.total(state) == pytest.approx(d.flown[state], rel=1e-9, abs=1e-15)


def test_scenario1_z_from_the_reference_start_is_the_d_z_residual(scenario1_from_reference):
    """From the reference start the z ESI comes almost entirely from d_z through the observer's
    residual and the position loop; the decomposition measures it (0.00767 of 0.00792) and leaves the
    sources' joint part small."""
    _, d = scenario1_from_reference
    assert d.shares["d_z"]["z"] > 0.9 * d.flown["z"]
    assert abs(d.shares[RESIDUAL]["z"]) < 0.1 * d.flown["z"]
    assert "| **flown** |" in decomposition_markdown([d])


def test_a_source_that_is_absent_has_exactly_zero_share():
    """With d_x removed from the scenario, the d_x flight is the trajectory flight (one seed, one vehicle):
    its error difference, and so its share, is exactly zero on every state."""
    short = with_disturbances(get_scenario("1"), (1, 2, 3, 4, 5))
    short = dataclasses.replace(short, duration=6.0)
    d = decompose(_flights(short), "ndob-afntsm", "1")
    for state in ESI_STATES:
        assert d.shares["d_x"][state] == 0.0
    assert d.shares["d_y"]["y"] != 0.0


def test_append_decomposition_keeps_the_tables_and_adds_every_case(tmp_path):
    from quadctl.studies.decomposition import append_decomposition

    tables = tmp_path / "tables.md"
    tables.write_text("# Table 2\n\nkept\n")
    append_decomposition(tables, scenarios=("1",), starts=("reference",), processes=2, duration=4.0)
    text = tables.read_text()
    assert text.startswith("# Table 2\n\nkept\n")
    assert "### ndob-afntsm, scenario 1, start reference" in text
    assert text.count("| **flown** |") == 1
    assert not list(tmp_path.glob(".*.tmp"))
