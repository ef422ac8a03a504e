"""The closed loop of the reference simulation on the paper scenario and on plants the
controller was not tuned for, with the controller's default parameters."""
import numpy as np
import pytest

from t3nwr.control import ControllerParams
from t3nwr.controller import T3Controller
from t3nwr.model import Plant
from t3nwr.scenarios import unseen_plants
from t3nwr.simulate import PAPER_TABLE2, simulate

PAPER = dict(zip(("x1e", "x2e", "x3e"), PAPER_TABLE2["proposed"][:3]))


def late_max(result, t_from=10.0):
    m = result.time >= t_from
    return [float(np.max(np.abs(result.columns[f"e{i}"][m]))) for i in (1, 2, 3)]


@pytest.fixture(scope="module")
def paper_run():
    return simulate(T3Controller(), Plant(), stop=20.0, step=1e-3)


def test_paper_scenario_runs_20s_without_nan(paper_run):
    assert paper_run.ok, paper_run.message
    assert paper_run.time[-1] == pytest.approx(20.0)
    for name, col in paper_run.columns.items():
        assert np.all(np.isfinite(col)), name


def test_paper_scenario_controls_bounded(paper_run):
    assert np.max(np.abs(paper_run.columns["u1"])) <= 5.0
    assert np.max(np.abs(paper_run.columns["u2"])) <= 30.0


def test_paper_scenario_beats_table2_proposed_row(paper_run):
    rmse = paper_run.rmse()
    for key, target in PAPER.items():
        assert rmse[key] <= target, (key, rmse[key], target)


def test_paper_scenario_errors_below_0p1_after_10s(paper_run):
    assert max(late_max(paper_run)) < 0.1
    # and they keep shrinking: the last second is tighter still
    assert max(late_max(paper_run, 19.0)) < 0.02


UNSEEN = unseen_plants()


@pytest.mark.parametrize("case", list(UNSEEN))
def test_unseen_plant_tracks_with_default_parameters(case):
    plant, x0 = UNSEEN[case]
    r = simulate(T3Controller(), plant, x0=x0, stop=20.0, step=1e-3)
    assert r.ok, r.message
    assert max(late_max(r)) < 0.1, late_max(r)


def test_printed_surface_diverges():
    """SCENARIO.md defect 1: psi1 = x2e + x3e has unstable zero dynamics."""
    r = simulate(T3Controller(ControllerParams(printed_surface=True)), stop=20.0)
    diverged = (not r.ok) or max(late_max(r)) > 1.0
    assert diverged


def test_observer_feedforward_is_what_makes_x3e_small(paper_run):
    r = simulate(T3Controller(ControllerParams(feedforward_observer=False)), stop=20.0)
    assert r.ok
    assert r.rmse()["x3e"] > 1.5 * paper_run.rmse()["x3e"]
    assert late_max(r)[2] > 2.0 * late_max(paper_run)[2]


def test_reference_through_zero_channel_gain_stays_finite():
    """From x1d(0) = 0 the x3 channel's gain g_d = u1d + 3 (1 - x1d^2) crosses zero near
    x1d = 1.2: uncontrollable there, but the law must stay finite (min_channel_gain)."""
    from t3nwr.controller import InitialState
    r = simulate(T3Controller(), Plant(), x0=(0.3, 0.2, 0.2),
                 init=InitialState(xd=(0.0, 0.0, 0.0)), stop=3.0)
    assert r.ok, r.message
    assert all(np.all(np.isfinite(c)) for c in r.columns.values())
