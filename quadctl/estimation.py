"""Estimation metrics of a flight whose controller saw an estimator's estimate (``--stage ekf``).

The record keeps both: ``FlightResult.states`` is the true state, ``measured`` what the controller saw
(the estimate). Over every recorded sample:

  position_rms  sqrt(mean |p - p_hat|^2)                      m
  velocity_rms  sqrt(mean |v - v_hat|^2)                      m/s
  attitude_rms  sqrt(mean angle(R_hat^T R)^2)                 rad (the angle of the rotation between them)

and the estimator's consistency against the true state, the normalised estimation error squared
e^T P^-1 e of its kept estimate and covariance at every recorded step (``nees``: its mean over the
flight, the two-sided 95 % chi-square interval of one step's value, and the fraction of steps inside
it; a consistent filter has a mean near the degrees of freedom and about 95 % inside).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadctl.frames import euler_to_quat


def nees_summary(nees: np.ndarray, dof: int) -> dict[str, Any]:
    """Statistics of per-step NEES values with ``dof`` degrees of freedom (chi-square if consistent)."""
    from scipy.stats import chi2

    values = np.asarray(nees, dtype=float)
    values = values[~np.isnan(values)]
    low, high = (float(v) for v in chi2.ppf([0.025, 0.975], dof))
    finite = values[np.isfinite(values)]
    return {
        "nees_mean": float(finite.mean()) if finite.size else math.nan,
        "nees_dof": int(dof),
        "nees_interval_95": [low, high],
        "nees_inside_95": float(np.mean((values >= low) & (values <= high))) if values.size else math.nan,
        "nees_steps": int(values.size),
    }


def history_nees(history: np.ndarray, states: np.ndarray, dof: int) -> np.ndarray:
    """Per row, e^T P^-1 e with e = (p, v, theta) of the true ``states`` (State order) less the kept
    estimate, theta the body-frame rotation vector 2 vec(q_hat^* (x) q) (short way), and P[:dof, :dof]
    from its packed Cholesky factor L (P = L L^T: NEES = |L^-1 e|^2). ``history`` rows: p, v, q, L."""
    from quadctl.frames import quat_multiply

    q_true = np.array([euler_to_quat(*row) for row in states[:, 3:6].tolist()]).reshape(-1, 4)
    q_hat = history[:, 6:10]
    e = np.empty((len(states), dof))
    e[:, 0:3] = states[:, 0:3] - history[:, 0:3]
    e[:, 3:6] = states[:, 6:9] - history[:, 3:6]
    for i, (a, b) in enumerate(zip(q_hat.tolist(), q_true.tolist())):
        w, x, y, z = quat_multiply(a[0], -a[1], -a[2], -a[3], b[0], b[1], b[2], b[3])
        e[i, 6:9] = (2.0 if w >= 0.0 else -2.0) * np.array([x, y, z])
    packed, y = history[:, 10:], np.zeros_like(e)
    at = 0
    for i in range(dof):  # forward substitution L y = e, row by row of L
        acc = e[:, i].copy()
        for j in range(i):
            acc -= packed[:, at + j] * y[:, j]
        y[:, i] = acc / packed[:, at + i]
        at += i + 1
    return np.sum(y * y, axis=1)


def attitude_errors(true_euler: np.ndarray, estimated_euler: np.ndarray) -> np.ndarray:
    """Per sample, the angle (rad) of the rotation from the estimated attitude to the true one."""
    q_true = np.array([euler_to_quat(*row) for row in true_euler.tolist()]).reshape(-1, 4)
    q_hat = np.array([euler_to_quat(*row) for row in estimated_euler.tolist()]).reshape(-1, 4)
    dot = np.abs(np.sum(q_true * q_hat, axis=1)).clip(0.0, 1.0)
    return 2.0 * np.arccos(dot)


def estimation_metrics(states: np.ndarray, measured: np.ndarray | None, info: dict[str, Any]) -> dict[str, Any] | None:
    """The module's metrics, or None when the flight flew no estimator (``info["estimation"]``)."""
    report = info.get("estimation")
    if measured is None or not report:
        return None
    if len(states) == 0:
        rms = {"position_rms": math.nan, "velocity_rms": math.nan, "attitude_rms": math.nan}
    else:
        with np.errstate(over="ignore", invalid="ignore"):  # an estimate run away to 1e200: its RMS is inf, not a warning
            dp = states[:, 0:3] - measured[:, 0:3]
            dv = states[:, 6:9] - measured[:, 6:9]
            angle = attitude_errors(states[:, 3:6], measured[:, 3:6])
            rms = {
                "position_rms": float(np.sqrt(np.mean(np.sum(dp * dp, axis=1)))),
                "velocity_rms": float(np.sqrt(np.mean(np.sum(dv * dv, axis=1)))),
                "attitude_rms": float(np.sqrt(np.mean(angle * angle))),
            }
    return {**rms, **{k: v for k, v in report.items()}, "samples": int(len(states))}


__all__ = ["estimation_metrics", "nees_summary", "history_nees", "attitude_errors"]
