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

import dataclasses
import json
import math
import time as wallclock
from collections.abc import Callable
from pathlib import Path
from typing import Any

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
        if self.space is None:
            object.__setattr__(self, "space", space_for(self.controller))

    @property
    def name(self) -> str:
        return f"{self.controller}-{self.conditions.vehicle}-{self.mode}"

    @property
    def flights_per_trial(self) -> int:
        return len(self.conditions.scenarios) * self.conditions.samples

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


def storage_url(path: str | Path) -> str:
    return f"sqlite:///{Path(path).resolve()}"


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

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    directions = ["minimize"] if config.mode == "single" else ["minimize", "minimize"]
    study = optuna.create_study(storage=storage_url(storage), study_name=config.name, directions=directions, load_if_exists=True,
                                sampler=_sampler(config, 0))  # fmt: skip
    stored = study.user_attrs.get("config")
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
    from optuna.trial import TrialState

    study = open_study(config, storage)
    dists = _distributions(config.space)
    began, flown = wallclock.perf_counter(), 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):  # the batch an interrupt cut off:
        study.tell(t.number, state=TrialState.FAIL)  # out of the history, and asked again first, with its values
        study.enqueue_trial(t.params)
    while (n := _completed(study)) < config.trials:
        study.sampler = _sampler(config, n // config.batch)
        asked = [study.ask(dists) for _ in range(min(config.batch - n % config.batch, config.trials - n))]
        flown += _evaluate(config, study, asked, pool)
        if progress is not None:
            progress(n + len(asked), config.trials)
    return StudyOutcome(config, tuple(candidates(config, study)), wallclock.perf_counter() - began, flown)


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
        s = Score(esi=d["esi"], roughness=math.inf if d["roughness"] is None else d["roughness"], failed=d["failed"], flights=d["flights"], feasible=d["feasible"])
        out.append(Candidate(t.number, dict(t.params), {k: tuple(v) if isinstance(v, list) else v for k, v in t.user_attrs["overrides"].items()}, s))
    return sorted(out, key=lambda c: c.number)


def load_outcome(config: StudyConfig, storage: str | Path) -> StudyOutcome:
    """The candidates of a stored study (for inspection: ``quadctl tune ... --report``)."""
    return StudyOutcome(config, tuple(candidates(config, open_study(config, storage))), 0.0, 0)


def _big(x: float) -> float:  # Optuna stores finite floats only
    return x if math.isfinite(x) else 1e300


def _finite(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
