"""The anti-saturation auxiliary compensator of eq. (15)."""

from __future__ import annotations

import math

from quadctl.njit import njit

from quadctl.errors import UnknownNameError


@njit(cache=True)
def compensator_advance(dh, p_sigma, delta, rate, threshold, printed, dt):
    """delta_hat after one step of eq. (15) (see :class:`SaturationCompensator`); ``printed`` 1.0 or 0.0."""
    if delta == 0.0 and abs(dh) < threshold:
        return dh  # eq. (15), second case
    if delta == 0.0:
        decay = rate  # numerator |p sigma delta| + delta^2/2 is zero
    else:
        num = abs(p_sigma * delta) + 0.5 * delta * delta
        d = abs(delta) if printed != 0.0 else max(abs(dh), threshold)
        decay = rate + num / (d * d)
    drive = p_sigma + delta
    e = math.exp(-decay * dt)
    return dh * e + drive / decay * (1.0 - e)


class SaturationCompensator:
    """delta_hat with, for |delta_hat| >= delta_r or delta != 0 (else frozen), eq. (15):

        d(delta_hat)/dt = -c delta_hat + p sigma - (|p sigma delta| + delta^2/2) / D^2 * delta_hat + delta

    ``form`` chooses D, which the paper leaves inconsistent (docs/paper-notes.md):
      "printed": D = |delta| as eq. (15) prints it. The ratio is (|p sigma|/|delta| + 1/2): a decay that
                 grows without bound as delta -> 0; with delta = 0 the numerator vanishes and the term is 0.
      "proof":   D = |delta_hat| as the proof (40) needs, guarded as max(|delta_hat|, delta_r) because the
                 switching condition "or delta != 0" reaches delta_hat = 0, where it is singular.
    The right-hand side is linear in delta_hat with frozen coefficients over a step, so it is
    integrated exactly over the step (exponential Euler): stable however stiff the ratio term gets.
    """

    __slots__ = ("rate", "threshold", "form", "value", "printed")

    FORMS = ("printed", "proof")

    def __init__(self, rate: float, threshold: float, form: str = "printed") -> None:
        if form not in self.FORMS:
            raise UnknownNameError("compensator form", form, self.FORMS)
        self.rate = float(rate)
        self.threshold = float(threshold)
        self.form = form
        self.printed = 1.0 if form == "printed" else 0.0
        self.value = 0.0

    def reset(self) -> None:
        self.value = 0.0

    def advance(self, p_sigma: float, delta: float, dt: float) -> None:
        self.value = compensator_advance(self.value, float(p_sigma), float(delta), self.rate, self.threshold, self.printed, float(dt))
