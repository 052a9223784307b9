"""The cross-entropy method over a linear feedback policy, on quadctl's vector environment.

The policy: a = clip(b + W f, -1, 1), the normalised action (``normalize_actions=True``: [-1, 1] mapped
onto U1..U4's eq. (76) ranges), f the 13 :data:`FEATURES` of the observation (position and velocity
errors, Euler angles, body rates, yaw error): 4 x 13 gains and 4 biases, 56 numbers.

The method (Rubinstein's cross-entropy method): a Gaussian over the 56 numbers; each iteration draws
``population`` policies from it, flies each in its own sub-environment of one vector environment (all
N = ``population`` vehicles in one compiled call a step, all on the same vehicle and disturbances:
``reset(seed=[s] * N)``), scores each by its first episode's return, and refits the Gaussian to the
``elite`` best (plus a little noise that shrinks, so it does not collapse early). The batched policy
is one ``einsum`` over the N observations: no per-vehicle Python, no deep-learning library.

:func:`main` trains, writes the learning curve (PNG, through ``quadctl.atomic``) and the learnt
policy (JSON), and flies it through ``quadctl.env.record_episode`` on the whole scenario for the
paper's metrics (ESI, IAU, IADU), beside the random policy's return.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import quadctl.env as qe
from quadctl.atomic import atomic_path, write_text
from quadctl.scenarios import get_scenario
from quadctl.report import strict

#: The observation's parts the policy feeds back, in this order (13 numbers).
FEATURES = ("position_error", "velocity_error", "euler", "body_rates", "yaw_error")


@dataclasses.dataclass(frozen=True)
class LinearPolicy:
    """a = clip(bias + gains f, -1, 1) with f the :data:`FEATURES` (module doc)."""

    gains: np.ndarray  # (4, 13)
    bias: np.ndarray  # (4,)

    @staticmethod
    def size(features: int) -> int:
        return 4 * features + 4

    @classmethod
    def from_vector(cls, theta: np.ndarray, features: int) -> LinearPolicy:
        theta = np.asarray(theta, dtype=float)
        return cls(theta[: 4 * features].reshape(4, features), theta[4 * features :])

    def to_dict(self) -> dict[str, Any]:
        return {"features": list(FEATURES), "gains": self.gains.tolist(), "bias": self.bias.tolist()}


def feature_index(task: Any) -> np.ndarray:
    """Where the :data:`FEATURES` sit in the flat observation."""
    slices = task.observation_slices
    return np.concatenate([np.arange(slices[name][0].start, slices[name][0].stop) for name in FEATURES])


def batched_actions(thetas: np.ndarray, obs: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The N policies' actions on the N observations at once: clip(b_i + W_i f_i, -1, 1)."""
    nf = index.shape[0]
    f = obs[:, index]
    gains = thetas[:, : 4 * nf].reshape(-1, 4, nf)
    return np.clip(thetas[:, 4 * nf :] + np.einsum("pij,pj->pi", gains, f), -1.0, 1.0)


def episode_returns(venv: Any, thetas: np.ndarray | None, index: np.ndarray, seed: int, rng: np.random.Generator | None = None) -> np.ndarray:
    """The return of each sub-environment's first episode (``thetas`` row i flies sub-environment i;
    None: uniform random actions from ``rng``), all on the vehicle and disturbances of ``seed``."""
    n = venv.num_envs
    obs, _ = venv.reset(seed=[seed] * n)
    total, alive = np.zeros(n), np.ones(n, dtype=bool)
    while alive.any():
        actions = rng.uniform(-1.0, 1.0, (n, 4)) if thetas is None else batched_actions(thetas, obs, index)
        obs, rewards, terminated, truncated, _ = venv.step(actions)
        total += np.where(alive, rewards, 0.0)
        alive &= ~(terminated | truncated)
    return total


def cross_entropy(venv: Any, index: np.ndarray, *, iterations: int, elite: int, seed: int, log: Any = print) -> tuple[np.ndarray, list[dict[str, float]]]:
    """(the Gaussian's final mean, one row per iteration: best, elite mean, population mean return)."""
    n, nf = venv.num_envs, index.shape[0]
    rng = np.random.default_rng(seed)
    hover = venv.unwrapped.action_of(np.array([[venv.unwrapped.nominal.hover_thrust, 0.0, 0.0, 0.0]]))[0]
    mean = np.zeros(LinearPolicy.size(nf))
    mean[4 * nf :] = hover  # start from hovering, no feedback
    std = np.full(mean.shape, 0.3)
    std[4 * nf :] = 0.05
    curve = []
    for it in range(iterations):
        thetas = mean + std * rng.standard_normal((n, mean.shape[0]))
        thetas[0] = mean  # the current mean flies too: the curve shows it
        returns = episode_returns(venv, thetas, index, seed=seed + it)
        best = np.argsort(returns)[::-1][:elite]
        extra = 0.05 * max(0.0, 1.0 - it / max(1, iterations - 1))  # shrinking noise against an early collapse
        mean = thetas[best].mean(axis=0)
        std = thetas[best].std(axis=0) + extra
        row = {"iteration": it, "mean_policy": float(returns[0]), "best": float(returns[best[0]]), "elite": float(returns[best].mean()),
               "population": float(returns.mean())}  # fmt: skip
        curve.append(row)
        log(f"iteration {it:3d}: mean policy {row['mean_policy']:8.1f}, elite {row['elite']:8.1f}, best {row['best']:8.1f}")
    return mean, curve


