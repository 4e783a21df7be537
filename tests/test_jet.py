"""The Taylor jets that give exact stiffness must themselves be exact."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nss_gym._jet import Jet

xs = st.floats(min_value=0.1, max_value=5.0)
ps = st.floats(min_value=-3.0, max_value=3.0)


@given(x=xs, p=ps)
def test_power_rule_to_third_order(x, p):
    j = Jet.variable(x, 3) ** p
    expect = [x**p, p * x ** (p - 1), p * (p - 1) * x ** (p - 2), p * (p - 1) * (p - 2) * x ** (p - 3)]
    for k in range(4):
        assert j.derivative(k) == pytest.approx(expect[k], rel=1e-12, abs=1e-12)


@given(x=xs)
def test_quotient_and_product_against_closed_form(x):
    # f = x^2 / (1 + x) = x - 1 + 1/(1 + x):  f' = 1 - (1+x)^-2, f'' = 2 (1+x)^-3, f''' = -6 (1+x)^-4
    z = Jet.variable(x, 3)
    f = (z * z) / (1.0 + z)
    expect = [x * x / (1 + x), 1 - (1 + x) ** -2, 2 * (1 + x) ** -3, -6 * (1 + x) ** -4]
    for k in range(4):
        assert f.derivative(k) == pytest.approx(expect[k], rel=1e-12, abs=1e-12)


@given(x=st.floats(min_value=-0.05, max_value=0.05), c=st.floats(min_value=0.05, max_value=0.3))
def test_sqrt_of_sum_against_closed_form(x, c):
    # s = sqrt(c^2 + x^2): s' = x/s, s'' = c^2/s^3, s''' = -3 c^2 x / s^5  (Eq 5's alpha_2)
    z = Jet.variable(x, 3)
    s = (c * c + z * z) ** 0.5
    sv = np.sqrt(c * c + x * x)
    expect = [sv, x / sv, c * c / sv**3, -3 * c * c * x / sv**5]
    for k in range(4):
        assert s.derivative(k) == pytest.approx(expect[k], rel=1e-10, abs=1e-10)


def test_mixed_scalar_arithmetic_and_arrays():
    x = np.array([0.5, 1.0, 2.0])
    z = Jet.variable(x, 2)
    f = 3.0 - 2.0 * z + 1.0 / z  # f' = -2 - 1/x^2
    np.testing.assert_allclose(f.derivative(0), 3 - 2 * x + 1 / x)
    np.testing.assert_allclose(f.derivative(1), -2 - 1 / x**2)
    np.testing.assert_allclose(f.derivative(2), 2 / x**3)


def test_power_of_nonpositive_base_is_refused():
    with pytest.raises(ValueError, match="positive"):
        Jet.variable(-1.0, 2) ** 0.5
    with pytest.raises(ValueError, match="order"):
        Jet.variable(1.0, 0)
