"""One study: a controller's gains tuned by Optuna on stated training conditions, stored in SQLite.

Candidate 0 is the centre of the space (the controller's defaults, scaled to the vehicle), so a
study never reports worse than the defaults on its own flights. The loop asks a batch of ``batch`` candidates, flies every candidate on every training flight in
parallel (:class:`quadctl.tuning.flights.FlightPool`), and tells the scores in trial order. The
sampler of batch ``b`` is seeded by ``(seed, b)`` and sees only the stored history, so a study
interrupted and resumed from its SQLite file asks exactly the candidates it would have asked
uninterrupted (the batch cut off is flown again first); the same seed gives the same study, serial or
parallel. The budget is ``trials`` candidates x the conditions' flights, the same for every controller.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import time as wallclock
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from quadctl.bounds import check_flights
from quadctl.errors import ConfigError, require
from quadctl.tuning.conditions import Conditions
from quadctl.tuning.objective import Objective, Score, penalised, score
from quadctl.tuning.space import Knob, SearchSpace, overrides_from_factors, space_for

MODES = ("single", "multi")
SAMPLERS = ("tpe", "cmaes")


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    controller: str
    conditions: Conditions
    objective: Objective = Objective()
    mode: str = "single"  # "single": ESI with the roughness guard (TPE: a constraint; CMA-ES: a penalty); "multi": (ESI, roughness)
    sampler: str = "tpe"
    trials: int = 48
    batch: int = 8
    startup: int = 12  # random candidates before the model-based ones (TPE)
    seed: int = 0
    space: SearchSpace | None = None  # None: space_for(controller)

    def __post_init__(self) -> None:
        require(self.mode in MODES, "mode", " or ".join(MODES), self.mode)
        require(self.sampler in SAMPLERS, "sampler", " or ".join(SAMPLERS), self.sampler)
        require(not (self.sampler == "cmaes" and self.mode == "multi"), "sampler", "tpe for a multi-objective study (CMA-ES is single-objective)", self.sampler)
        for name in ("trials", "batch", "seed"):
            v = getattr(self, name)
            require(isinstance(v, int) and v >= (0 if name == "seed" else 1), name, "an integer >= 1" if name != "seed" else "an integer >= 0", v)
        require(isinstance(self.startup, int) and self.startup >= 0, "startup", "an integer >= 0", self.startup)
        c = self.conditions
        per = len(c.scenarios) * len(c.starts) * c.samples
        check_flights(self.trials * per, "trials", self.trials, per, f"{per} flights a candidate")
        if self.space is None:
            object.__setattr__(self, "space", space_for(self.controller))

    @property
    def name(self) -> str:
        return f"{self.controller}-{self.conditions.vehicle}-{self.mode}"

    @property
    def flights_per_trial(self) -> int:
        """Flights per candidate: every scenario from every start on every draw (Conditions.flights)."""
        c = self.conditions
        return len(c.scenarios) * len(c.starts) * c.samples

    def to_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller, "conditions": self.conditions.to_dict(), "objective": self.objective.to_dict(),
            "mode": self.mode, "sampler": self.sampler, "trials": self.trials, "batch": self.batch, "startup": self.startup,
            "seed": self.seed, "space": [dataclasses.asdict(k) for k in self.space],
        }  # fmt: skip

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StudyConfig:
        d = dict(d)
        d["conditions"] = Conditions.from_dict(d["conditions"])
        d["objective"] = Objective(**{**d["objective"], "weights": tuple(d["objective"]["weights"])})
        d["space"] = tuple(Knob(**k) for k in d["space"])
        return cls(**d)


@dataclasses.dataclass(frozen=True)
class Candidate:
    number: int
    factors: dict[str, float]
    overrides: dict[str, Any]
    score: Score


@dataclasses.dataclass(frozen=True)
class StudyOutcome:
    config: StudyConfig
    candidates: tuple[Candidate, ...]
    wall_s: float  # this call's wall time (flights of an earlier, interrupted call not included)
    flights: int  # flown by this call

    @property
    def best(self) -> Candidate | None:
        """The feasible candidate of least ESI (ties: the earlier); None if none is feasible."""
        ok = [c for c in self.candidates if c.score.feasible]
        return min(ok, key=lambda c: (c.score.esi, c.number)) if ok else None

    def pareto(self) -> list[Candidate]:
        """The non-dominated candidates in (ESI, roughness) among those with no failed flight."""
        pts = [c for c in self.candidates if c.score.failed == 0]
        front = [c for c in pts if not any(_dominates(o.score, c.score) for o in pts if o is not c)]
        return sorted(front, key=lambda c: (c.score.esi, c.score.roughness, c.number))


def _dominates(a: Score, b: Score) -> bool:
    return a.esi <= b.esi and a.roughness <= b.roughness and (a.esi < b.esi or a.roughness < b.roughness)


#: The first bytes of every SQLite database file (an empty file is a new database too).
SQLITE_HEADER = b"SQLite format 3\x00"


def check_storage(path: str | Path, option: str = "--storage") -> Path:
    """Refuse, before any flight, a study storage that cannot hold a study: an empty path, a directory,
    a device or FIFO, a file that is not an SQLite database, a read-only file or folder, a full device.
    A symbolic link is used through (the database it leads to). Returns the path."""
    import os

    from quadctl.atomic import check_output, written_path

    p = check_output(path, option, need_bytes=4 * 2**20)  # a regular file or absent, its folder writable
    real = written_path(p)
    if real.exists():
        if not os.access(real, os.R_OK | os.W_OK):
            raise ConfigError(f"{option} {str(p)!r} cannot be written (read-only file); name a study file you may write")
        try:
            with open(real, "rb") as fh:
                head = fh.read(len(SQLITE_HEADER))
        except OSError as exc:
            raise ConfigError(f"{option} {str(p)!r} cannot be read: {exc.strerror or exc}") from None
        if head and head != SQLITE_HEADER:
            raise ConfigError(
                f"{option} {str(p)!r} is not an SQLite database (it starts with {head[:8]!r}); name a study file of quadctl tune (nothing was changed)"
            )
        if head:
            tables = _tables(real, option, p)
            if tables and not {"studies", "alembic_version"} <= tables:
                shown = ", ".join(sorted(tables)[:4])
                raise ConfigError(f"{option} {str(p)!r} is an SQLite database of something else (tables {shown}), not an Optuna study; "
                                  "name another --storage (nothing was changed)")  # fmt: skip
    return p


def _tables(real: Path, option: str, given: Path) -> set[str]:
    """The table names of the SQLite file ``real``, opened read-only (its name quoted, never parsed)."""
    import sqlite3
    from urllib.parse import quote

    try:
        con = sqlite3.connect(f"file:{quote(str(real.resolve()))}?mode=ro", uri=True, timeout=10.0)
        try:
            return {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise ConfigError(
            f"{option} {str(given)!r} cannot be read as an SQLite database ({type(exc).__name__}: {exc}); name another --storage, or move this file away"
        ) from None


def open_storage(path: str | Path):
    """The Optuna storage of the SQLite file ``path``, used as a path: its name is never parsed as a URL
    (``p%41.db`` is the file ``p%41.db``); SQLite opens the file itself."""
    import sqlite3

    from optuna.storages import RDBStorage

    from quadctl.atomic import written_path

    real = str(written_path(Path(path)).resolve())
    return RDBStorage("sqlite://", engine_kwargs={"creator": lambda: sqlite3.connect(real, timeout=10.0)})


def study_lock(path: str | Path, option: str = "--storage"):
    """Held while a study is opened and run: a second tune on the same storage is refused in one line
    instead of marking the first one's running trials failed."""
    from quadctl.atomic import exclusive_lock, written_path

    real = written_path(Path(path))
    return exclusive_lock(real.with_name(real.name + ".lock"), f"{option} {str(path)!r} is in use by another tune",
                          "wait for it or use another --storage")  # fmt: skip