def write_curve(path: Path, curve: list[dict[str, float]], random_return: float, steps: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    its = [r["iteration"] for r in curve]
    ax.plot(its, [r["mean_policy"] for r in curve], label="mean policy")
    ax.plot(its, [r["elite"] for r in curve], label="elite mean")
    ax.plot(its, [r["population"] for r in curve], label="population mean", alpha=0.6)
    ax.axhline(random_return, color="k", linestyle=":", label="random policy")
    ax.set(xlabel="CEM iteration", ylabel=f"return (max {steps})", title="Cross-entropy method, linear policy, quadctl vector env")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


class LearntPolicy:
    """The learnt policy for a single environment (U1..U4 of :func:`quadctl.env.load`), for ``record_episode``."""

    name = "cem-linear"

    def __init__(self, policy: LinearPolicy, lower: np.ndarray, upper: np.ndarray) -> None:
        self.policy, self.mid, self.half = policy, (upper + lower) / 2.0, (upper - lower) / 2.0

    def __call__(self, step: Any) -> np.ndarray:
        obs = step.observation
        f = np.concatenate([np.ravel(obs[name]) for name in FEATURES])
        a = np.clip(self.policy.bias + self.policy.gains @ f, -1.0, 1.0)
        return self.mid + self.half * a


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="CEM over a linear feedback policy on quadctl's vector environment")
    ap.add_argument("--out", default="out/vector-cem", help="folder of the curve (PNG), the policy and the summary (JSON)")
    ap.add_argument("--scenario", default="1", help="the scenario (default 1)")
    ap.add_argument("--train-duration", type=float, default=8.0, help="s of the scenario each training episode flies (default 8)")
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--population", type=int, default=64)
    ap.add_argument("--elite", type=int, default=8)
    ap.add_argument("--start", default="reference", help="reference (default: at rest on the reference's start) or origin")
    ap.add_argument("--plant", default="mujoco", help="mujoco (default) or analytic (eq. (6))")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-evaluation", action="store_true", help="skip the flight of the whole scenario")
    args = ap.parse_args(argv)
    out = Path(args.out)
    began = time.perf_counter()
    scenario = get_scenario(args.scenario)
    train_duration = min(args.train_duration, scenario.duration)
    venv = gymnasium.make_vec(qe.GYM_ID, num_envs=args.population, vectorization_mode="vector_entry_point", scenario=scenario, plant=args.plant,
                              duration=train_duration, start=args.start, normalize_actions=True, threads=min(args.threads, args.population))  # fmt: skip
    index = feature_index(venv.unwrapped.task)
    steps = venv.unwrapped.task.steps
    random_return = float(episode_returns(venv, None, index, seed=args.seed, rng=np.random.default_rng(args.seed)).mean())
    print(f"random policy: mean return {random_return:.1f} of at most {steps}")
    mean, curve = cross_entropy(venv, index, iterations=args.iterations, elite=args.elite, seed=args.seed)
    final = float(episode_returns(venv, np.tile(mean, (args.population, 1)), index, seed=args.seed)[0])
    train_s = time.perf_counter() - began
    venv.close()
    learnt = LinearPolicy.from_vector(mean, index.shape[0])
    summary: dict[str, Any] = {"scenario": args.scenario, "plant": args.plant, "start": args.start, "train_duration_s": train_duration, "steps": steps,
                               "population": args.population, "elite": args.elite, "iterations": args.iterations, "random_return": random_return,
                               "final_return": final, "train_wall_s": train_s, "curve": curve}  # fmt: skip
    print(f"learnt policy: return {final:.1f} (random {random_return:.1f}), {train_s:.0f} s")
    if not args.no_evaluation:
        env = qe.load(scenario, plant=args.plant, start=args.start)
        lower, upper = env.physics.limits
        flight = qe.record_episode(env, LearntPolicy(learnt, lower, upper))
        metrics = flight.metrics()
        summary["evaluation"] = {"status": flight.status, "failure": flight.failure, "steps": len(flight), "return": flight.info["env"]["return"],
                                 "esi": metrics.esi, "iau": metrics.iau, "iadu": metrics.iadu}  # fmt: skip
        print(f"whole scenario {args.scenario}: {flight.status}, {len(flight)} steps, return {flight.info['env']['return']:.1f}")
        print("ESI " + ", ".join(f"{k} {v:.3g}" for k, v in metrics.esi.items()))
        print("IAU " + ", ".join(f"{k} {v:.3g}" for k, v in metrics.iau.items()))
    write_curve(out / "learning_curve.png", curve, random_return, steps)
    write_text(out / "policy.json", json.dumps(learnt.to_dict(), indent=1))
    write_text(out / "summary.json", json.dumps(strict(summary), indent=1))  # NaN (an ESI with no window) as null
    print(f"wrote {out / 'learning_curve.png'}, {out / 'policy.json'}, {out / 'summary.json'}")
    return 0


__all__ = ["FEATURES", "LinearPolicy", "LearntPolicy", "batched_actions", "cross_entropy", "episode_returns", "feature_index", "main"]
