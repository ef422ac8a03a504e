"""harness/studies/metrics.py: what the studies measure of a run, defined once: the true
tracking error's RMSE, the largest error after the transient, whether the run tracks."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from harness.core.tracking import Tracked
from harness.studies.metrics import (SIMULATE_TRACKING, T_LATE, late, result_summary,
                                     tracking_summary)

TRACKING = [Tracked("ae", "p.a", "c.ad"), Tracked("be", "p.b", "c.bd", "c.e")]


def test_the_late_window_starts_at_10_s_or_halfway_through_a_short_run():
    t = np.arange(0, 21) * 1.0
    assert T_LATE == 10.0
    assert np.flatnonzero(late(t))[0] == 10 and late(t).sum() == 11
    assert np.array_equal(late(t, stop=20.0), late(t))
    assert np.array_equal(late(t, stop=40.0), late(t))
    assert np.flatnonzero(late(t, stop=6.0))[0] == 3             # from stop / 2
    assert late([9.999, 10.0]).tolist() == [False, True]


def known():
    """5 rows at t = 0, 5, 10, 15, 20; errors ae = (3, -4, 0, 1, -2), be = (0, 0, .5, -.5, .5)."""
    t = np.arange(5) * 5.0
    cols = {"p.a": np.array([3.0, -4.0, 0.0, 1.0, -2.0]) + 7.0, "c.ad": np.full(5, 7.0),
            "p.b": np.array([0.0, 0.0, 0.5, -0.5, 0.5]), "c.bd": np.zeros(5),
            "c.e": np.full(5, 99.0)}               # the measured error: not what is reported
    return t, cols


def test_tracking_summary_of_a_known_run():
    t, cols = known()
    e, summary = tracking_summary(t, cols, TRACKING, stop=20.0, bound=2.5)
    assert e.shape == (5, 2) and e[:, 0].tolist() == [3.0, -4.0, 0.0, 1.0, -2.0]
    assert summary["rmse"] == pytest.approx({"ae": math.sqrt(30.0 / 5),
                                             "be": math.sqrt(0.75 / 5)}, rel=1e-15)
    assert summary["late_max_abs_e"] == 2.0            # t >= 10: |ae| reaches 2
    assert summary["tracks"] is True
    assert tracking_summary(t, cols, TRACKING, bound=2.0)[1]["tracks"] is False   # < bound
    assert "tracks" not in tracking_summary(t, cols, TRACKING)[1]


def test_a_run_that_ended_before_the_late_window_has_no_late_error():
    t, cols = known()
    short = {k: v[:2] for k, v in cols.items()}
    _, summary = tracking_summary(t[:2], short, TRACKING, bound=1.0)
    assert math.isnan(summary["late_max_abs_e"]) and summary["tracks"] is False


def test_result_summary_of_a_reference_simulation():
    t, _ = known()
    e1 = np.array([3.0, -4.0, 0.0, 1.0, -2.0])
    columns = {"x1": e1 + 1.0, "x1d": np.ones(5), "x2": np.zeros(5), "x2d": np.zeros(5),
               "x3": np.zeros(5), "x3d": np.zeros(5)}
    result = SimpleNamespace(time=t, columns=columns, ok=True, message="completed")
    got = result_summary(result)
    assert got["ok"] is True and got["ended"] == "completed"
    assert got["rmse"]["x1e"] == pytest.approx(math.sqrt(30.0 / 5)) and got["rmse"]["x3e"] == 0.0
    assert got["late_max_abs_e"] == 2.0
    failed = result_summary(SimpleNamespace(time=t, columns=columns, ok=False,
                                            message="diverged at t = 15 s"))
    assert failed["ok"] is False and math.isnan(failed["late_max_abs_e"])
    assert failed["ended"] == "diverged at t = 15 s"


def test_simulate_tracking_is_state_minus_reference():
    assert [(x.error, x.actual, x.reference, x.measured) for x in SIMULATE_TRACKING] == [
        (f"x{i}e", f"x{i}", f"x{i}d", f"e{i}") for i in (1, 2, 3)]
