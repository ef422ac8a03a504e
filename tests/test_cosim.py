"""The controller and plant FMUs co-simulated by our masters (harness/master.py, on fmpy),
against the in-process reference simulation of the same mathematics."""
import math

import numpy as np
import pytest

from harness.config import PAPER_CONFIG, load_config
from harness.master import MASTERS, simulate_system
from harness.reference_engine import build
from harness.unseen_plants import FMU_SETTINGS
from t3nwr.scenarios import unseen_plants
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


STEPS = (8e-3, 4e-3, 2e-3, 1e-3, 5e-4)


@pytest.fixture(scope="module")
def convergence(system):
    """For each master and step over 3 s: the RMS deviation of the plant state from a fine
    reference simulation (2.5e-4 s) on a common 8 ms grid, the state on that grid, and the
    difference of the RMSE table from the reference's."""
    stop = 3.0
    ref = simulate(stop=stop, step=2.5e-4)
    grid = np.arange(0, int(round(stop / 8e-3)) + 1)
    ref_x = np.stack([ref.columns[f"x{i}"] for i in (1, 2, 3)], axis=1)[grid * 32]
    ref_rmse = np.array(list(ref.rmse().values()))
    out = {}
    for master in MASTERS:
        for h in STEPS:
            t, cols, _ = simulate_system(system, master, stop, h)
            x = states(cols)[grid * int(round(8e-3 / h))]
            rmse = np.sqrt(np.mean(errors(cols) ** 2, axis=0))
            out[(master, h)] = (np.sqrt(np.mean((x - ref_x) ** 2, axis=0)), x,
                                np.abs(rmse - ref_rmse))
    return out


def observed_order(steps, errs):
    """Least-squares slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(errs), 1)[0])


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


def test_fmu_settings_are_the_unseen_plants_of_the_reference(dist):
    """harness/unseen_plants.py's FMU settings build the same plants as t3nwr.scenarios."""
    for name, settings in FMU_SETTINGS.items():
        _, plant, x0, _ = build(settings)
        expected, expected_x0 = unseen_plants()[name]
        assert x0 == tuple(expected_x0), name
        for t, x, u in ((0.3, (2.5, 0.5, 0.5), (3.0, -2.0)), (7.0, (8.0, 6.0, -300.0), (1.0, 1.0))):
            assert np.allclose(plant.derivatives(t, x, *u), expected.derivatives(t, x, *u),
                               rtol=1e-14), name


@pytest.mark.parametrize("name", list(FMU_SETTINGS))
def test_unseen_plant_fmus_are_tracked_with_default_gains(system, name):
    t, cols, _ = simulate_system(system, "gauss-seidel", 12.0, 1e-3, FMU_SETTINGS[name])
    assert late_max(t, cols) < 0.1, name
    assert math.isfinite(float(np.abs(errors(cols)).max()))
