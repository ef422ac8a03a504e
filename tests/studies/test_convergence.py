"""harness/studies/convergence.py: the co-simulation converges to the in-process reference as
the communication step shrinks, for each master; and the observed order it reports."""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.core.algorithm import MASTERS
from harness.studies.convergence import FINE, GRID, STEPS, measure, observed_order


@pytest.fixture(scope="module")
def system(dist):
    return load_config(PAPER_CONFIG, dist)


@pytest.fixture(scope="module")
def convergence(system):
    return measure(system)


@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.slow
def test_each_master_converges_to_the_reference(convergence, master):
    rms = np.array([convergence[(master, h)][0] for h in STEPS])   # rows: steps, cols: x1..x3
    # x1' = u1 with u held over the step: the first order of a zero-order hold, each halving
    halving = np.log2(rms[:-1, 0] / rms[1:, 0])
    assert np.all((halving > 0.8) & (halving < 1.2)), halving
    # x2 and x3 pass through the terminal (fractional-power) surfaces, whose response to a
    # perturbation is Hoelder, not Lipschitz: the order is lower and uneven, but the RMSE
    # table converges to the reference's over the 16x range of steps
    table = np.array([convergence[(master, h)][2] for h in STEPS])
    for i in range(3):
        assert observed_order(STEPS, table[:, i]) > 0.5, (i, table[:, i])
    assert np.all(rms[-1] < 0.01), rms[-1]


@pytest.mark.slow
def test_jacobi_and_gauss_seidel_approach_each_other(convergence):
    gap = [np.abs(convergence[("jacobi", h)][1] - convergence[("gauss-seidel", h)][1])[:, 0].max()
           for h in STEPS]
    assert gap[-1] > 0, "the two masters must differ at a finite step"
    assert all(b < a for a, b in zip(gap, gap[1:])), gap


@pytest.mark.parametrize("order", [1.0, 2.0, 0.5])
def test_observed_order_is_the_slope_of_a_power_law(order):
    errors = 3.0 * np.array(STEPS) ** order
    assert observed_order(STEPS, errors) == pytest.approx(order, rel=1e-9)
    assert np.isfinite(observed_order(STEPS, np.zeros(len(STEPS))))    # floored, not -inf


def test_every_step_lands_on_the_common_grid():
    """measure() compares every run on the GRID points: each step and the reference's must
    divide it."""
    for h in STEPS + (FINE,):
        assert GRID / h == pytest.approx(round(GRID / h), abs=1e-9)
    assert len(MASTERS) == 2
