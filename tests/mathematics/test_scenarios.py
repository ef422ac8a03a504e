"""t3nwr.scenarios: the plants the controller was not tuned for, and that it tracks each with
its default parameters."""
import numpy as np
import pytest

from t3nwr.controller import T3Law
from t3nwr.model import Plant
from t3nwr.paper import PLANT_X0
from t3nwr.scenarios import unseen_plants
from t3nwr.simulate import simulate


def late_max(result, t_from=10.0):
    m = result.time >= t_from
    return [float(np.max(np.abs(result.columns[f"e{i}"][m]))) for i in (1, 2, 3)]


UNSEEN = unseen_plants()


def test_each_case_changes_one_thing_of_the_paper_scenario():
    """A changed plant from the paper's x(0), or the paper's plant from x(0) one away."""
    nominal = Plant()
    points = [(t, np.array([2.0 + t, 0.3 * t, -t ** 3]), 1.0, 0.5) for t in (0.5, 3.0, 11.0)]
    for name, (plant, x0) in UNSEEN.items():
        same_plant = all(np.array_equal(plant.derivatives(t, x, u1, u2),
                                        nominal.derivatives(t, x, u1, u2))
                         for t, x, u1, u2 in points)
        if name.startswith("x0 "):
            assert same_plant, name
            offset = 1.0 if "above" in name else -1.0
            assert x0 == tuple(v + offset for v in PLANT_X0), name
        else:
            assert not same_plant, name
            assert x0 == PLANT_X0, name


@pytest.mark.parametrize("case", list(UNSEEN))
@pytest.mark.slow
def test_unseen_plant_tracks_with_default_parameters(case):
    plant, x0 = UNSEEN[case]
    r = simulate(T3Law(), plant, x0=x0, stop=20.0, step=1e-3)
    assert r.ok, r.message
    assert max(late_max(r)) < 0.1, late_max(r)
