"""t3nwr.observer: the sliding-mode disturbance observer of eqs. 33-35."""
import math

import numpy as np
import pytest

from t3nwr import observer
from t3nwr.control import ControllerParams
from t3nwr.powers import sig_pow_value
from t3nwr.integrate import rk4_step


def test_observer_estimates_unknown_part_of_x3_rate():
    """x3' = f_true + x2 u1 + phi(t) with f_hat wrong by a constant: phi_hat -> the residual."""
    p = ControllerParams()
    x2, u1, f_hat = 0.7, 1.2, -3.0

    def residual(t):
        return 1.5 + 0.5 * math.sin(0.3 * t)

    def rhs(t, y):
        x3, eta = y
        s = eta - x3
        return np.array([f_hat + residual(t) + x2 * u1, observer.eta_rate(observer.disturbance_estimate(s, p), f_hat, x2, u1)])

    y, t, h = np.array([0.5, 0.6]), 0.0, 1e-3
    errs = []
    while t < 5.0:
        y = rk4_step(rhs, t, y, h)
        t += h
        if t > 2.0:
            errs.append(observer.disturbance_estimate(y[1] - y[0], p) - residual(t))
    assert max(abs(e) for e in errs) < 0.02


@pytest.mark.parametrize("s", [-2.0, -0.3, 0.0, 1e-4, 0.7, 5.0])
def test_injection_is_eq34s_and_the_estimate_its_negative(s):
    p = ControllerParams()
    expected = p.k * s + p.mu * math.tanh(s) + p.epsilon * sig_pow_value(s, p.a0 / p.b0)
    assert observer.correction(s, p) == pytest.approx(expected, rel=1e-15, abs=1e-300)
    assert observer.disturbance_estimate(s, p) == -observer.correction(s, p)
    assert observer.correction(-s, p) == -observer.correction(s, p)      # odd


def test_surface_rate_is_the_estimation_error():
    """Eq. 40: with eta' of eq. 34 and x3' = f_hat + x2 u1 + phi, s' = phi_hat - phi."""
    p = ControllerParams()
    for s, f_hat, x2, u1, phi in [(0.3, -2.0, 0.5, 1.1, 2.4), (-1.2, 150.0, -3.0, 0.2, -0.7)]:
        phi_hat = observer.disturbance_estimate(s, p)
        s_rate = observer.eta_rate(phi_hat, f_hat, x2, u1) - (f_hat + x2 * u1 + phi)
        assert s_rate == pytest.approx(phi_hat - phi, rel=1e-12, abs=1e-12)
