"""quadctl.student: the Student t quantile of the sweeps' and rankings' intervals, against scipy and closed forms."""

from __future__ import annotations

import math

import pytest
from scipy.special import stdtr, stdtrit

from quadctl.errors import ConfigError
from quadctl.student import SERIES_DOF, t_cdf, t_quantile

DOFS = [*range(1, 40), 99, 100, 101, 499, SERIES_DOF - 1, SERIES_DOF, SERIES_DOF + 1, 1500, 10_000, 1_000_000]
PS = (0.6, 0.9, 0.95, 0.975, 0.995, 0.9995, 0.025, 0.1)


@pytest.mark.parametrize("dof", DOFS)
def test_the_quantile_is_scipys_within_1e_12(dof):
    for p in PS:
        assert t_quantile(p, dof) == pytest.approx(float(stdtrit(dof, p)), rel=1e-12, abs=1e-15), (dof, p)


def test_the_distribution_function_is_scipys_and_the_closed_forms():
    for dof in (1, 2, 3, 4, 7, 30, 200):
        for t in (-5.0, -0.3, 0.0, 0.7, 2.0, 12.7):
            assert t_cdf(t, dof) == pytest.approx(float(stdtr(dof, t)), rel=1e-13, abs=1e-15), (dof, t)
    assert t_quantile(0.975, 1) == pytest.approx(12.706204736174705, rel=1e-14)  # tan(0.475 pi), the tables' 12.706
    assert t_quantile(0.975, 2) == pytest.approx(4.302652729749464, rel=1e-14)  # 0.95 / sqrt(0.04875)
    z = 1.959963984540054  # the normal quantile, which t's tends to as z + (z^3 + z) / (4 nu)
    assert t_quantile(0.975, 10**9) == pytest.approx(z + (z**3 + z) / 4e9, rel=1e-15)
    assert t_quantile(0.5, 7) == 0.0 and t_quantile(0.1, 5) == -t_quantile(0.9, 5)
    assert math.isclose(t_cdf(t_quantile(0.975, 17), 17), 0.975, rel_tol=1e-14)


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ConfigError, match="dof must be an integer >= 1, got 0"):
        t_quantile(0.9, 0)
    with pytest.raises(ConfigError, match=r"p must be in \(0, 1\), got 1.0"):
        t_quantile(1.0, 3)
