"""tune's outputs and study storage keep fly's promises (quadctl.atomic, quadctl.tuning.study): checked
before any flight, written atomically with fly's file mode, never a device, FIFO or another output
replaced; the storage used as a path, one line for a storage that cannot hold a study, one tune per
storage; a study resumed after an interrupt at any point equals the uninterrupted one.

The flights are replaced by :class:`FakeFlights` (rows computed from the candidate's gains alone): these
tests are about files and the study's bookkeeping, and run in seconds."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import signal
import sqlite3
import stat

import pytest

from quadctl.cli import main
from quadctl.metrics import ESI_STATES
from quadctl.tuning import flights as tuning_flights
from quadctl.tuning.conditions import training_conditions
from quadctl.tuning.study import StudyConfig, run_study

TUNE = ["tune", "pid", "--trials", "2", "--batch", "2", "--startup", "1", "--samples", "1", "--heldout-samples", "0", "--scheduler", "serial"]


def fake_row(job) -> dict:
    """A row of flight_row's shape whose numbers are a fixed function of the flight's gains and draw."""
    controller, scenario, _, seed, sample_id, options = job
    h = hashlib.sha256(repr((options.get("gains"), options.get("start"), scenario.name, seed, sample_id)).encode()).digest()
    u = [b / 255.0 for b in h]
    row = {"status": "ok", "controller": controller, "sample_id": sample_id}
    row.update({f"esi_{s}": 0.01 + u[i] for i, s in enumerate(ESI_STATES)})
    row.update({f"iadu_{c}": 0.001 * u[10 + i] for i, c in enumerate(("u2", "u3", "u4"))})
    return row


class FakeFlights:
    """Stands in for FlightPool.rows; counts the flights asked for."""

    def __init__(self) -> None:
        self.flown = 0

    def rows(self, jobs):
        self.flown += len(jobs)
        return [fake_row(j) for j in jobs]


@pytest.fixture
def fake(monkeypatch):
    flights = FakeFlights()
    monkeypatch.setattr(tuning_flights.FlightPool, "rows", lambda self, jobs: flights.rows(jobs))
    return flights


def one_line(argv, capsys) -> str:
    capsys.readouterr()
    code = main(argv)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and not ln.startswith("quadctl: compiling")]
    assert code == 2 and len(err) == 1 and err[0].startswith("quadctl: error: "), (code, err)
    return err[0]


def tune(tmp_path, *extra) -> list[str]:
    return [*TUNE, "--storage", str(tmp_path / "s.db"), "--out", str(tmp_path / "g.toml"), *extra]


def test_tune_writes_its_gains_report_and_study_with_flys_mode(tmp_path, fake, capsys):
    old = os.umask(0o022)
    try:
        assert main(tune(tmp_path)) == 0
    finally:
        os.umask(old)
    assert fake.flown == 2 * 4  # 2 candidates x 2 scenarios x 2 starts x 1 draw
    for name in ("g.toml", "g.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name  # as fly's --save with umask 022
    assert 'controller = "pid"' in (tmp_path / "g.toml").read_text()


def test_tune_out_on_a_device_node_is_refused(tmp_path, fake, capsys):
    node = tmp_path / "null"
    os.mknod(node, 0o600 | stat.S_IFCHR, os.makedev(1, 3))
    line = one_line(tune(tmp_path)[:-2] + ["--out", str(node)], capsys)
    assert "--out" in line and "character device" in line
    assert stat.S_ISCHR(os.lstat(node).st_mode) and not (tmp_path / "null.json").exists() and fake.flown == 0


def test_tune_out_on_a_fifo_is_refused(tmp_path, fake, capsys):
    fifo = tmp_path / "g.toml"
    os.mkfifo(fifo)
    line = one_line(tune(tmp_path), capsys)
    assert "--out" in line and "FIFO" in line
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and fake.flown == 0


def test_tune_out_through_a_link_to_a_device_is_refused(tmp_path, fake, capsys):
    node = tmp_path / "null"
    os.mknod(node, 0o600 | stat.S_IFCHR, os.makedev(1, 3))
    (tmp_path / "g.toml").symlink_to(node)
    line = one_line(tune(tmp_path), capsys)
    assert "a link to" in line and "character device" in line
    assert (tmp_path / "g.toml").is_symlink() and stat.S_ISCHR(os.lstat(node).st_mode)


def test_tune_out_through_a_symbolic_link_writes_the_file_it_leads_to(tmp_path, fake, capsys):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "gains.toml"
    target.write_text("old\n")
    (tmp_path / "g.toml").symlink_to(target)
    assert main(tune(tmp_path)) == 0
    assert (tmp_path / "g.toml").is_symlink() and os.readlink(tmp_path / "g.toml") == str(target)  # the link stays
    assert 'controller = "pid"' in target.read_text()  # the file it leads to was replaced
    assert [p.name for p in (tmp_path / "real").iterdir()] == ["gains.toml"]  # no temporary file left


def test_tune_storage_and_out_on_one_file_are_refused(tmp_path, fake, capsys):
    assert main(tune(tmp_path)) == 0
    db = (tmp_path / "s.db").read_bytes()
    line = one_line([*TUNE, "--storage", str(tmp_path / "s.db"), "--out", str(tmp_path / "s.db")], capsys)
    assert "--out" in line and "same file as --storage" in line
    (tmp_path / "hard.db").hardlink_to(tmp_path / "s.db")
    assert "same file as --storage" in one_line([*TUNE, "--storage", str(tmp_path / "s.db"), "--out", str(tmp_path / "hard.db")], capsys)
    assert (tmp_path / "s.db").read_bytes() == db


def test_tune_out_json_would_overwrite_its_gains_file_and_is_refused(tmp_path, fake, capsys):
    line = one_line(tune(tmp_path)[:-2] + ["--out", str(tmp_path / "g.json")], capsys)
    assert "--out" in line and "would be one file" in line and not (tmp_path / "g.json").exists() and fake.flown == 0


def test_tune_out_report_on_the_storage_is_refused(tmp_path, fake, capsys):
    line = one_line([*TUNE, "--storage", str(tmp_path / "g.json"), "--out", str(tmp_path / "g.toml")], capsys)
    assert "same file as --storage" in line


def test_tune_out_unwritable_is_refused_before_any_flight(tmp_path, fake, capsys):
    (tmp_path / "a_file").write_text("x")
    line = one_line(tune(tmp_path)[:-2] + ["--out", str(tmp_path / "a_file" / "g.toml")], capsys)
    assert "--out" in line and "which is a file" in line and fake.flown == 0


def test_tune_out_name_longer_than_the_file_system_allows_is_refused_before_any_flight(tmp_path, fake, capsys):
    line = one_line(tune(tmp_path)[:-2] + ["--out", str(tmp_path / ("g" * 300 + ".toml"))], capsys)
    assert "longer than its file system allows" in line and fake.flown == 0


def test_tune_storage_path_is_a_path_not_a_url(tmp_path, fake, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*TUNE, "--storage", "p%41.db", "--out", "g.toml"]) == 0
    assert (tmp_path / "p%41.db").is_file() and not (tmp_path / "pA.db").exists()
    assert (tmp_path / "p%41.db").read_bytes().startswith(b"SQLite format 3\x00")


def _other_schema(path):
    con = sqlite3.connect(path)
    con.execute("UPDATE alembic_version SET version_num = 'v0.0.0.from-another-optuna'")
    con.commit()
    con.close()


@pytest.mark.parametrize("case", ["corrupt", "directory", "empty path", "another schema", "a table of something else"])
def test_tune_storage_that_cannot_hold_a_study_is_one_line(case, tmp_path, fake, capsys):
    storage = tmp_path / "s.db"
    if case == "corrupt":
        storage.write_bytes(b"this is no database\n" * 10)
    elif case == "directory":
        storage.mkdir()
    elif case in ("another schema", "a table of something else"):
        assert main(tune(tmp_path)) == 0
        if case == "another schema":
            _other_schema(storage)
    if case == "a table of something else":
        storage.unlink()
        con = sqlite3.connect(storage)
        con.execute("CREATE TABLE notes (text TEXT)")
        con.commit()
        con.close()
    fake.flown = 0
    before = storage.read_bytes() if storage.is_file() else None
    argv = [*TUNE, "--storage", "" if case == "empty path" else str(storage), "--out", str(tmp_path / "g2.toml")]
    line = one_line(argv, capsys)
    assert "--storage" in line and fake.flown == 0, line
    if before is not None:
        assert storage.read_bytes() == before


def test_two_tunes_on_one_storage_are_refused_by_its_lock(tmp_path, fake, capsys):
    from quadctl.tuning.study import study_lock

    with study_lock(tmp_path / "s.db"):  # a tune running on it
        line = one_line(tune(tmp_path), capsys)
    assert f"in use by another tune (pid {os.getpid()})" in line and fake.flown == 0
    assert main(tune(tmp_path)) == 0  # released: the next tune runs


def test_gains_header_counts_every_flight_of_a_candidate(tmp_path, fake, capsys):
    assert main(tune(tmp_path)) == 0
    header = [ln for ln in (tmp_path / "g.toml").read_text().splitlines() if ln.startswith("# candidate")]
    cond = training_conditions("paper", samples=1)
    assert len(cond.flights()) == 4 and header and " of 2 x 4 flights:" in header[0], header


def test_tune_plant_nosuch_is_refused_before_any_flight(tmp_path, fake, capsys):
    line = one_line(tune(tmp_path, "--plant", "nosuch"), capsys)
    assert "plant" in line and "nosuch" in line and fake.flown == 0


def test_tune_gains_of_another_vehicle_are_refused_by_fly(tmp_path, fake, capsys):
    assert main(tune(tmp_path)) == 0  # tuned for the paper vehicle
    line = one_line(["fly", "--controller", "pid", "--vehicle", "crazyflie", "--duration", "3", "--gains", str(tmp_path / "g.toml")], capsys)
    assert "--gains" in line and "paper" in line and "crazyflie" in line


# --- a resumed study equals the uninterrupted one -------------------------------------------------------
def _config(**kw) -> StudyConfig:
    cond = dataclasses.replace(training_conditions("paper", samples=1), scenarios=("tuning",), starts=("reference",))
    return StudyConfig("tsmc", cond, **{"trials": 6, "batch": 3, "startup": 2, "seed": 5, **kw})


def _candidates(outcome):
    return [(c.factors, c.overrides, c.score) for c in outcome.candidates]


def _cut_while_drawing(monkeypatch, *, trial: int, after_params: int, how: str) -> None:
    """Interrupt study.ask in the middle of drawing candidate ``trial`` (after ``after_params`` of its
    parameters): by an exception (a kill: the trial is left with some parameters), or by a real SIGINT."""
    import optuna

    real = optuna.trial.Trial._suggest
    state = {"done": False}

    def suggest(self, name, distribution):
        if not state["done"] and self.number == trial and len(self.params) == after_params:
            state["done"] = True
            if how == "exception":
                raise KeyboardInterrupt
            os.kill(os.getpid(), signal.SIGINT)
        return real(self, name, distribution)

    monkeypatch.setattr(optuna.trial.Trial, "_suggest", suggest)


@pytest.mark.parametrize("how", ["exception", "sigint"])
@pytest.mark.parametrize("trial", [1, 4])  # in the first batch (after the enqueued centre) and in the second
def test_a_resumed_tune_cut_off_while_a_candidate_is_drawn_equals_the_uninterrupted_one(how, trial, tmp_path, monkeypatch):
    config = _config()
    whole = run_study(config, tmp_path / "whole.db", FakeFlights())
    with monkeypatch.context() as m:
        _cut_while_drawing(m, trial=trial, after_params=2, how=how)
        with pytest.raises(KeyboardInterrupt):
            run_study(config, tmp_path / "cut.db", FakeFlights())
    resumed = run_study(config, tmp_path / "cut.db", FakeFlights())
    assert len(resumed.candidates) == config.trials
    assert _candidates(resumed) == _candidates(whole)
    assert resumed.best.factors == whole.best.factors


def test_a_sigint_while_a_batch_is_asked_is_delivered_once_the_batch_is_whole(tmp_path, monkeypatch):
    import optuna

    config = _config()
    _cut_while_drawing(monkeypatch, trial=1, after_params=2, how="sigint")
    with pytest.raises(KeyboardInterrupt):
        run_study(config, tmp_path / "cut.db", FakeFlights())
    study = optuna.load_study(study_name=config.name, storage=f"sqlite:///{tmp_path / 'cut.db'}")
    running = study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
    assert len(running) == config.batch and all(len(t.params) == len(config.space) for t in running)  # asked whole


@pytest.mark.parametrize("option, value, message", [
    ("--trials", "1000000000000", "trials must be <= 500,000 here (4 flights a candidate): at most 2,000,000 flights in one run, got 1000000000000"),
    ("--samples", "1000000000000", "samples must be <= 500,000 here (4 flights a draw: scenarios x starts): at most 2,000,000 flights"),
    ("--heldout-samples", "1000000000000", "--heldout-samples must be <= 500,000 here (4 flights a draw: scenarios x starts)"),
])  # fmt: skip
def test_tune_flight_counts_beyond_max_flights_are_one_line_before_the_study(option, value, message, tmp_path, fake, capsys):
    """Unbounded, --trials 1e12 would fly until killed: every count of flights is bounded as a sweep's
    (MAX_FLIGHTS), before the storage is made."""
    argv = tune(tmp_path)
    argv[argv.index(option) + 1] = value
    assert message in one_line(argv, capsys)
    assert fake.flown == 0 and list(tmp_path.iterdir()) == []


def test_rank_samples_beyond_max_flights_are_one_line_before_any_flight(tmp_path, fake, capsys):
    line = one_line(["rank", "--samples", "1000000000", "--scheduler", "serial", "--out", str(tmp_path / "rank")], capsys)
    assert "samples must be <= 500,000 here (4 flights a draw: scenarios x starts): at most 2,000,000 flights in one run" in line
    assert fake.flown == 0 and list(tmp_path.iterdir()) == []
