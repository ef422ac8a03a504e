"""harness/core/fmu.py: FmuInstance, the FMI layer on fmpy: variables by name, the calls of the
stepping loop, and a non-OK status as a CosimError naming the FMU, the call, the time and what
the FMU logged.  The project's FMUs are loaded in this process (as the master loads them)."""
from ctypes import c_double

import numpy as np
import pytest

from conftest import fake_fmu
from harness.core.errors import CosimError
from harness.core.fmu import FmuInstance, read_description, value_refs


def test_a_file_that_is_not_an_fmu_is_named(tmp_path):
    (tmp_path / "Fake.fmu").write_text("not a zip")
    with pytest.raises(CosimError, match=r"FMU plant \(.*Fake.fmu\) is not a valid FMU: "):
        read_description("plant", tmp_path / "Fake.fmu")


def test_a_model_exchange_fmu_is_refused_before_it_loads(tmp_path):
    path = fake_fmu(tmp_path / "Me.fmu", [("y", "output", "Real", [])], co_simulation=False)
    with pytest.raises(CosimError, match=r"FMU me \(.*Me.fmu\): not a co-simulation FMU"):
        FmuInstance("me", path, [], echo=None)


def test_value_refs_are_the_ctypes_arrays_fmi_takes():
    refs, n = value_refs([7, 3, 5])
    assert list(refs) == [7, 3, 5] and n.value == 3


@pytest.fixture
def instances(dist):
    log = []
    made = {}
    for name, model in (("plant", "NWRPlant"), ("controller", "T3Controller"),
                        ("sensor", "Sensor")):
        made[name] = FmuInstance(name, dist / f"{model}.fmu", log, echo=None)
    yield made, log
    for fmu in made.values():
        fmu.free()


def initialise(fmu):
    for call in ("setupExperiment", "enterInitializationMode", "exitInitializationMode"):
        fmu.call(f"fmi2{call[0].upper()}{call[1:]}", getattr(fmu.slave, call))


def test_outputs_and_what_they_depend_on(instances):
    fmus, _ = instances
    plant, controller = fmus["plant"], fmus["controller"]
    assert [v.name for v in plant.outputs] == ["x1", "x2", "x3"] and not plant.feedthrough
    assert controller.feedthrough
    assert controller.direct_inputs("e1") == {"x1", "x2", "x3"}   # its ModelStructure says so
    assert controller.direct_inputs("u1") == set()
    assert controller.output_vrs == [v.valueReference for v in controller.outputs]


@pytest.mark.parametrize("var, value, said", [
    ("gain", 1.0, "setting plant.gain: FMU plant has no variable 'gain'; its parameters and "
                  "inputs are disturbance_scale, "),
    ("x1", 1.0, "setting plant.x1: plant.x1 is an output, expected parameter or input"),
])
def test_a_setting_of_no_parameter_is_refused_by_name(instances, var, value, said):
    with pytest.raises(CosimError, match=said):
        instances[0]["plant"].set_value(var, value)


def test_an_integer_parameter_takes_whole_numbers_only(instances):
    sensor = instances[0]["sensor"]
    with pytest.raises(CosimError, match="setting sensor.seed: 1.5 is not a valid Integer"):
        sensor.set_value("seed", 1.5)
    sensor.set_value("seed", 3.0)


def test_outputs_are_read_into_the_row_once_per_change(instances):
    plant = instances[0]["plant"]
    initialise(plant)
    row = np.full(5, np.nan)
    plant.record_into(row, 1)
    assert not plant.outputs_read()
    plant.read_outputs()
    assert row[1:4].tolist() == [2.5, 0.5, 0.5] and np.isnan(row[[0, 4]]).all()
    assert plant.outputs_read()
    refs, values = value_refs([plant.vars["u1"].valueReference]), (c_double * 1)(3.0)
    plant.set_reals(refs, values)          # no output follows u at once: still read
    assert plant.outputs_read()
    plant.do_step(0.0, 1e-3)
    assert not plant.outputs_read() and (plant.steps, plant.version) == (1, 1)
    plant.read_outputs()
    assert row[1] == pytest.approx(2.5 + 3.0 * 1e-3, abs=1e-12)
    assert plant.step_s > 0 and plant.io_s > 0


def test_a_failed_step_names_the_fmu_the_call_the_time_and_the_reason(instances):
    plant, log = instances[0]["plant"], instances[1]
    initialise(plant)
    plant.do_step(0.0, 1e-3)
    with pytest.raises(CosimError, match=r"^FMU plant: fmi2DoStep returned discard at "
                                         r"t = 0\.001 s: .*h") as exc:
        plant.do_step(1e-3, float("nan"))
    said = [r for r in log if r.instance == "plant" and r.status == "error"]
    assert said and str(exc.value).endswith(said[-1].message)


def test_outputs_read_before_a_row_is_given_land_in_the_instance_s_own(dist):
    """read_outputs() before record_into() reads into the instance's own array: the host
    never writes through a row it was not given."""
    fmu = FmuInstance("plant", dist / "NWRPlant.fmu", [], echo=None)
    for call in ("setupExperiment", "enterInitializationMode", "exitInitializationMode"):
        fmu.call(f"fmi2{call[0].upper()}{call[1:]}", getattr(fmu.slave, call))
    fmu.read_outputs()
    assert list(fmu.recorded) == [2.5, 0.5, 0.5]        # the plant's start state
    fmu.free()
