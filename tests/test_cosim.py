"""The controller and plant FMUs co-simulated by our masters (harness/master.py, on fmpy),
against the in-process reference simulation of the same mathematics."""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.studies.convergence import STEPS, measure, observed_order
from harness.core.master import MASTERS
from harness.engines.master import simulate_system
from t3nwr.simulate import PAPER_TABLE2, simulate

PAPER = dict(zip(("x1e", "x2e", "x3e"), PAPER_TABLE2["proposed"][:3]))


def errors(cols):
    return np.stack([cols[f"controller.e{i}"] for i in (1, 2, 3)], axis=1)


def states(cols):
    return np.stack([cols[f"plant.x{i}"] for i in (1, 2, 3)], axis=1)


def late_max(t, cols, t_from=10.0):
    return float(np.abs(errors(cols)[t >= t_from]).max())


@pytest.fixture(scope="module")
def system(dist):
    paper = load_config(PAPER_CONFIG, dist)
    return paper


@pytest.fixture(scope="module")
def paper_runs(system):
    """20 s at 1 ms: the reference simulation and each master."""
    ref = simulate(stop=20.0, step=1e-3)
    return ref, {m: simulate_system(system, m, 20.0, 1e-3) for m in MASTERS}


@pytest.mark.parametrize("master", MASTERS)
def test_cosim_rmse_within_2_percent_of_reference(paper_runs, master):
    ref, runs = paper_runs
    t, cols, _ = runs[master]
    assert t[-1] == pytest.approx(20.0) and len(t) == 20001
    rmse = np.sqrt(np.mean(errors(cols) ** 2, axis=0))
    for i, key in enumerate(("x1e", "x2e", "x3e")):
        assert rmse[i] == pytest.approx(ref.rmse()[key], rel=0.02), key


@pytest.mark.parametrize("master", MASTERS)
def test_cosim_meets_the_reference_bounds(paper_runs, master):
    _, runs = paper_runs
    t, cols, _ = runs[master]
    rmse = np.sqrt(np.mean(errors(cols) ** 2, axis=0))
    assert all(rmse[i] <= PAPER[k] for i, k in enumerate(PAPER)), rmse
    assert late_max(t, cols) < 0.1
    assert all(np.all(np.isfinite(c)) for c in cols.values())


def test_recorded_errors_are_plant_minus_reference_at_the_same_instant(paper_runs):
    _, runs = paper_runs
    t, cols, _ = runs["gauss-seidel"]
    xd = np.stack([cols[f"controller.x{i}d"] for i in (1, 2, 3)], axis=1)
    assert np.array_equal(errors(cols), states(cols) - xd)


def test_masters_differ_in_the_control_the_plant_holds(system):
    """Jacobi steps the plant with u(t), Gauss-Seidel (controller first) with u(t + h):
    x1' = u1 makes that exact in x1 after one step."""
    h = 1e-3
    _, jac, _ = simulate_system(system, "jacobi", 2 * h, h)
    _, gs, _ = simulate_system(system, "gauss-seidel", 2 * h, h)
    assert jac["plant.x1"][1] == pytest.approx(2.5 + h * jac["controller.u1"][0], abs=1e-14)
    assert gs["plant.x1"][1] == pytest.approx(2.5 + h * gs["controller.u1"][1], abs=1e-14)
    assert gs["controller.u1"][1] != gs["controller.u1"][0]


@pytest.fixture(scope="module")
def convergence(system):
    return measure(system)


@pytest.mark.parametrize("master", MASTERS)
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


def test_jacobi_and_gauss_seidel_approach_each_other(convergence):
    gap = [np.abs(convergence[("jacobi", h)][1] - convergence[("gauss-seidel", h)][1])[:, 0].max()
           for h in STEPS]
    assert gap[-1] > 0, "the two masters must differ at a finite step"
    assert all(b < a for a, b in zip(gap, gap[1:])), gap


def plant_first(dist):
    system = load_config(PAPER_CONFIG, dist)
    system.order = ["plant", "controller"]
    return system


def test_plant_first_gauss_seidel_tracks(dist):
    """Our master tells the controller that its input is the plant state at t + h."""
    t, cols, _ = simulate_system(plant_first(dist), "gauss-seidel", 12.0, 1e-3)
    assert late_max(t, cols) < 0.1


def test_plant_first_without_the_sample_lead_shows_the_timing_error(dist):
    """SCENARIO.md defect 7: a measurement one step ahead of the reference gives a false x3
    error of about x3d' h, which the loop turns into a real one (x3d' ~ -0.65 per ms at 6 s)."""
    settings = {("controller", "input_sample_lead"): 0.0}
    t, cols, _ = simulate_system(plant_first(dist), "gauss-seidel", 7.0, 1e-3, settings)
    assert np.abs(cols["controller.e3"][t >= 5.0]).max() > 0.2
