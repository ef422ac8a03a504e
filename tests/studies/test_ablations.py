"""harness/studies/ablations.py: the ablations of the proposed controller; each variant is a
valid controller of the package (the runs are `t3nwr ablations`'s, 20 s each)."""
import pytest

from harness.studies import ablations
from t3nwr.control import ControllerParams
from t3nwr.controller import T3Law


@pytest.mark.parametrize("name", list(ablations.VARIANTS))
def test_every_variant_is_a_controller_of_the_package(name):
    overrides, prior = ablations.VARIANTS[name]
    params = ControllerParams(**overrides)
    for key, value in overrides.items():
        assert getattr(params, key) == value and getattr(ControllerParams(), key) != value
    T3Law(params, f_prior=prior)


def test_the_defaults_come_first_and_each_other_variant_changes_one_thing():
    variants = list(ablations.VARIANTS.values())
    assert variants[0] == ({}, "reference")
    for overrides, prior in variants[1:]:
        assert len(overrides) + (prior != "reference") == 1


def test_run_case_simulates_the_variant_for_20_s(monkeypatch):
    seen = {}

    def fake_simulate(controller, stop, step):
        seen.update(controller=controller, stop=stop, step=step)
        return "result"

    monkeypatch.setattr(ablations, "simulate", fake_simulate)
    monkeypatch.setattr(ablations, "simulate_summary", lambda r: {"of": r})
    assert ablations.run_case("without T3-FLS") == ("without T3-FLS", {"of": "result"})
    assert (seen["stop"], seen["step"]) == (20.0, 1e-3)
    assert seen["controller"].p.use_fuzzy is False
