"""The nonlinear disturbance observer of eq. (18), one per position axis."""

from __future__ import annotations

from quadctl.njit import njit


@njit(cache=True)
def ndob_start(v, eps):
    """The rho that makes the first estimate d_hat = 0 at velocity v."""
    return -eps * v


@njit(cache=True)
def ndob_estimate(rho, v, eps):
    """d_hat = rho + eps v, eq. (18) second line."""
    return rho + eps * v


@njit(cache=True)
def ndob_advance(rho, v, a_model, eps, dt):
    """One forward-Euler step of d(rho)/dt = -eps rho - eps (eps v + a_model), eq. (18)."""
    return rho + dt * (-eps * rho - eps * (eps * v + a_model))


class DisturbanceObserver:
    """d_hat = rho + eps v,  d(rho)/dt = -eps rho - eps (eps v + a_model),  eq. (18).

    ``a_model`` = f(h) + p(h)U is the acceleration the model predicts without disturbance
    (eq. (11): U_v - k v). Eq. (18) prints the second line as d(d_hat)/dt = rho + eps v; its own
    derivation (20) needs d_hat = rho + eps v, which is what is implemented (docs/paper-notes.md).
    By (20), d(d_hat)/dt = eps (d - d_hat): a first-order lag of bandwidth eps on the true disturbance.
    rho is integrated with forward Euler; for a constant d the error then shrinks by (1 - eps dt) a step.
    The first estimate starts from d_hat = 0 (rho = -eps v).
    """

    __slots__ = ("bandwidth", "rho", "_started")

    def __init__(self, bandwidth: float) -> None:
        self.bandwidth = float(bandwidth)
        self.reset()

    def reset(self) -> None:
        self.rho = 0.0
        self._started = False

    def estimate(self, v: float) -> float:
        """d_hat at velocity v (eq. (18), second line); 0 at the first call."""
        if not self._started:
            self.rho = ndob_start(float(v), self.bandwidth)
            self._started = True
        return ndob_estimate(self.rho, float(v), self.bandwidth)

    def advance(self, v: float, a_model: float, dt: float) -> None:
        self.rho = ndob_advance(self.rho, float(v), float(a_model), self.bandwidth, float(dt))
