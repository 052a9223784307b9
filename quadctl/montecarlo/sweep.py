"""Fly (controller, sample id) pairs on the executor (:mod:`quadctl.executor`: threads of this process
by default, compiled flights releasing the GIL; processes, a local dask cluster, a cluster at
tcp://... or serially), many flights per task; record each finished batch at once; resume an
interrupted sweep.

Signals (the executor's policy): SIGINT and SIGTERM stop the work; the sweep keeps every batch that
arrived (each is on disk already), the workers it started are stopped (their flights in progress are
not waited for) and :class:`SweepInterrupted` is raised within about a second.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from quadctl.bounds import check_disturbance_scale, check_flights
from quadctl.errors import require
from quadctl.executor import Executor, Interrupted
from quadctl.montecarlo.sampling import Perturbations, check_fly_options, index
from quadctl.montecarlo.store import Key, SweepDirectory
from quadctl.montecarlo.table import SweepJob, error_row, fly_key, rows_table


class SweepInterrupted(Interrupted):
    """A sweep stopped by SIGINT or SIGTERM: ``kept`` finished flights are in ``out_dir``."""


def run_montecarlo(
    controllers: str | Sequence[str],
    scenario: Any = "1",
    runs: int = 100,
    seed: int = 0,
    perturbations: Perturbations | None = None,
    *,
    scheduler: str | None = None,
    out_dir: str | Path | None = None,
    resume: bool | None = None,
    progress: bool = True,
    n_workers: int | None = None,
    sample_ids: Iterable[int] | None = None,
    **fly_options: Any,
):
    """Fly every controller on samples ``0 .. runs-1`` (or ``sample_ids``) and return the table.

    ``controllers``: registered names (a list, or one comma-separated string). ``scheduler``: one of
    :class:`quadctl.executor.Executor`'s. None or "threads" flies on ``n_workers`` threads of this
    process (default: every usable core): a flight's compiled loop releases the GIL, so they fly at
    once with nothing to start (a sweep whose flights run a Python loop, which holds the GIL, goes to
    worker processes instead, with a warning); "processes" flies on worker processes; "local" starts
    a local dask cluster of ``n_workers`` processes, one thread each, and stops it at the end;
    "tcp://host:8786" connects to a running scheduler (the workers must have quadctl installed; the
    cluster is left running for the next sweep); "serial" flies in this process.
    ``out_dir``: each finished batch of flights is written there at once (parts/*.parquet);
    ``resume`` (default: True when ``out_dir`` holds a sweep) keeps the flights already there with
    status ok or diverged (errors are flown again). The directory records everything that defines
    its flights (quadctl.montecarlo.fingerprint) and is locked while the sweep runs: a sweep defined
    otherwise, a directory in use, or a non-empty directory that is not a sweep is refused;
    ``resume=False`` deletes the sweep's own files of the earlier sweep first. The final table
    (sorted by controller, sample_id) is written as results.parquet and results.csv. ``fly_options``
    (plant, start, physics_dt, control_dt, gains, limits, faults, ...) go to every
    :func:`quadctl.runner.fly`.

    SIGINT / SIGTERM (in the main thread) raise :class:`SweepInterrupted` once the workers are
    stopped; the flights finished before it stay in ``out_dir``.
    """
    from quadctl.controllers.base import controller_entry
    from quadctl.scenarios import get_scenario

    p = Perturbations() if perturbations is None else perturbations
    require(isinstance(p, Perturbations), "perturbations", "a Perturbations", p)
    names = _controller_list(controllers)
    for name in names:
        controller_entry(name)  # an unknown name fails now, not 500 times
    loaded = get_scenario(scenario)  # a file is read once, here
    check_disturbance_scale(p.disturbance_scale[1], loaded.disturbance_peak)  # the largest scale any sample draws
    seed = index("seed", seed)
    if sample_ids is None:
        runs = index("runs", runs)
        require(runs >= 1, "runs", ">= 1", runs)
        ids: Sequence[int] = range(runs)
    else:
        ids = sorted({index("sample_id", i) for i in sample_ids})
        require(len(ids) >= 1, "sample_ids", "at least one sample id", ids)
    flights = len(ids) * len(names)
    check_flights(flights, "runs", len(ids), len(names), f"{len(names)} controller{'s' if len(names) > 1 else ''}")
    check_fly_options(fly_options)

    def warm() -> str:  # what a local dask cluster's fork server flies first (quadctl.montecarlo.warm imports dask)
        from quadctl.montecarlo.warm import warm_spec

        return warm_spec(names, scenario if isinstance(scenario, str) else None, p, seed, fly_options)

    executor = Executor(scheduler, n_workers, parameter="n_workers", warm=warm)
    counts = {"done": 0, "failed": 0}
    try:
        with executor:  # from here on a signal ends the sweep in order; a tcp:// scheduler that does not answer is refused
            return _sweep(names, scenario, loaded, ids, seed, p, fly_options, executor, out_dir, resume, progress, counts)
    except BaseException as exc:
        # After the signal any error is the interrupt: its KeyboardInterrupt may have turned into
        # another on its way up (Python wraps one raised in a class body's __set_name__ as a
        # RuntimeError: an import cut short, e.g. importlib.metadata's EntryPoint as the cluster starts).
        if not isinstance(exc, KeyboardInterrupt) and (executor.stop.signum is None or not isinstance(exc, Exception)):
            raise
        raise SweepInterrupted(executor.stop.signal_of(exc), counts["done"], Path(out_dir) if out_dir is not None else None) from None


def _sweep(names, scenario, loaded, ids, seed, p, fly_options, executor: Executor, out_dir, resume, progress, counts: dict):
    from quadctl.montecarlo.fingerprint import controller_record, sweep_definition
    from quadctl.progress import progress_bar

    store = None
    done: dict[Key, dict[str, Any]] = {}
    try:
        if out_dir is not None:
            definition = sweep_definition(scenario, loaded, seed, p, fly_options)
            store = SweepDirectory(out_dir, definition, {c: controller_record(c, fly_options) for c in names})
            has_sweep = (Path(out_dir) / "sweep.json").exists()
            done = store.open(resume=has_sweep if resume is None else bool(resume))
        wanted = [(c, i) for i in ids for c in names]  # by sample id first: a partial sweep stays paired
        kept = {k: done[k] for k in wanted if k in done and done[k]["status"] in ("ok", "diverged")}
        todo = [k for k in wanted if k not in kept]
        job = SweepJob(loaded, p, seed, dict(fly_options), scenario if isinstance(scenario, str) else None)
        batches: list[Any] = [rows_table(kept.values())] if kept else []
        if todo:
            executor.start()  # a local dask cluster starts while the progress bar and the rest are set up
        counts.update(done=len(kept), failed=sum(r["status"] != "ok" for r in kept.values()))
        bar = progress_bar(len(wanted), "montecarlo", unit="flight", show=progress, initial=len(kept))
        bar.set_postfix(failed=counts["failed"], refresh=False)

        def record(table) -> None:
            if store is not None:
                store.write_batch(table)
            batches.append(table)
            statuses = table.column("status").to_pylist()
            counts["done"] += len(statuses)
            counts["failed"] += sum(s != "ok" for s in statuses)
            bar.set_postfix(failed=counts["failed"], refresh=False)
            bar.update(len(statuses))

        def lost(key: Key, exc: BaseException) -> dict[str, Any]:  # a worker killed twice: the sweep goes on
            return error_row(key[0], job.scenario, job.seed, key[1], f"{type(exc).__name__}: {exc}")

        try:
            if todo:
                executor.require_compiled(lambda: _compiled(names, job), "quadctl montecarlo")
                for _, table in executor.batches(fly_key, todo, shared=job, pack=rows_table, lost=lost, meanwhile=_import_tables):
                    with executor.stop.deferred():  # a batch written is a batch counted: a signal waits for both
                        record(table)
        finally:
            bar.close()
        df = _final_table(batches, wanted)
        df.attrs["executor"] = executor.info
        if store is not None:
            store.write_results(df)
            # every flight on disk stays, wanted this time or not (a sweep resumed with fewer runs keeps the others)
            store.compact([rows_table(done.values()), *batches[1 if kept else 0 :]])
        return df
    finally:
        if store is not None:
            store.close()


def _compiled(names: list[str], job: SweepJob) -> bool:
    """Fly a 0.2 s flight of sample 0 of each controller here (its compiled step loaded, or compiled,
    before any thread flies); whether every one ran as one compiled loop, which releases the GIL."""
    from quadctl.montecarlo.table import warm_flight

    return all(warm_flight(name, job) for name in names)


def _import_tables() -> None:
    """The final table's modules, imported while the workers fly (half a second, without the GIL)."""
    import pandas  # noqa: F401
    import pyarrow  # noqa: F401


def _final_table(batches: list[Any], wanted: list[Key]):
    """One row per wanted pair: of several rows of a pair (a resumed error flown again), the last."""
    import pandas as pd
    import pyarrow as pa

    from quadctl.montecarlo.table import arrow_schema, typed_frame

    table = pa.concat_tables(batches) if batches else arrow_schema().empty_table()
    df = table.to_pandas()
    df = df.drop_duplicates(["controller", "sample_id"], keep="last")
    want = pd.DataFrame(wanted, columns=["controller", "sample_id"]).astype({"controller": df["controller"].dtype, "sample_id": "int64"})
    df = want.merge(df, on=["controller", "sample_id"], how="left", validate="one_to_one")
    require(len(df) == len(wanted) and not df["status"].isna().any(), "sweep table", "one row per flight", f"{len(df)} rows for {len(wanted)} flights")
    return typed_frame(df)


def _controller_list(controllers: str | Sequence[str]) -> list[str]:
    if isinstance(controllers, str):
        controllers = controllers.split(",")
    names = [str(c).strip() for c in controllers if str(c).strip()]
    require(len(names) >= 1, "controllers", "at least one controller name", controllers)
    return list(dict.fromkeys(names))
