"""harness/studies/unseen_plants.py: the unseen plants of t3nwr.scenarios, and the same cases
as parameters of the plant FMU (FMU_SETTINGS, co-simulated in
tests/fmus/test_unseen_plant_fmus.py)."""
import numpy as np

from harness.engines.reference import build
from harness.studies import unseen_plants as study
from t3nwr.scenarios import unseen_plants


def test_fmu_settings_are_the_unseen_plants_of_the_reference():
    """The study's FMU settings build the same plants as t3nwr.scenarios."""
    for name, settings in study.FMU_SETTINGS.items():
        _, plant, x0, _ = build(settings)
        expected, expected_x0 = unseen_plants()[name]
        assert x0 == tuple(expected_x0), name
        for t, x, u in ((0.3, (2.5, 0.5, 0.5), (3.0, -2.0)), (7.0, (8.0, 6.0, -300.0), (1.0, 1.0))):
            assert np.allclose(plant.derivatives(t, x, *u), expected.derivatives(t, x, *u),
                               rtol=1e-14), name


def test_every_unseen_plant_but_the_sum_of_sines_has_fmu_settings():
    """The FMU engines run the same table as the reference one; the plant FMU has one sine
    term, so '3 sin(0.5 t) + 3 cos(0.3 t)' is the reference's alone."""
    assert set(unseen_plants()) - set(study.FMU_SETTINGS) == {"3 sin(0.5 t) + 3 cos(0.3 t)"}
    assert set(study.FMU_SETTINGS) <= set(unseen_plants())
    assert all(fmu == "plant" for settings in study.FMU_SETTINGS.values()
               for fmu, _ in settings)


def test_run_case_is_the_study_of_one_named_plant(monkeypatch):
    """run_case(name) simulates that plant from its x0, 20 s at 1 ms, and summarises it."""
    seen = {}

    def fake_simulate(controller, plant, x0, stop, step):
        seen.update(plant=plant, x0=x0, stop=stop, step=step)
        return "result"

    monkeypatch.setattr(study, "simulate", fake_simulate)
    monkeypatch.setattr(study, "simulate_summary", lambda r: {"summary of": r})
    name, summary = study.run_case("disturbance x2")
    plant, x0 = unseen_plants()["disturbance x2"]
    assert (name, summary) == ("disturbance x2", {"summary of": "result"})
    assert (seen["stop"], seen["step"], tuple(seen["x0"])) == (20.0, 1e-3, tuple(x0))
    assert np.array_equal(seen["plant"].derivatives(7.0, (8.0, 6.0, -300.0), 1.0, 1.0),
                          plant.derivatives(7.0, (8.0, 6.0, -300.0), 1.0, 1.0))
