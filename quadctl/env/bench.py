"""Cost of an environment step beside MuJoCo's, dm_control's and a flight's, measured in one run.

    python -m quadctl.env.bench [--repeats 5] [--scenario 2] [--json]
    python -m quadctl.env.bench --vector [--repeats 3] [--threads 2] [--json]     (or: quadctl bench --env)

Per step, in this process's CPU time (``time.process_time``: other processes on the shared cores do
not count), each the median of ``repeats`` rounds, the rounds interleaved so that every row sees the
same machine load, over one episode of the scenario (scenario 2: 7,778 control steps), after one
untimed warm-up of each:

* ``mj_step``: the bare ``mujoco.mj_step`` of models/quadrotor.xml, a hover command held;
* ``Physics.step``: dm_control's own ``dm_control.mujoco.Physics.step`` on the same model (its
  default ``legacy_step=True``: ``mj_step``, an ``mj_step1`` and its invalid-state check);
* ``QuadrotorPhysics.step``: quadctl's physics step alone, as the environment runs it (the
  disturbance row written, ``mj_step``, the reset check; no ``mj_step1``: ``legacy_step=False``);
* ``env.step``: ``quadctl.env.load(scenario).step(action)``, a constant hover action: dm_control's
  ``Environment.step`` with the task's action clamp, physics step, read-out, reward, termination
  and a new observation ``OrderedDict``;
* ``env.step + pid policy``: the same with the PID policy computing each action;
* ``record_episode(pid)``: :func:`quadctl.env.record_episode` of the PID policy (the recorder too);
* ``quadctl fly (pid)``: ``fly("pid", scenario)``, the compiled flight loop, ``info["cpu_s"]`` per step.

The wrapper's own overhead is ``env.step`` minus ``Physics.step``: what quadctl.env adds to the
dm_control physics step it stands on; the target is to keep it under ``Physics.step``'s own overhead
(``Physics.step`` minus ``mj_step``).

``--vector`` (:func:`measure_vector`) measures env-steps per second of the vector environment
(:mod:`quadctl.env.vector`) for N = 1, 8, 64, 512 on both plants (MuJoCo and eq. (6)), serial and on
``--threads`` threads, beside Gymnasium's ``SyncVectorEnv`` (N = 8) and ``AsyncVectorEnv`` (N = 2)
over the single environment and the bare ``mj_step`` Python loop (each of ``repeats`` rounds times
several loops; the least is kept), all in one run, a hover action held. The hover held open-loop
diverges after a few seconds of the scenario's disturbances and the episode autoresets: every row
keeps its vehicles (``randomize_vehicle=False``), so a reset costs a reset, not the compilation of a
new vehicle's model (milliseconds, on every row alike), and the rows measure stepping. Each row's env-steps/s is by
wall time; its cost per env-step by CPU time (``time.process_time``: every thread of this process,
so a threaded row's cost is the work of both threads, and other processes on the shared cores do
not count; ``AsyncVectorEnv``'s work is in its worker processes: wall time); the ratio is that cost
over the least bare ``mj_step`` (one env-step is one physics step at the paper's timing).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from quadctl.model import build_model


def _per_step(fn: Callable[[], int]) -> float:
    began = time.process_time()
    steps = fn()
    return (time.process_time() - began) / steps * 1e6


def measure(*, scenario: str = "2", repeats: int = 5, steps: int | None = None) -> dict[str, float]:
    """µs per step of each row (module doc); ``steps`` cuts the episodes short (a smoke test)."""
    from dm_control.mujoco.wrapper import core

    import quadctl.env as qe
    from quadctl.env.physics import dm_mujoco
    from quadctl.runner import fly
    from quadctl.scenarios import get_scenario

    scen = get_scenario(scenario)
    if steps is not None:
        import dataclasses

        scen = dataclasses.replace(scen, duration=steps * 0.009, transient=0.0)
    env = qe.load(scen)
    n = env.task.steps
    hover = np.array([env.vehicle.hover_thrust, 0.0, 0.0, 0.0])

    model, _ = build_model("body")
    data = mujoco.MjData(model)

    def bare() -> int:
        mujoco.mj_resetData(model, data)
        data.ctrl[:] = hover
        step, m, d = mujoco.mj_step, model, data
        for _ in range(n):
            step(m, d)
        return n

    dm_physics = dm_mujoco.Physics.from_model(core.MjModel(build_model("body")[0]))

    def dm_step() -> int:
        dm_physics.reset()
        dm_physics.set_control(hover)
        step = dm_physics.step
        for _ in range(n):
            step()
        return n

    qphysics = qe.QuadrotorPhysics.for_vehicle(env.vehicle)
    qphysics.legacy_step = env.physics.legacy_step  # as the environment steps it (load's default: no mj_step1)

    def quad_step() -> int:
        qphysics.reset()
        qphysics.set_disturbances(env.task.disturbances)
        qphysics.set_control(hover)
        step = qphysics.step
        for _ in range(n):
            step(1)
        return n

    def env_step() -> int:
        env.reset()
        step, k = env.step, 0
        while not step(hover).last():
            k += 1
        return k + 1

    pid = qe.policy("pid", env=env)

    def env_policy() -> int:
        ts = env.reset()
        k = 0
        while not ts.last():
            ts = env.step(pid(ts))
            k += 1
        return k

    def recorded() -> int:
        return len(qe.record_episode(env, pid)) or 1

    rows: dict[str, Callable[[], int]] = {
        "mj_step": bare,
        "Physics.step": dm_step,
        "QuadrotorPhysics.step": quad_step,
        "env.step": env_step,
        "env.step + pid policy": env_policy,
        "record_episode(pid)": recorded,
    }
    times: dict[str, list[float]] = {k: [] for k in (*rows, "quadctl fly (pid)")}
    for fn in rows.values():  # warm-up: compile, caches
        fn()
    fly("pid", scen)
    for _ in range(repeats):
        for name, fn in rows.items():
            times[name].append(_per_step(fn))
        r = fly("pid", scen)
        times["quadctl fly (pid)"].append(r.info["cpu_s"] / len(r) * 1e6)
    return {k: statistics.median(v) for k, v in times.items()}


def format_table(us: dict[str, float]) -> str:
    bare, dm = us["mj_step"], us["Physics.step"]
    lines = ["| step | us/step | x mj_step |", "|---|---|---|"]
    lines += [f"| {name} | {v:.1f} | {v / bare:.2f} |" for name, v in us.items()]
    lines += ["", f"Physics.step's own overhead (Physics.step - mj_step): {dm - bare:.1f} us; "
              f"the wrapper's own overhead (env.step - Physics.step): {us['env.step'] - dm:.1f} us; "
              f"everything around MuJoCo's integration (env.step - mj_step): {us['env.step'] - bare:.1f} us"]  # fmt: skip
    return "\n".join(lines)


VECTOR_SIZES = (1, 8, 64, 512)


def _cpu_and_wall_per_env_step(fn: Callable[[], int]) -> tuple[float, float]:
    began, cpu_began = time.perf_counter(), time.process_time()
    steps = fn()
    return (time.process_time() - cpu_began) / steps * 1e6, (time.perf_counter() - began) / steps * 1e6


def measure_vector(*, scenario: str = "2", repeats: int = 3, threads: int = 2, sizes: tuple[int, ...] = VECTOR_SIZES,
                   env_steps: int = 200_000, sync_envs: int = 8, async_envs: int = 2) -> dict[str, dict[str, float]]:  # fmt: skip
    """Per row (module doc, ``--vector``): ``cpu_us`` and ``wall_us`` per env-step, each the least of
    ``repeats`` rounds of about ``env_steps`` env-steps (at least 20 vector steps)."""
    import gymnasium

    import quadctl.env as qe
    from quadctl.bounds import usable_cores
    from quadctl.runner import nominal_params

    hover = nominal_params().hover_thrust
    model, _ = build_model("body")
    data = mujoco.MjData(model)
    bare_steps = max(20_000, env_steps // 4)

    def bare() -> int:
        mujoco.mj_resetData(model, data)
        data.ctrl[:] = (hover, 0.0, 0.0, 0.0)
        step, m, d = mujoco.mj_step, model, data
        for _ in range(bare_steps):
            step(m, d)
        return bare_steps

    def vector_row(plant: str, n: int, workers: int) -> Callable[[], int]:
        venv = gymnasium.make_vec(qe.GYM_ID, num_envs=n, vectorization_mode="vector_entry_point", scenario=scenario, plant=plant,
                                  randomize_vehicle=False, threads=min(workers, n))  # fmt: skip
        venv.reset(seed=0)
        actions = np.tile([hover, 0.0, 0.0, 0.0], (n, 1))
        count = max(20, env_steps // n)

        def run() -> int:
            step = venv.step
            for _ in range(count):
                step(actions)
            return count * n

        return run

    def gym_row(kind: str, plant: str, n: int) -> tuple[Callable[[], int], Any]:
        venv = gymnasium.make_vec(qe.GYM_ID, num_envs=n, vectorization_mode=kind, scenario=scenario, plant=plant, randomize_vehicle=False)
        venv.reset(seed=0)
        actions = np.tile([hover, 0.0, 0.0, 0.0], (n, 1))
        count = max(20, env_steps // (20 * n))

        def run() -> int:
            step = venv.step
            for _ in range(count):
                step(actions)
            return count * n

        return run, venv

    rows: dict[str, Callable[[], int]] = {"mj_step (bare Python loop)": bare}
    closing = []
    workers = max(1, min(threads, usable_cores()))
    plants = (("analytic", "eq. (6)"), ("mujoco", "MuJoCo"))
    for plant, label in plants:  # Gymnasium's first: AsyncVectorEnv forks, best before the large vectors exist
        rows[f"{label} SyncVectorEnv N={sync_envs}"], venv = gym_row("sync", plant, sync_envs)
        closing.append(venv)
        if async_envs:
            rows[f"{label} AsyncVectorEnv N={async_envs}"], venv = gym_row("async", plant, async_envs)
            closing.append(venv)
    for plant, label in plants:
        for n in sizes:
            rows[f"{label} vector N={n}"] = vector_row(plant, n, 1)
            if workers > 1 and n >= 8 * workers:
                rows[f"{label} vector N={n}, {workers} threads"] = vector_row(plant, n, workers)
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in rows}
    try:
        for fn in rows.values():  # warm-up: compile, caches
            fn()
        for _ in range(repeats):
            for name, fn in rows.items():
                for _ in range(3 if name.startswith("mj_step") else 1):  # several bare loops a round: the least is the floor
                    times[name].append(_cpu_and_wall_per_env_step(fn))
    finally:
        for venv in closing:
            venv.close()
    return {k: {"cpu_us": min(c for c, _ in v), "wall_us": min(w for _, w in v)} for k, v in times.items()}


def _cost(name: str, row: dict[str, float]) -> float:
    """A row's cost per env-step: CPU time, except AsyncVectorEnv's (its work is in other processes): wall."""
    return row["wall_us"] if "AsyncVectorEnv" in name else row["cpu_us"]


def format_vector_table(us: dict[str, dict[str, float]]) -> str:
    """The table of :func:`measure_vector`: env-steps/s by wall time, cost per env-step by CPU time
    (all threads of this process; other processes on the shared cores do not count; AsyncVectorEnv:
    wall, its work being in its worker processes), and the cost over the least bare ``mj_step``."""
    bare = us["mj_step (bare Python loop)"]["cpu_us"]
    lines = ["| row | env-steps/s (wall) | CPU us/env-step | x mj_step |", "|---|---|---|---|"]
    for name, row in us.items():
        cost = _cost(name, row)
        mark = " (wall)" if "AsyncVectorEnv" in name else ""
        lines.append(f"| {name} | {1e6 / row['wall_us']:,.0f} | {cost:.3f}{mark} | {cost / bare:.2f} |")
    for label in ("eq. (6)", "MuJoCo"):
        sync = next((row for k, row in us.items() if k.startswith(f"{label} SyncVectorEnv")), None)
        rows = [(k, row) for k, row in us.items() if k.startswith(f"{label} vector")]
        if sync and rows:
            cheapest = min(rows, key=lambda kr: kr[1]["cpu_us"])
            fastest = min(rows, key=lambda kr: kr[1]["wall_us"])
            lines.append(f"\n{label}: {cheapest[0]} costs {sync['cpu_us'] / cheapest[1]['cpu_us']:.1f}x less CPU per env-step than SyncVectorEnv "
                         f"and {cheapest[1]['cpu_us'] / bare:.2f}x a bare mj_step; the fastest by wall time, {fastest[0]}, "
                         f"{1e6 / fastest[1]['wall_us']:,.0f} env-steps/s, {sync['wall_us'] / fastest[1]['wall_us']:.1f}x SyncVectorEnv's")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="2")
    ap.add_argument("--repeats", type=int, default=None, help="timed rounds of each row (default 5; with --vector 3)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--vector", action="store_true", help="the vector environment's env-steps/s (module doc)")
    ap.add_argument("--threads", type=int, default=2, help="threads of the threaded vector rows (--vector; default 2)")
    args = ap.parse_args(argv)
    print(run_bench(vector=args.vector, scenario=args.scenario, repeats=args.repeats, threads=args.threads, as_json=args.json))


def run_bench(*, vector: bool, scenario: str = "2", repeats: int | None = None, threads: int = 2, as_json: bool = False) -> str:
    """The table (or JSON) of :func:`measure` or, with ``vector``, of :func:`measure_vector`."""
    from quadctl.bounds import check_workers
    from quadctl.errors import require

    require(repeats is None or 1 <= repeats <= 100, "--repeats", "in [1, 100]", repeats)
    if vector:
        check_workers(threads, "--threads")
        us = measure_vector(scenario=scenario, repeats=repeats or 3, threads=threads)
        return json.dumps(us) if as_json else format_vector_table(us)
    us = measure(scenario=scenario, repeats=repeats or 5)
    return json.dumps(us) if as_json else format_table(us)


if __name__ == "__main__":
    main()
