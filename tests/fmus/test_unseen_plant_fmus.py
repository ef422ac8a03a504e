"""Plant FMUs the controller was not tuned for (the unseen plants of the reference tests, as
parameters of NWRPlant.fmu: harness/studies/unseen_plants.py's FMU_SETTINGS), co-simulated for
the whole 20 s with the controller's defaults."""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.engines.execution import run
from harness.studies.unseen_plants import FMU_SETTINGS


@pytest.mark.slow
@pytest.mark.parametrize("name", list(FMU_SETTINGS))
@pytest.mark.slow
def test_unseen_plant_fmus_are_tracked_with_default_gains(dist, name):
    system = load_config(PAPER_CONFIG, dist)
    result = run(system, "master", 20.0, 1e-3, settings=FMU_SETTINGS[name], echo=None).check()
    t, cols = result.time, result.columns
    e = np.stack([cols[f"controller.e{i}"] for i in (1, 2, 3)], axis=1)
    assert np.all(np.isfinite(e)) and t[-1] == pytest.approx(20.0)
    assert np.abs(e[t >= 10.0]).max() < 0.1, name
