"""harness/studies/tune.py: the same search for every controller (a 3 x 3 grid around each
one's first cut), the admissibility rule and the report; on synthetic runs."""
from dataclasses import fields

import pytest

from harness.studies import searched_gains, tune
from harness.studies.runs import BOUND


def test_each_controller_has_a_grid_of_nine_around_its_first_cut():
    assert list(searched_gains.FIRST_CUT) == ["T3Controller", "SMCController", "MPCController",
                                    "T3FLCController"]
    for controller, (params, first_cut) in searched_gains.FIRST_CUT.items():
        assert set(first_cut) <= {f.name for f in fields(params)}, controller
        points = list(searched_gains.grid(controller))
        assert len(points) == 9 and len({tuple(p.items()) for p in points}) == 9
        name = next(iter(first_cut))
        assert sorted({p[name] for p in points}) == pytest.approx(
            [first_cut[name] * f for f in searched_gains.SPREAD])
        assert dict(zip(first_cut, first_cut.values())) in points     # the centre


def test_the_objective_is_the_sum_of_rmses_of_admissible_runs():
    run = {"ended": "completed", "late_max_abs_e": BOUND / 2,
           "rmse": {"x1e": 0.5, "x2e": 0.25, "x3e": 0.125}}
    assert tune.objective(run) == 0.875
    assert tune.objective({**run, "late_max_abs_e": BOUND}) is None
    assert tune.objective({"ended": "error: discard", "tracks": False}) is None


def test_defaults_are_the_dataclass_defaults_of_the_searched_gains():
    assert searched_gains.defaults("SMCController").keys() == {"surface_gain", "reaching_gain"}
    for controller, (params, first_cut) in searched_gains.FIRST_CUT.items():
        assert searched_gains.defaults(controller) == {f.name: f.default for f in fields(params)
                                             if f.name in first_cut}


def test_report_marks_the_best_and_says_whether_the_defaults_are_it():
    best = {"gains": {"a": 1.0}, "objective": 0.5, "ended": "completed",
            "rmse": {"x1e": 0.1, "x2e": 0.2, "x3e": 0.2}, "late_max_abs_e": 0.01}
    other = {"gains": {"a": 2.5}, "objective": None, "ended": "error: discard", "rmse": None,
             "late_max_abs_e": None}
    summary = {"C": {"runs": [best, other], "best": best, "defaults": {"a": 2.5},
                     "defaults_are_best": False}}
    text = tune.report(summary)
    assert "| C | a = 1 | 0.1000, 0.2000, 0.2000 | 0.01 | 0.5000 **best** |" in text
    assert "| C | a = 2.5 | error: discard | - | not admissible |" in text
    assert text.endswith("C: best {'a': 1.0}; defaults {'a': 2.5}: DIFFERENT from the best")
