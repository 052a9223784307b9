"""The new reaching law (NRL) of eq. (31)/(32)."""

from __future__ import annotations

import math

from quadctl.njit import njit


@njit(cache=True)
def nrl_magnitude(s, lambda1, lambda2, b):
    """lambda1 (b^|s| - 1) + lambda2 |s|^ln(1+|s|): the state-dependent part of eq. (31)/(32).

    At s = 0 the second term tends to lambda2 (|s|^ln(1+|s|) -> exp(0) = 1), and pow(0, 0) = 1 agrees,
    so the function is continuous. The constant part (L' + eta) is added by the caller.
    """
    a = abs(s)
    return lambda1 * (b**a - 1.0) + lambda2 * a ** math.log1p(a)
