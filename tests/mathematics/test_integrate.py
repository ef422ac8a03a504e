"""t3nwr.integrate: classical RK4 and its equal substeps."""
import math

import numpy as np
import pytest

from t3nwr.integrate import rk4_over, rk4_step, substeps


def smooth_rhs(t, y):
    """y1' = y2, y2' = -y1 + cos(t) y1 y2 / 4: smooth and nonlinear, time-varying."""
    return np.array([y[1], -y[0] + 0.25 * math.cos(t) * y[0] * y[1]])


def integrate(h, span=2.0):
    y = np.array([1.0, 0.0])
    for i in range(int(round(span / h))):
        y = rk4_step(smooth_rhs, i * h, y, h)
    return y


def test_rk4_step_is_fourth_order():
    """Halving h divides the global error by 2^4 = 16."""
    exact = integrate(1e-4)
    errors = [np.max(np.abs(integrate(h) - exact)) for h in (0.1, 0.05, 0.025)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(14.0 < r < 18.0 for r in ratios), ratios


def test_rk4_step_is_exact_for_a_cubic_in_time():
    """For y' = g(t) RK4 is Simpson's rule, exact for polynomials up to degree 3: y' = 4 t^3
    and y' = 1 are integrated to rounding (y' = 5 t^4 is not)."""
    def rhs(t, y):
        return np.array([4.0 * t ** 3, 1.0, 5.0 * t ** 4])

    y = rk4_step(rhs, 0.5, np.zeros(3), 0.7)
    assert y[0] == pytest.approx(1.2 ** 4 - 0.5 ** 4, rel=1e-14)
    assert y[2] != pytest.approx(1.2 ** 5 - 0.5 ** 5, rel=1e-6)
    assert y[1] == pytest.approx(0.7, rel=1e-15)


def test_rk4_step_does_not_change_its_input():
    y = np.array([1.0, 2.0])
    rk4_step(smooth_rhs, 0.0, y, 0.1)
    assert y.tolist() == [1.0, 2.0]


@pytest.mark.parametrize("h,max_step,n", [(1e-3, 1e-3, 1), (1e-3, 2.5e-4, 4), (1e-3, 3e-4, 4),
                                          (2e-3, 1e-3, 2), (3e-3, 1e-3, 3), (1e-3, 1e-2, 1),
                                          (0.1, 0.03, 4), (1.0, 0.1, 10)])
def test_substeps_are_the_fewest_equal_ones_within_max_step(h, max_step, n):
    count, dt = substeps(h, max_step)
    assert count == n and dt == h / n
    assert dt <= max_step * (1 + 1e-9)
    if n > 1:
        assert h / (n - 1) > max_step        # one fewer would be too long


def test_substeps_forgive_the_rounding_of_h():
    """0.1 + 0.2 is a hair above 0.3: three substeps of 0.1, not four."""
    assert substeps(0.1 + 0.2, 0.1)[0] == 3
    assert substeps(3 * 0.1, 0.1)[0] == 3


@pytest.mark.parametrize("h,max_step", [(1e-3, 1e-3), (1e-2, 2.5e-4), (0.3, 0.07)])
def test_rk4_over_is_n_rk4_steps(h, max_step):
    t, y0 = 0.4, np.array([0.3, -1.2])
    n, dt = substeps(h, max_step)
    y = y0
    for i in range(n):
        y = rk4_step(smooth_rhs, t + i * dt, y, dt)
    assert np.array_equal(rk4_over(smooth_rhs, t, y0, h, max_step), y)
