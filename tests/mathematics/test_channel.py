"""t3nwr.channel: the regularised inverse of the x3 channel's gain that every x2/x3 law
divides by."""
import numpy as np
import pytest

from t3nwr.channel import DEFAULT_THRESHOLD, divide, free_weight, inverse, inverse_slope

G0 = 6.0
INSIDE = np.linspace(-0.999 * G0, 0.999 * G0, 401)


@pytest.mark.parametrize("g", [G0, -G0, 9.0, -9.0, 1234.5, -0.5 * 1e6])
def test_inverse_is_one_over_g_at_and_above_the_threshold(g):
    assert inverse(g, G0) == 1.0 / g
    assert inverse_slope(g, G0) == -1.0 / (g * g)
    assert free_weight(g, G0) == 0.0


def test_inverse_is_odd_of_the_sign_of_g_zero_at_zero_and_bounded():
    n = np.array([inverse(g, G0) for g in INSIDE])
    assert inverse(0.0, G0) == 0.0 and free_weight(0.0, G0) == 1.0
    assert all(inverse(-g, G0) == -inverse(g, G0) for g in INSIDE)
    assert np.all(np.sign(n) == np.sign(INSIDE))
    assert np.abs(n).max() < 1.25 / G0          # the largest x2e the law asks per unit r


def test_authority_and_free_weight_add_to_one():
    for g in np.concatenate([INSIDE, [G0, -7.0, 50.0]]):
        assert g * inverse(g, G0) + free_weight(g, G0) == pytest.approx(1.0, abs=1e-15)
        assert 0.0 <= free_weight(g, G0) <= 1.0


def test_slope_is_the_derivative_of_the_inverse():
    h = 1e-6
    for g in np.concatenate([INSIDE, [-8.0, 7.5, 20.0]]):
        numeric = (inverse(g + h, G0) - inverse(g - h, G0)) / (2 * h)
        assert inverse_slope(g, G0) == pytest.approx(numeric, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("edge", [G0, -G0])
def test_twice_continuously_differentiable_at_the_threshold(edge):
    """n, n' and n'' of the polynomial inside meet those of 1/g at |g| = g0."""
    h = 1e-4
    below, above = edge - np.sign(edge) * h, edge + np.sign(edge) * h
    assert inverse(below, G0) == pytest.approx(inverse(above, G0), rel=1e-3)
    assert inverse_slope(below, G0) == pytest.approx(inverse_slope(above, G0), rel=1e-3)
    curvature = lambda g: (inverse_slope(g + 1e-7, G0) - inverse_slope(g - 1e-7, G0)) / 2e-7  # noqa: E731
    assert curvature(below) == pytest.approx(curvature(above), rel=1e-2)


def test_the_default_threshold_leaves_the_paper_reference_on_one_over_g():
    """Along the paper's reference |g_d| >= 9 (docs/paper-deviations.md)."""
    assert DEFAULT_THRESHOLD < 9.0


def test_divide_is_the_quotient_at_and_above_the_threshold_and_regularised_below():
    assert divide(3.0, 7.0, G0) == 3.0 / 7.0 and divide(3.0, -6.0, G0) == 3.0 / -6.0
    assert divide(3.0, 2.0, G0) == 3.0 * inverse(2.0, G0)
    assert divide(3.0, 0.0, G0) == 0.0