def _storage_error(path: str | Path, exc: BaseException) -> ConfigError:
    reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    reason = reason.split("[SQL:")[0].strip()
    return ConfigError(f"--storage {str(path)!r} cannot be opened as an Optuna study ({type(exc).__name__}: {reason[:200]}); "
                       "name another --storage, or move this file away")  # fmt: skip


def _distributions(space: SearchSpace) -> dict[str, Any]:
    from optuna.distributions import FloatDistribution

    return {k.name: FloatDistribution(k.low, k.high, log=True) for k in space}


def _sampler(config: StudyConfig, batch_index: int):
    import optuna

    seed = (config.seed * 1_000_003 + batch_index) % 2**32
    if config.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=config.startup)
    # the guard reaches TPE as the trials' constraints (Trial.set_constraint, below); CMA-ES takes none
    # and is told the penalised ESI instead (told_values)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=config.startup, multivariate=True, constant_liar=True)


def open_study(config: StudyConfig, storage: str | Path):
    """The study of ``config`` in the SQLite file ``storage`` (created, or loaded when it holds this
    study with the same configuration; a study of the same name with other settings is refused)."""
    import optuna

    import sqlite3

    import sqlalchemy.exc

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    check_storage(storage)
    directions = ["minimize"] if config.mode == "single" else ["minimize", "minimize"]
    try:
        study = optuna.create_study(storage=open_storage(storage), study_name=config.name, directions=directions, load_if_exists=True,
                                    sampler=_sampler(config, 0))  # fmt: skip
        stored = study.user_attrs.get("config")
    except (sqlalchemy.exc.SQLAlchemyError, sqlite3.Error, RuntimeError, ValueError, KeyError) as exc:  # corrupt, locked, another schema
        raise _storage_error(storage, exc) from None
    wanted = json.loads(json.dumps(config.to_dict()))
    if stored is None:
        study.set_user_attr("config", wanted)
        study.enqueue_trial({k.name: 1.0 for k in config.space})  # candidate 0: the centre (the defaults, scaled to the vehicle)
    elif stored != wanted:
        changed = sorted(k for k in wanted if stored.get(k) != wanted[k])
        raise ConfigError(f"{storage}: study {config.name!r} was run with other settings ({', '.join(changed)}); use another --storage or the same settings")
    return study


