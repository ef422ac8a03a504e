"""harness/core/tracking.py: the one definition of tracking error (actual minus reference at
the same communication point), its RMSE, and the running RMSE the result writer keeps."""
import math

import numpy as np
import pytest

from harness.core.tracking import (RunningRmse, Tracked, measured_errors, missing_columns,
                                   rmse, true_errors)

RNG = np.random.default_rng(3)
TRACKING = [Tracked("x1e", "plant.x1", "controller.x1d", "controller.e1"),
            Tracked("x2e", "plant.x2", "controller.x2d"),
            Tracked("x3e", "plant.x3", "controller.x3d", "controller.e3")]


def columns(rows=50):
    names = ["plant.x1", "plant.x2", "plant.x3", "controller.x1d", "controller.x2d",
             "controller.x3d", "controller.e1", "controller.e3", "controller.u1"]
    return {name: RNG.normal(0.0, 2.0, rows) for name in names}


def test_describe_names_the_columns():
    assert TRACKING[0].describe() == {"actual": "plant.x1", "reference": "controller.x1d",
                                      "measured": "controller.e1"}
    assert TRACKING[1].describe() == {"actual": "plant.x2", "reference": "controller.x2d"}


def test_true_errors_are_actual_minus_reference():
    cols = columns()
    e = true_errors(cols, TRACKING)
    assert e.shape == (50, 3)
    assert np.array_equal(e[:, 1], cols["plant.x2"] - cols["controller.x2d"])
    assert np.array_equal(e[:, 2], cols["plant.x3"] - cols["controller.x3d"])


def test_measured_errors_are_the_named_columns_only():
    cols = columns()
    m = measured_errors(cols, TRACKING)
    assert m.shape == (50, 2)
    assert np.array_equal(m, np.stack([cols["controller.e1"], cols["controller.e3"]], axis=1))
    assert measured_errors(cols, [Tracked("x2e", "plant.x2", "controller.x2d")]) is None


def test_rmse_of_known_columns_and_inf_where_it_overflows():
    errors = np.array([[3.0, 1.0], [-4.0, 1.0], [0.0, -1.0], [1.0, 1e200]])
    got = rmse(errors)
    assert got[0] == pytest.approx(math.sqrt(26.0 / 4), rel=1e-15)
    assert got[1] == math.inf


def test_missing_columns_in_the_order_the_tracking_names_them():
    have = ["plant.x1", "controller.x1d", "plant.x3"]
    assert missing_columns(have, TRACKING) == ["controller.e1", "plant.x2", "controller.x2d",
                                               "controller.x3d", "controller.e3"]
    assert missing_columns(list(columns()), TRACKING) == []
    assert missing_columns([], []) == []


def test_running_rmse_over_rows_is_rmse_of_the_true_and_measured_errors():
    cols = columns(200)
    names = list(cols)
    running = RunningRmse(names, TRACKING)
    assert all(math.isnan(v) for v in running.true().values())     # before any row
    for k in range(200):
        running.add([cols[name][k] for name in names])
    assert running.rows == 200
    true = rmse(true_errors(cols, TRACKING))
    assert list(running.true()) == ["x1e", "x2e", "x3e"]
    assert list(running.true().values()) == pytest.approx(true, rel=1e-12)
    measured = rmse(measured_errors(cols, TRACKING))
    assert list(running.measured()) == ["x1e", "x3e"]
    assert list(running.measured().values()) == pytest.approx(measured, rel=1e-12)


def test_running_rmse_takes_rows_in_any_column_order_and_diverges_to_inf():
    names = ["controller.x1d", "junk", "plant.x1"]
    running = RunningRmse(names, [Tracked("x1e", "plant.x1", "controller.x1d")])
    running.add([1.0, 99.0, 4.0])
    running.add([0.0, -99.0, 1.0])
    assert running.true() == {"x1e": pytest.approx(math.sqrt((9.0 + 1.0) / 2))}
    assert running.measured() == {}
    running.add([0.0, 0.0, 1e200])
    assert running.true()["x1e"] == math.inf
