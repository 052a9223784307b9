"""quadctl tune: spaces from gains dataclasses, the objective's arithmetic, seeded studies that resume
exactly after an interrupt, Dask = serial, the gains file fly --gains reads, and the shipped gains
files equal to the recorded studies' output (experiments/tune_studies.py)."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from quadctl.cli import main
from quadctl.controllers import BUILTIN_CONTROLLERS, make_gains
from quadctl.errors import ConfigError
from quadctl.gains import load_gains_file
from quadctl.runner import nominal_params
from quadctl.tuning.conditions import heldout_conditions, training_conditions
from quadctl.tuning.flights import FlightPool
from quadctl.tuning.gainsfile import gains_toml
from quadctl.tuning.objective import Objective, Score, score
from quadctl.tuning.space import Knob, derive_space, overrides_from_factors, round_significant, space_for, space_of
from quadctl.tuning.study import Candidate, StudyConfig, StudyOutcome, run_study

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.filterwarnings("ignore::FutureWarning")


@dataclasses.dataclass(frozen=True)
class _Gains:
    k: float = 2.0
    band: tuple[float, float, float] = (1.0, 2.0, 3.0)
    order: int = 3
    zero: float = 0.0
    law: str = "tanh"
    signs: tuple[float, float] = (1.0, -1.0)


def test_space_is_derived_from_the_positive_float_fields_of_a_gains_dataclass():
    assert [k.path for k in derive_space(_Gains)] == ["k", "band"]
    assert all((k.low, k.high) == (0.1, 10.0) for k in derive_space(_Gains))

    class Declared(_Gains):
        tuning_space = (Knob("k", 0.5, 2.0),)

    assert space_of("a-user-controller", Declared) == (Knob("k", 0.5, 2.0),)  # a controller's own ranges win
    assert space_of("a-user-controller", _Gains) == derive_space(_Gains)
    assert space_of("tsmc", _Gains) == space_for("tsmc")  # a registered space comes before deriving
    with pytest.raises(ConfigError, match="low < high"):
        Knob("k", 2.0, 1.0)


def test_a_point_of_the_space_is_defaults_times_factors_with_inertia_scaling_per_axis():
    space = space_for("pid")
    factors = {k.name: 2.0 for k in space}
    paper, cf = make_gains("pid"), nominal_params("crazyflie").inertia
    j = nominal_params("paper").inertia
    o = overrides_from_factors("pid", space, factors, "crazyflie")
    assert o["kp_position"] == tuple(round_significant(2.0 * v) for v in paper.kp_position)  # m/s^2 per m: every vehicle's
    for got, default, a, b in zip(o["kp_attitude"], paper.kp_attitude, cf, j):
        assert got == pytest.approx(2.0 * default * a / b, rel=5e-7)  # N m/rad: scaled by J_cf / J_paper, 7 digits
    assert overrides_from_factors("pid", space, {k.name: 1.0 for k in space}, "paper")["kd_attitude"] == paper.kd_attitude


def _row(status="ok", esi=(0.1, 0.2, 0.3, 1.0, 1.0, 1.0), iadu=(0.0, 4.0, 8.0, 1.0)):
    keys = ("x", "y", "z", "phi", "theta", "psi")
    return {"status": status, **{f"esi_{k}": v for k, v in zip(keys, esi)}, **{f"iadu_u{i + 1}": v for i, v in enumerate(iadu)}}


def test_objective_weighted_esi_roughness_and_guard_by_hand():
    obj = Objective(roughness_cap=2.0)
    s = score([_row(), _row(esi=(0.3, 0.0, 0.0, 9.0, 9.0, 9.0), iadu=(0.0, 1.0, 1.0, 9.0))], obj, torque_max=(1.0, 2.0, 4.0), durations=(2.0, 4.0))
    # flight 1: ESI 0.6; roughness max(4/(1*2), 8/(2*2), 1/(4*2)) = 2; flight 2: 0.3 and max(1/4, 1/8, 9/16) = 0.5625
    assert s == Score(esi=pytest.approx(0.45), roughness=pytest.approx((2.0 + 0.5625) / 2), failed=0, flights=2, feasible=True)
    failed = score([_row(), _row(status="diverged")], obj, torque_max=(1.0, 2.0, 4.0), durations=(2.0, 2.0))
    assert failed.esi == pytest.approx((0.6 + obj.failed_esi) / 2) and failed.failed == 1 and not failed.feasible
    rough = score([_row(iadu=(0, 10.0, 0, 0))], obj, torque_max=(1.0, 1.0, 1.0), durations=(2.0,))
    assert rough.roughness == 5.0 and not rough.feasible  # over the cap: chattering is not rewarded


def test_pareto_front_is_the_non_dominated_set_of_the_flights_that_did_not_fail():
    def cand(n, esi, rough, failed=0):
        return Candidate(n, {}, {}, Score(esi, rough, failed, 1, failed == 0 and rough <= 2.0))

    cands = (cand(0, 1.0, 1.0), cand(1, 0.5, 3.0), cand(2, 2.0, 0.5), cand(3, 1.5, 1.5), cand(4, 0.1, 0.1, failed=1), cand(5, 0.5, 3.0))
    outcome = StudyOutcome(None, cands, 0.0, 0)  # type: ignore[arg-type]  (the fronts need no configuration)
    assert [c.number for c in outcome.pareto()] == [1, 5, 0, 2]  # 3 is dominated by 0; 4 failed
    assert outcome.best.number == 0  # the feasible one of least ESI (1 and 5 break the guard)


def _tiny(controller="tsmc", **kw) -> StudyConfig:
    cond = dataclasses.replace(training_conditions("paper", samples=1), scenarios=("tuning",), starts=("reference",))
    return StudyConfig(controller, cond, **{"trials": 4, "batch": 2, "startup": 2, "seed": 5, **kw})


class _Interrupting:
    """A serial pool that raises KeyboardInterrupt on its ``after``-th call (Ctrl-C mid-study)."""

    def __init__(self, after: int) -> None:
        self.calls, self.after, self.inner = 0, after, FlightPool("serial")

    def rows(self, jobs):
        self.calls += 1
        if self.calls == self.after:
            raise KeyboardInterrupt
        return self.inner.rows(jobs)


def _numbers(outcome):
    return [(c.factors, c.overrides, c.score) for c in outcome.candidates]


def test_a_study_is_seeded_resumes_exactly_after_an_interrupt_and_refuses_other_settings(tmp_path):
    config = _tiny()
    with FlightPool("serial") as pool:
        whole = run_study(config, tmp_path / "a.db", pool)
    assert len(whole.candidates) == 4 and whole.flights == 4
    assert whole.candidates[0].factors == {k.name: 1.0 for k in config.space}  # candidate 0: the defaults
    with pytest.raises(KeyboardInterrupt):
        run_study(config, tmp_path / "b.db", _Interrupting(after=2))  # the second batch is cut off
    with FlightPool("serial") as pool:
        resumed = run_study(config, tmp_path / "b.db", pool)
    assert resumed.flights == 2  # only the batch cut off
    assert _numbers(resumed) == _numbers(whole)  # the same candidates and scores as uninterrupted
    with pytest.raises(ConfigError, match="other settings"):
        run_study(dataclasses.replace(config, seed=6), tmp_path / "a.db", FlightPool("serial"))
    with FlightPool("serial") as pool:
        other = run_study(dataclasses.replace(config, seed=6), tmp_path / "c.db", pool)
    assert _numbers(other)[1:] != _numbers(whole)[1:]  # the seed matters


@pytest.mark.parametrize("scheduler", ["threads", "local"])
def test_flights_on_threads_or_a_local_dask_cluster_equal_the_serial_ones(scheduler):
    config = _tiny()
    jobs = dataclasses.replace(config.conditions, seed=11, samples=2).jobs("pid")
    serial = FlightPool("serial").rows(jobs)
    with FlightPool(scheduler, n_workers=2) as pool:
        parallel = pool.rows(jobs)

    def comparable(row):  # NaN (no failure time) compares equal to NaN here; wall_s is the one nondeterministic column
        return {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in row.items() if k != "wall_s"}

    assert [r["sample_id"] for r in serial] == [0, 1]
    for a, b in zip(serial, parallel, strict=True):
        assert a["status"] == "ok" and comparable(a) == comparable(b)


def test_tuning_steps_holds_each_of_its_five_points_for_6_s_and_is_no_paper_scenario():
    from quadctl.scenarios import get_scenario

    scen = get_scenario("tuning-steps")
    points = ((0.5, 0.5, 2.0), (2.5, 1.0, 2.0), (1.5, 2.8, 2.6), (0.5, 0.8, 1.6), (2.2, 2.0, 2.2))
    t = np.array([6.0 * k + dt for k in range(5) for dt in (0.0, 3.0, 5.99)])
    ref = scen.reference(t)
    np.testing.assert_array_equal(ref[:, :3], np.repeat(points, 3, axis=0))  # piecewise constant: exact
    steps = [math.dist(a, b) for a, b in zip(points, points[1:])]
    assert 2.06 <= min(steps) and max(steps) <= 2.45 and scen.duration == 32.0  # the docstring's 2.06-2.45 m
    assert np.all(ref[:, 9] == pytest.approx(math.radians(30.0), abs=1e-15))
    for paper in ("1", "2"):  # neither paper scenario's reference at any of these times
        assert not np.allclose(get_scenario(paper).reference(t)[:, :3], ref[:, :3])


def test_a_study_on_threads_is_the_serial_study(tmp_path):
    """One seed, the same candidates and scores whichever scheduler flies them (threads finish out of
    order; the rows come back in job order)."""
    config = dataclasses.replace(_tiny(), trials=4, batch=4)
    with FlightPool("serial") as pool:
        serial = run_study(config, tmp_path / "serial.db", pool)
    with FlightPool("threads", n_workers=2) as pool:
        threads = run_study(config, tmp_path / "threads.db", pool)
    assert _numbers(threads) == _numbers(serial) and len(_numbers(serial)) == 4


def test_threads_pool_moves_to_processes_when_a_flight_keeps_a_python_loop(caplog):
    """A Python-loop flight holds the GIL, so threads would fly one at a time: the pool warns once and
    moves to worker processes, saying why (the rows are the serial ones)."""
    python_loop = dataclasses.replace(_tiny().conditions, plant="newton-euler").jobs("pid")  # no compiled kernel for the plant
    compiled = _tiny().conditions.jobs("pid")
    with FlightPool("threads", n_workers=2) as pool:
        assert pool.rows(compiled) and pool.executor.info["scheduler"] == "threads"  # a compiled flight stays on threads
        with caplog.at_level("WARNING", logger="quadctl"):
            rows = pool.rows(python_loop)
        info = pool.executor.info
    assert info["scheduler"] == "processes" and "holds the GIL" in info["reason"] and "holds the GIL" in caplog.text
    assert rows[0]["status"] == "ok" and rows[0]["esi_x"] == FlightPool("serial").rows(python_loop)[0]["esi_x"]


def test_conditions_fly_every_scenario_from_every_start_on_every_draw():
    train = training_conditions("paper", samples=2)
    assert train.scenarios == ("tuning", "tuning-steps") and train.starts == ("origin", "reference")
    flights = train.flights()
    assert [(f.scenario.name, f.start, f.sample_id) for f in flights] == [
        (s, st, i) for s in ("tuning", "tuning-steps") for st in ("origin", "reference") for i in (0, 1)
    ]
    jobs = train.jobs("pid", gains=make_gains("pid"))
    assert [j[5]["start"] for j in jobs] == [f.start for f in flights] and all(j[5]["gains"] == make_gains("pid") for j in jobs)
    assert "gains" not in train.jobs("pid")[0][5]  # no gains: the vehicle's defaults, as quadctl fly flies
    with pytest.raises(ConfigError, match="starts must be one or more of origin, reference"):
        dataclasses.replace(train, starts=("hover",))
    legacy = {**train.to_dict(), "start": "reference"}
    del legacy["starts"]
    assert type(train).from_dict(legacy).starts == ("reference",)  # a study recorded with one start still loads


def test_the_winner_is_a_gains_file_fly_reads(tmp_path, capsys):
    config = _tiny("pid", mode="multi")
    out = tmp_path / "pid.toml"
    with FlightPool("serial") as pool:
        from quadctl.tuning.report import tune_and_report

        report = tune_and_report(config, tmp_path / "s.db", pool, heldout_samples=1, gains_out=out)
    overrides = load_gains_file(out, "pid", make_gains("pid"))
    assert make_gains("pid", **overrides) == make_gains("pid", **{k: tuple(v) for k, v in report["best"]["overrides"].items()})
    assert set(report["heldout"]) == {"training", "training flights, other draws", "scenario 1", "scenario 2"}
    assert report["heldout"]["training"]["esi"]["mean"] == pytest.approx(report["best"]["score"]["esi"], rel=1e-12)  # re-flown: the same
    assert report["pareto"] and json.loads(out.with_suffix(".json").read_text())["study"] == "pid-paper-multi"
    capsys.readouterr()
    assert main(["fly", "--controller", "pid", "--scenario", "2", "--duration", "3", "--gains", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gains"]["kp_position"] == list(make_gains("pid", **overrides).kp_position)


def test_tune_command_line_checks_its_options_before_any_flight(capsys):
    assert main(["tune", "pid", "--trials", "0", "--scheduler", "serial"]) == 2
    assert "trials must be an integer >= 1" in capsys.readouterr().err
    assert main(["tune", "no-such-controller", "--scheduler", "serial"]) == 2
    assert main(["tune", "pid", "--mode", "multi", "--sampler", "cmaes", "--scheduler", "serial"]) == 2
    assert "CMA-ES is single-objective" in capsys.readouterr().err


def test_heldout_conditions_are_other_draws_and_the_vehicles_paper_scenarios():
    train = training_conditions("crazyflie", samples=2)
    held = heldout_conditions(train, samples=3)
    assert [c.scenarios for c in held.values()] == [("crazyflie-tuning", "crazyflie-tuning-steps"), ("crazyflie-1",), ("crazyflie-2",)]
    assert all(c.seed != train.seed and c.samples == 3 and c.vehicle == "crazyflie" and c.starts == train.starts for c in held.values())
    with pytest.raises(ConfigError, match="held-out seed"):
        heldout_conditions(train, seed=train.seed)


def _experiments():
    sys.path.insert(0, str(ROOT / "experiments"))
    try:
        import tune_studies
    finally:
        sys.path.pop(0)
    return tune_studies


@pytest.mark.parametrize("vehicle", ["paper", "crazyflie"])
@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
def test_shipped_gains_files_equal_the_recorded_studys_output(controller, vehicle):
    """The gains file is what the recorded study (configuration and seed in experiments/) chose."""
    from quadctl.tuning.report import gains_header

    ts = _experiments()
    config = ts.study_config(controller, vehicle, "single")
    result = json.loads(ts.result_path(config).read_text())
    assert result["config"] == json.loads(json.dumps(config.to_dict()))  # the study of the configuration in experiments/
    best = result["best"]
    feasible = [c for c in [best] if c["score"]["feasible"]]
    assert feasible and best["number"] < config.trials
    expected = gains_toml(
        controller, {k: tuple(v) if isinstance(v, list) else v for k, v in best["overrides"].items()}, gains_header(config, best), vehicle=vehicle
    )
    assert ts.gains_path(controller, vehicle).read_text() == expected
    assert make_gains(controller, **load_gains_file(ts.gains_path(controller, vehicle), controller, make_gains(controller)))  # loads and checks


def test_rank_orders_by_failures_then_mean_esi():
    from quadctl.tuning.evaluate import Interval, Summary
    from quadctl.tuning.rank import _ranks

    def s(esi, failed=0):
        iv = Interval(esi, 0.1, 3)
        return Summary("x", "c", 3, failed, iv, iv, {})

    assert _ranks({"a": s(0.5), "b": s(0.1, failed=1), "c": s(0.2)}) == {"c": 1, "a": 2, "b": 3}


def test_interval_is_the_student_t_interval_of_the_mean():
    from quadctl.tuning.evaluate import interval

    iv = interval([1.0, 2.0, 3.0, float("nan")])  # nan: not counted
    assert iv.n == 3 and iv.mean == 2.0 and iv.half_width == pytest.approx(4.302652729749464 / math.sqrt(3), rel=1e-9)  # t(0.975, 2 dof), tables


def test_rank_command_flies_both_ways_from_the_recorded_studies(tmp_path, capsys):
    assert main(["rank", "--vehicle", "crazyflie", "--samples", "1", "--scheduler", "serial", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Scenario crazyflie-1" in out and "Scenario crazyflie-2" in out and (tmp_path / "pareto-crazyflie.png").stat().st_size > 10_000
    rank = json.loads((tmp_path / "rank-crazyflie.json").read_text())["ranking"]
    for scen in ("crazyflie-1", "crazyflie-2"):  # on the Crazyflie the baselines' defaults are their study gains: the two ways agree
        for c in ("pid", "ntsmc", "tsmc", "fgtsmc"):
            assert rank[scen]["today"][c] == rank[scen]["one study"][c]


# -- the paper vehicle's defaults: the grid study of experiments/tune_baselines.py (docs/baselines.md) --

GRID_BASELINES = ("pid", "ntsmc", "tsmc", "fgtsmc")


def _grid():
    sys.path.insert(0, str(ROOT / "experiments"))
    try:
        import tune_baselines
    finally:
        sys.path.pop(0)
    return tune_baselines, json.loads((ROOT / "experiments" / "baseline_gains.json").read_text())


def test_the_recorded_grid_study_is_the_rule_of_the_script():
    tb, recorded = _grid()
    assert recorded["rule"] == {**tb._json(tb.rule()), "caps": recorded["rule"]["caps"]}  # seeds, budget, spreads, guard factor
    assert recorded["spaces"] == tb._json({n: [dataclasses.asdict(k) for k in s.knobs] for n, s in tb.STUDIES.items()})
    for ref, cap in zip(recorded["reference_ndob_afntsm"]["per_vehicle"], recorded["rule"]["caps"], strict=True):  # the guard: 3 x NDOB-AFNTSM's IADU
        assert cap == {u: tb.GUARD_FACTOR * ref["iadu"][u] for u in tb.INPUTS}
    assert list(recorded["baselines"]) == list(GRID_BASELINES)


@pytest.mark.parametrize("name", GRID_BASELINES)
def test_paper_gains_file_is_the_grid_studys_recorded_winner_and_the_dataclass_defaults(name):
    from quadctl.controllers import shipped_gain_overrides
    from quadctl.vehicles import get_vehicle

    tb, recorded = _grid()
    entry = recorded["baselines"][name]
    best, study = entry["best"], tb.STUDIES[name]
    assert best["qualified"] and best["index"] < entry["candidates"] == tb.N_EVAL
    assert entry["overrides"] == tb._json(study.fields(best["knobs"])) and entry["fixed"] == tb._json(study.fixed)  # the winner's knobs -> its fields
    assert entry["gains"] == tb._json(tb._plain(dataclasses.asdict(study.build(best["knobs"]))))
    path = get_vehicle("paper").gains_file(name)
    assert path == ROOT / "quadctl" / "vehicles" / "gains" / "paper" / f"{name}.toml"
    assert path.read_text() == tb.gains_file_text(name, entry)  # the file is the recorded study output
    loaded = shipped_gain_overrides("paper", name)  # what fly() applies for the paper vehicle
    assert sorted(loaded) == sorted(entry["overrides"])
    defaults = make_gains(name)
    for field, value in loaded.items():  # the dataclass defaults are the file's values, exactly
        assert getattr(defaults, field) == tuple(value), f"{name}Gains.{field} default {getattr(defaults, field)} != gains file {value}"
    assert make_gains(name, **loaded) == defaults


def test_ndob_afntsm_has_no_paper_gains_file_it_flies_the_papers_gains():
    from quadctl.controllers import shipped_gain_overrides
    from quadctl.vehicles import get_vehicle

    assert get_vehicle("paper").gains_file("ndob-afntsm") is None and shipped_gain_overrides("paper", "ndob-afntsm") == {}


@pytest.mark.flight  # the tier rule cannot see it (docs/testing.md)
def test_a_recorded_grid_winner_flies_its_recorded_cost_bitwise():
    """FGTSMC's winner re-flown on the study's two tuning vehicles: the whole recorded row, bit for bit."""
    tb, recorded = _grid()
    best = recorded["baselines"]["fgtsmc"]["best"]
    ctx = {"seeds": tuple(recorded["rule"]["tuning_seeds"]), "caps": recorded["rule"]["caps"]}
    row = tb.evaluate("fgtsmc", [best["knobs"]], best["index"], ctx, 1)[0]
    assert row["cost"] == best["cost"] and tb._json(row) == best


@pytest.mark.flight  # the tier rule cannot see it (docs/testing.md)
def test_a_partial_grid_rerun_refuses_a_record_of_another_rule(tmp_path, monkeypatch, capsys):
    tb, recorded = _grid()
    recorded["rule"]["guard_factor"] = 2.0
    out = tmp_path / "baseline_gains.json"
    out.write_text(json.dumps(recorded))
    monkeypatch.setattr(
        sys, "argv", ["tune_baselines.py", "--only", "tsmc", "--out", str(out), "--gains-dir", str(tmp_path), "--log", str(tmp_path / "log.json")]
    )
    with pytest.raises(SystemExit, match="was written with another rule.*rerun every baseline"):
        tb.main()
    assert not (tmp_path / "tsmc.toml").exists() and json.loads(out.read_text()) == recorded  # nothing flown past the reference, nothing written


def test_penalised_esi_is_the_guard_as_a_graded_penalty_by_hand():
    from quadctl.tuning.objective import penalised

    obj = Objective(roughness_cap=2.0, failed_esi=1000.0)
    assert penalised(Score(0.3, 1.9, 0, 2, True), obj) == 0.3  # feasible: its ESI
    assert penalised(Score(0.3, 2.0, 0, 2, True), obj) == 0.3  # on the cap: still feasible
    assert penalised(Score(0.3, 2.02, 0, 2, False), obj) == pytest.approx(0.3 + 1000.0 * 0.01, rel=1e-12)  # 1 % over: +10
    assert penalised(Score(0.3, 3.0, 0, 2, False), obj) > penalised(Score(0.3, 2.5, 0, 2, False), obj)  # graded: back toward the cap
    assert penalised(Score(1000.0, math.inf, 2, 2, False), obj) == 1000.0  # every flight failed: failed_esi


def test_cmaes_is_told_the_penalised_esi_and_tpe_the_esi_with_constraints(tmp_path):
    pytest.importorskip("cmaes")
    import optuna

    from quadctl.tuning.objective import penalised
    from quadctl.tuning.study import open_study

    for sampler in ("cmaes", "tpe"):
        config = _tiny(sampler=sampler, objective=Objective(roughness_cap=0.05))  # below every candidate's roughness: all infeasible
        with FlightPool("serial") as pool:
            outcome = run_study(config, tmp_path / f"{sampler}.db", pool)
        trials = {t.number: t for t in open_study(config, tmp_path / f"{sampler}.db").get_trials(states=(optuna.trial.TrialState.COMPLETE,))}
        assert len(outcome.candidates) == 4 and outcome.best is None  # the guard still chooses: no feasible winner
        for c in outcome.candidates:
            assert c.score.roughness > 0.05 and not c.score.feasible
            told = trials[c.number].value
            if sampler == "cmaes":
                assert told == penalised(c.score, config.objective) and told > c.score.esi + 1000.0 * (c.score.roughness / 0.05 - 1.0) * 0.999
            else:
                assert told == c.score.esi and trials[c.number].constraints["roughness_over_cap"] > 0.0


def test_rank_finds_the_checkouts_studies_from_any_folder_and_says_which_option_is_missing(tmp_path, monkeypatch, capsys):
    from quadctl.tuning import rank

    monkeypatch.chdir(tmp_path)  # outside the checkout: the default does not depend on the working folder
    assert rank.studies_dir("crazyflie") == ROOT / "experiments" / "studies" / "crazyflie"
    assert rank.studies_dir("paper", tmp_path) == tmp_path
    assert main(["rank", "--studies", str(tmp_path / "nowhere"), "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert "--studies must be a folder" in err and "nowhere" in err and len(err.strip().splitlines()) == 1
    monkeypatch.setattr(rank, "CHECKOUT_STUDIES", tmp_path / "installed" / "experiments" / "studies")  # as from a wheel: no experiments/
    assert main(["rank", "--vehicle", "paper", "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert "--studies not given" in err and "give --studies DIR" in err and len(err.strip().splitlines()) == 1
    assert main(["rank", "--vehicle", "nosuch", "--scheduler", "serial"]) == 2 and "unknown vehicle 'nosuch'" in capsys.readouterr().err