def run_study(config: StudyConfig, storage: str | Path, pool, *, progress: Callable[[int, int], None] | None = None) -> StudyOutcome:
    """Run (or resume) the study to ``config.trials`` candidates on ``pool``; return every candidate."""

    with study_lock(storage):
        study = open_study(config, storage)
        dists = _distributions(config.space)
        began, flown = wallclock.perf_counter(), 0
        _restore_cut_off_batch(config, study)
        while (n := _completed(study)) < config.trials:
            study.sampler = _sampler(config, n // config.batch)
            with _signals_deferred():  # a batch is asked whole or not at all: Ctrl-C lands before or after
                asked = [study.ask(dists) for _ in range(_batch_size(config, n))]
            flown += _evaluate(config, study, asked, pool)
            if progress is not None:
                progress(n + len(asked), config.trials)
        return StudyOutcome(config, tuple(candidates(config, study)), wallclock.perf_counter() - began, flown)


def _batch_size(config: StudyConfig, completed: int) -> int:
    return min(config.batch - completed % config.batch, config.trials - completed)


def _restore_cut_off_batch(config: StudyConfig, study) -> None:
    """The batch an interrupt cut off (its trials still RUNNING) goes out of the history. When it was
    asked whole (every trial of the batch, each with every parameter) its candidates are flown again
    first, with their values; a batch cut off while it was being asked (a kill mid-ask: a trial with
    some of its parameters) is discarded and asked again from the batch's seeded sampler, which sees the
    same history, so the resumed study asks what the uninterrupted one asked. An enqueued candidate
    (candidate 0, the centre) is enqueued again either way."""
    from optuna.trial import TrialState

    running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    if not running:
        return
    names = {k.name for k in config.space}
    whole = len(running) == _batch_size(config, _completed(study)) and all(set(t.params) == names for t in running)
    for t in running:
        study.tell(t.number, state=TrialState.FAIL)
        fixed = t.system_attrs.get("fixed_params")
        if whole or fixed is not None:
            study.enqueue_trial(dict(t.params) if whole else dict(fixed))


@contextlib.contextmanager
def _signals_deferred():
    """SIGINT and SIGTERM held back (in the main thread) until the block is over, then delivered as
    they came, to whatever handles them outside."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(caught):
            signal.raise_signal(sig)


def _completed(study) -> int:
    from optuna.trial import TrialState

    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


def _evaluate(config: StudyConfig, study, trials: list, pool) -> int:
    """Fly every trial's candidate on every training flight, in one parallel batch; tell in order."""
    from quadctl.controllers import make_gains
    from quadctl.runner import nominal_params

    cond = config.conditions
    flights = cond.flights()
    jobs, built = [], []
    for trial in trials:
        overrides = overrides_from_factors(config.controller, config.space, trial.params, cond.vehicle)
        try:
            gains = make_gains(config.controller, **overrides)
        except ConfigError:  # the point breaks the gains' own checks: infeasible, no flights
            gains = None
        built.append((trial, overrides, gains))
        if gains is not None:
            jobs += cond.jobs(config.controller, gains)
    rows = pool.rows(jobs)
    torque_max = nominal_params(cond.vehicle).limits.torque_max
    durations = [f.scenario.duration for f in flights]
    at = 0
    for trial, overrides, gains in built:
        if gains is None:
            s = Score(esi=config.objective.failed_esi, roughness=math.inf, failed=len(flights), flights=len(flights), feasible=False)
        else:
            s = score(rows[at : at + len(flights)], config.objective, torque_max=torque_max, durations=durations)
            at += len(flights)
        trial.set_user_attr("score", _finite(s.to_dict()))
        trial.set_user_attr("overrides", _plain(overrides))
        if config.mode == "single":  # feasible when every value is <= 0 (stored for inspection whatever the sampler)
            trial.set_constraint("failed_flights", float(s.failed))
            trial.set_constraint("roughness_over_cap", _big(s.roughness - config.objective.roughness_cap))
        with warnings.catch_warnings():  # CMA-ES is told the guard as a penalty (told_values); the constraints are stored for inspection
            warnings.filterwarnings("ignore", message="Constraints have been set, but CmaEsSampler will not use them")
            study.tell(trial, told_values(config, s))
    return len(jobs)


def told_values(config: StudyConfig, s: Score) -> list[float]:
    """What the sampler is told: single mode the ESI (TPE: the guard is the trial's constraints) or, for
    CMA-ES, which takes no constraints, the ESI with the guard as a penalty
    (:func:`quadctl.tuning.objective.penalised`); multi mode (ESI, roughness)."""
    if config.mode == "multi":
        return [s.esi, _big(s.roughness)]
    return [_big(penalised(s, config.objective)) if config.sampler == "cmaes" else s.esi]


def candidates(config: StudyConfig, study) -> list[Candidate]:
    from optuna.trial import TrialState

    out = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        d = t.user_attrs["score"]
        s = Score(
            esi=d["esi"], roughness=math.inf if d["roughness"] is None else d["roughness"], failed=d["failed"], flights=d["flights"], feasible=d["feasible"]
        )
        out.append(Candidate(t.number, dict(t.params), {k: tuple(v) if isinstance(v, list) else v for k, v in t.user_attrs["overrides"].items()}, s))
    return sorted(out, key=lambda c: c.number)


def load_outcome(config: StudyConfig, storage: str | Path) -> StudyOutcome:
    """The candidates of a stored study (for inspection: ``quadctl tune ... --report``)."""
    with study_lock(storage):
        return StudyOutcome(config, tuple(candidates(config, open_study(config, storage))), 0.0, 0)


def _big(x: float) -> float:  # Optuna stores finite floats only
    return x if math.isfinite(x) else 1e300


def _finite(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
