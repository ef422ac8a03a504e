"""Observer, x1 law and parameter checks, each on its own."""
import math

import numpy as np
import pytest

from t3nwr import observer
from t3nwr.control import ControllerParams, x1_law
from t3nwr.controller import N_FIXED, T3Controller
from t3nwr.simulate import rk4_step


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


def test_x1_law_drives_error_and_rate_to_zero():
    """Eq. 31 on x1e' = u1 - u1d, u1' = v1 with u1d = 1 - exp(-2 t)."""
    p = ControllerParams()

    def rhs(t, y):
        e1, u1 = y
        u1d, du1d = 1 - math.exp(-2 * t), 2 * math.exp(-2 * t)
        return np.array([u1 - u1d, x1_law(e1, u1 - u1d, du1d, p)])

    y, t = np.array([0.5, 3.0]), 0.0
    for _ in range(3000):
        y = rk4_step(rhs, t, y, 1e-3)
        t += 1e-3
    assert abs(y[0]) < 1e-6 and abs(y[1] - (1 - math.exp(-2 * t))) < 1e-5


@pytest.mark.parametrize("bad,match", [
    (dict(k=0.0), "parameter k "), (dict(a0=5.0, b0=5.0), "a0"), (dict(delta=float("nan")), "delta"),
    (dict(rho1=-1.0), "rho1"), (dict(learning_rate=-1.0), "learning_rate"),
])
def test_bad_parameters_are_named(bad, match):
    with pytest.raises(ValueError, match=match):
        T3Controller(ControllerParams(**bad))


def test_fuzzy_weights_stop_at_their_bound():
    """Projection of eq. 24: a weight at the bound does not grow outward, and can come back."""
    c = T3Controller(ControllerParams(fuzzy_parameter_bound=1.0))
    z = c.initial_state(None, (2.5, 0.5, 0.5))
    x = np.array([2.5, 0.5, 0.5])
    free = c.evaluate(0.5, z, x)[0][N_FIXED:]
    moving = np.flatnonzero(free)
    assert moving.size > 0
    z[N_FIXED:] = np.sign(free) * 1.0            # every weight at the bound, pushed outward
    assert not np.any(c.evaluate(0.5, z, x)[0][N_FIXED:])
    z[N_FIXED:] = -np.sign(free) * 1.0           # at the bound, pushed inward: free to move
    assert np.count_nonzero(c.evaluate(0.5, z, x)[0][N_FIXED:]) == moving.size
