"""The anti-saturation auxiliary compensator of eq. (15), in three readings (docs/paper-notes.md #8)."""

from __future__ import annotations

import math

from quadctl.njit import njit

from quadctl.errors import UnknownNameError, require_positive

#: Codes of the forms inside the compiled kernels (the ``form`` argument of :func:`compensator_advance`).
CONTINUOUS, PRINTED, PROOF = 0.0, 1.0, 2.0
FORM_CODES = {"continuous": CONTINUOUS, "printed": PRINTED, "proof": PROOF}


@njit(cache=True)
def compensator_advance(dh, p_sigma, delta, rate, threshold, form, width, dt):
    """delta_hat after one step of eq. (15) (see :class:`SaturationCompensator`); ``form`` a FORM_CODES value,
    ``width`` the continuous form's delta scale w (unused by the other two), ``threshold`` delta_r."""
    if form == CONTINUOUS:
        # eq. (15) times a gate that is 1 once |delta| >= w or |delta_hat| >= delta_r + w and 0 in the printed
        # freeze (delta = 0, |delta_hat| <= delta_r), linear in between; |delta|^2 -> delta^2 + w^2.
        gate = min(1.0, max(abs(delta), abs(dh) - threshold) / width)
        if gate <= 0.0:
            return dh
        decay = gate * (rate + (abs(p_sigma * delta) + 0.5 * delta * delta) / (delta * delta + width * width))
        drive = gate * (p_sigma + delta)
    else:
        if delta == 0.0 and abs(dh) < threshold:
            return dh  # eq. (15), second case
        if delta == 0.0:
            decay = rate  # numerator |p sigma delta| + delta^2/2 is zero
        else:
            num = abs(p_sigma * delta) + 0.5 * delta * delta
            d = abs(delta) if form == PRINTED else max(abs(dh), threshold)
            decay = rate + num / (d * d)
        drive = p_sigma + delta
    e = math.exp(-decay * dt)
    return dh * e + drive / decay * (1.0 - e)


class SaturationCompensator:
    """delta_hat of eq. (15):

        d(delta_hat)/dt = -c delta_hat + p sigma - (|p sigma delta| + delta^2/2) / D^2 * delta_hat + delta

    for |delta_hat| >= delta_r or delta != 0, frozen otherwise. ``form`` chooses D and the switching,
    which the paper leaves inconsistent or discontinuous (docs/paper-notes.md #8):
      "continuous" (default): D^2 = delta^2 + w^2 with w = ``width``, and the whole right-hand side times
                 the gate g = min(1, max(|delta|, |delta_hat| - delta_r) / w), no case split:
                   d(delta_hat)/dt = g [-c delta_hat + p sigma - (|p sigma delta| + delta^2/2)/(delta^2 + w^2) delta_hat + delta].
                 g = 1 for |delta| >= w or |delta_hat| >= delta_r + w; there it is eq. (15) at delta = 0 and
                 within a relative w^2/delta^2 of it for |delta| >> w. g = 0 exactly in eq. (15)'s freeze
                 (delta = 0, |delta_hat| <= delta_r). Continuous in delta and delta_hat, with slopes of
                 order 1/w instead of eq. (15)'s 1/|delta|, so flights no longer branch on a 1e-5 difference
                 of delta when a saturation ends (docs/paper-notes.md #8).
      "printed": D = |delta| as eq. (15) prints it. The ratio is (|p sigma|/|delta| + 1/2): a decay that
                 grows without bound as delta -> 0; with delta = 0 the numerator vanishes and the term is 0.
      "proof":   D = |delta_hat| as the proof (40) needs, guarded as max(|delta_hat|, delta_r) because the
                 switching condition "or delta != 0" reaches delta_hat = 0, where it is singular.
    The right-hand side is linear in delta_hat with frozen coefficients over a step, so it is
    integrated exactly over the step (exponential Euler): stable however stiff the ratio term gets.
    """

    __slots__ = ("rate", "threshold", "form", "value", "code", "width")

    FORMS = tuple(FORM_CODES)

    def __init__(self, rate: float, threshold: float, form: str = "continuous", width: float = 0.1) -> None:
        if form not in FORM_CODES:
            raise UnknownNameError("compensator form", form, self.FORMS)
        self.rate = float(rate)
        self.threshold = float(threshold)
        self.width = float(require_positive("compensator width", width))
        self.form = form
        self.code = FORM_CODES[form]
        self.value = 0.0

    def reset(self) -> None:
        self.value = 0.0

    def advance(self, p_sigma: float, delta: float, dt: float) -> None:
        self.value = compensator_advance(self.value, float(p_sigma), float(delta), self.rate, self.threshold, self.code, self.width, float(dt))
