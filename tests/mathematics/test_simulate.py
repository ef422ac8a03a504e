"""t3nwr.simulate: the reference simulation's checks, and the closed loop on the paper
scenario with the controller's default parameters (its figures from harness/core/metrics.py,
tested in tests/core/test_metrics.py)."""
import numpy as np
import pytest

from t3nwr.baselines import SMCController
from t3nwr.control import ControllerParams
from t3nwr.controller import InitialState, T3Law
from t3nwr.model import Plant
from t3nwr.paper import TABLE2_PROPOSED
from t3nwr.simulate import COLUMNS, simulate, simulate_sampled

from harness.core.metrics import SIMULATE_TRACKING, tracking_rmse

PAPER = TABLE2_PROPOSED


def late_max(result, t_from=10.0):
    m = result.time >= t_from
    return [float(np.max(np.abs(result.columns[f"e{i}"][m]))) for i in (1, 2, 3)]


# --- the checks of simulate -----------------------------------------------------
@pytest.mark.parametrize("stop,step", [(0.0105, 1e-3), (1.0, 0.3), (0.0, 1e-3)])
def test_a_stop_that_is_not_a_whole_number_of_steps_is_refused(stop, step):
    with pytest.raises(ValueError, match="whole number of steps"):
        simulate(stop=stop, step=step)


def test_a_short_run_records_every_communication_point_and_streams_it():
    rows = []
    r = simulate(stop=0.01, step=1e-3, on_row=lambda t, values: rows.append((t, values.copy())))
    assert r.ok and r.message == "completed"
    np.testing.assert_allclose(r.time, np.arange(11) * 1e-3)
    assert list(r.columns) == list(COLUMNS)
    assert [t for t, _ in rows] == pytest.approx(r.time.tolist())
    np.testing.assert_array_equal(np.array([v for _, v in rows]),
                                  np.column_stack([r.columns[n] for n in COLUMNS]))
    assert r.wall_s > 0


def test_a_run_that_diverges_says_where():
    """A plant whose x3 blows up overflows; the record ends there, ok False."""
    plant = Plant(disturbance=lambda t: 1e300 * np.exp(50.0 * t))
    r = simulate(plant=plant, stop=1.0)
    assert not r.ok and r.message.startswith("diverged at t = ")
    assert len(r.time) < 1001 and all(len(c) == len(r.time) for c in r.columns.values())


def test_simulate_sampled_records_the_loop_of_the_fmus():
    r = simulate_sampled(SMCController(), stop=0.01)
    assert r.ok and len(r.time) == 11
    e = np.column_stack([r.columns[f"e{i}"] for i in (1, 2, 3)])
    x = np.column_stack([r.columns[f"x{i}"] for i in (1, 2, 3)])
    xd = np.column_stack([r.columns[f"x{i}d"] for i in (1, 2, 3)])
    np.testing.assert_array_equal(e, x - xd)


# --- the closed loop on the paper scenario -------------------------------------------------
@pytest.fixture(scope="module")
def paper_run():
    return simulate(T3Law(), Plant(), stop=20.0, step=1e-3)


@pytest.mark.slow
def test_paper_scenario_runs_20s_without_nan(paper_run):
    assert paper_run.ok, paper_run.message
    assert paper_run.time[-1] == pytest.approx(20.0)
    for name, col in paper_run.columns.items():
        assert np.all(np.isfinite(col)), name


@pytest.mark.slow
def test_paper_scenario_controls_bounded(paper_run):
    assert np.max(np.abs(paper_run.columns["u1"])) <= 5.0
    assert np.max(np.abs(paper_run.columns["u2"])) <= 30.0


@pytest.mark.slow
def test_paper_scenario_beats_table2_proposed_row(paper_run):
    rmse = tracking_rmse(paper_run, SIMULATE_TRACKING)
    for key, target in PAPER.items():
        assert rmse[key] <= target, (key, rmse[key], target)


@pytest.mark.slow
def test_paper_scenario_errors_below_0p1_after_10s(paper_run):
    assert max(late_max(paper_run)) < 0.1
    # and they keep shrinking: the last second is tighter still
    assert max(late_max(paper_run, 19.0)) < 0.02


def test_printed_surface_diverges():
    """docs/paper-deviations.md, defect 1: psi1 = x2e + x3e has unstable zero dynamics."""
    r = simulate(T3Law(ControllerParams(printed_surface=True)), stop=20.0)
    diverged = (not r.ok) or max(late_max(r)) > 1.0
    assert diverged


@pytest.mark.slow
def test_observer_feedforward_is_what_makes_x3e_small(paper_run):
    r = simulate(T3Law(ControllerParams(feedforward_observer=False)), stop=20.0)
    assert r.ok
    assert (tracking_rmse(r, SIMULATE_TRACKING)["x3e"]
            > 1.5 * tracking_rmse(paper_run, SIMULATE_TRACKING)["x3e"])
    assert late_max(r)[2] > 2.0 * late_max(paper_run)[2]


@pytest.mark.slow
def test_reference_through_zero_channel_gain_tracks():
    """From x1d(0) = 0.9 the x3 channel's gain g_d = u1d + 3 (1 - x1d^2) passes zero near
    x1d = 1.155 in the first second: the law stays bounded there and tracks after."""
    r = simulate(T3Law(), Plant(), x0=(1.4, 0.5, 0.5),
                 init=InitialState(xd=(0.9, 0.0, 0.0)), stop=12.0)
    assert r.ok, r.message
    g_d = (1.0 - np.exp(-2.0 * r.time)) + 3.0 * (1.0 - r.columns["x1d"] ** 2)
    assert g_d[0] > 0 > g_d[-1]
    assert max(np.abs(r.columns["u1"]).max(), np.abs(r.columns["u2"]).max()) < 50.0
    assert max(late_max(r)) < 0.01
