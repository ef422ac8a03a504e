"""Plant FMUs the controller was not tuned for (the unseen plants of the reference tests, as
parameters of NWRPlant.fmu), co-simulated for the whole 20 s with the controller's defaults."""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.engines.master import simulate_system
from harness.engines.reference import build
from harness.studies.unseen_plants import FMU_SETTINGS
from t3nwr.scenarios import unseen_plants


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
def test_unseen_plant_fmus_are_tracked_with_default_gains(dist, name):
    system = load_config(PAPER_CONFIG, dist)
    t, cols, _ = simulate_system(system, "gauss-seidel", 20.0, 1e-3, FMU_SETTINGS[name])
    e = np.stack([cols[f"controller.e{i}"] for i in (1, 2, 3)], axis=1)
    assert np.all(np.isfinite(e)) and t[-1] == pytest.approx(20.0)
    assert np.abs(e[t >= 10.0]).max() < 0.1, name
