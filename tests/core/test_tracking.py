"""harness/core/tracking.py: the one definition of tracking error (actual minus reference at
the same communication point) and its RMSE (harness/core/metrics.py)."""
import math

import numpy as np
import pytest

from harness.core.metrics import rmse
from harness.core.tracking import Tracked, measured_errors, missing_columns, true_errors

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
