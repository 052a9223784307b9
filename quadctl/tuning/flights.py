"""Fly many Monte Carlo rows on the Dask machinery of ``quadctl montecarlo`` (or in-process).

Each flight is :func:`quadctl.montecarlo.flight_row` (the very function a sweep flies), so a
candidate's flight is the row a sweep with the same seed, sample id, gains and options would write.
One cluster serves a whole study: a LocalCluster of one-thread worker processes started once (as
``run_montecarlo`` does), a running cluster at ``tcp://...``, or ``"serial"`` (this process).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from quadctl.errors import require

Job = tuple[str, Any, Any, int, int, dict]  # flight_row's (controller, scenario, perturbations, seed, sample_id, fly_options)


class FlightPool:
    def __init__(self, scheduler: str | None = None, *, n_workers: int | None = None) -> None:
        scheduler = "local" if scheduler is None else scheduler
        ok = scheduler in ("local", "serial") or (isinstance(scheduler, str) and "://" in scheduler)
        require(ok, "scheduler", '"local", "serial" or an address such as "tcp://host:8786"', scheduler)
        require(n_workers is None or (isinstance(n_workers, int) and n_workers >= 1), "n_workers", "an integer >= 1", n_workers)
        self.scheduler, self.n_workers = scheduler, n_workers
        self.client = self.cluster = None

    def __enter__(self) -> FlightPool:
        if self.scheduler == "serial":
            return self
        from dask.distributed import Client

        from quadctl.montecarlo.sweep import local_cluster

        if self.scheduler == "local":
            self._cluster_context = local_cluster(self.n_workers)
            self.cluster = self._cluster_context.__enter__()
            self.client = Client(self.cluster)
        else:
            self.client = Client(self.scheduler)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self._cluster_context.__exit__(*exc)
        self.client = self.cluster = None

    @property
    def workers(self) -> int:
        if self.client is None:
            return 1
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def rows(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        """Every job's row, in the order of ``jobs`` (flown in parallel; a lost worker's flight is an
        "error" row, as in a sweep)."""
        from quadctl.montecarlo.table import error_row, flight_row

        if self.client is None:
            return [flight_row(*job) for job in jobs]
        futures = [self.client.submit(flight_row, *job, pure=False, retries=1) for job in jobs]
        try:
            out = []
            for job, fut in zip(jobs, futures):
                try:
                    out.append(fut.result())
                except Exception as exc:  # noqa: BLE001  a worker killed twice: the flight is an error row
                    out.append(error_row(job[0], job[1], job[3], job[4], f"{type(exc).__name__}: {exc}"))
            return out
        finally:
            self.client.cancel(futures)
