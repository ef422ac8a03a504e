"""t3nwr.powers: the guarded sign-preserving powers sig(z)^p of eqs. 31, 34, 41, 46."""
import numpy as np
import pytest

from t3nwr.powers import sig_pow, sig_pow_value


@pytest.mark.parametrize("p", [0.6, 5 / 9, 5 / 7, 3 / 5])
def test_guarded_power_is_odd_c1_and_exact_outside_guard(p):
    z0 = 1e-3
    for z in (2e-3, 0.5, 3.0, 1e3):
        g, d1, _ = sig_pow(z, p, z0)
        assert g == pytest.approx(z ** p) and d1 == pytest.approx(p * z ** (p - 1))
        assert sig_pow(-z, p, z0)[0] == -g
    # value and slope continuous at the guard radius
    inside, outside = sig_pow(z0 * (1 - 1e-9), p, z0), sig_pow(z0 * (1 + 1e-9), p, z0)
    assert inside[0] == pytest.approx(outside[0], rel=1e-6)
    assert inside[1] == pytest.approx(outside[1], rel=1e-6)
    # bounded slope at the origin (the singular x1e^-0.4 of eq. 31 is guarded)
    assert np.isfinite(sig_pow(0.0, p, z0)[1]) and sig_pow(0.0, p, z0)[0] == 0.0


@pytest.mark.parametrize("z", [-0.7, -4e-4, 1e-4, 0.3, 2.0])
def test_derivatives_match_finite_differences(z):
    p, z0, h = 0.6, 1e-3, 1e-8
    g, d1, d2 = sig_pow(z, p, z0)
    assert d1 == pytest.approx((sig_pow(z + h, p, z0)[0] - sig_pow(z - h, p, z0)[0]) / (2 * h), rel=1e-5)
    assert d2 == pytest.approx((sig_pow(z + h, p, z0)[1] - sig_pow(z - h, p, z0)[1]) / (2 * h), rel=1e-4)


@pytest.mark.parametrize("z", [-3.0, -1e-3, -2e-4, 0.0, 5e-4, 0.8])
def test_value_alone_is_the_first_of_the_three(z):
    for p in (0.6, 5 / 9, 1.0, 1.5):
        assert sig_pow_value(z, p, 1e-3) == sig_pow(z, p, 1e-3)[0]


def test_guarded_power_is_monotone_through_the_guard():
    zs = np.linspace(-3e-3, 3e-3, 2001)
    values = [sig_pow(z, 0.6, 1e-3)[0] for z in zs]
    assert np.all(np.diff(values) > 0)
    assert all(sig_pow(z, 0.6, 1e-3)[1] > 0 for z in zs)
