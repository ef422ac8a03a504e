"""The built FMUs as an FMI importer sees them, driven through fmpy in child processes
(tests/fmus/fmu_child.py), never by importing the slave classes."""
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import build_fmu
from conftest import run_child, slow_except

CONTROLLER_IO = {"input": {"x1", "x2", "x3"},
                 "output": {"u1", "u2", "x1d", "x2d", "x3d", "e1", "e2", "e3", "s", "psi1",
                            "psi2", "psi3", "f_hat", "phi_hat"},
                 "parameter": {"k", "mu", "epsilon", "a0", "b0", "a1", "b1", "a2", "b2", "a3",
                               "b3", "rho1", "rho2", "delta", "zeta", "learning_rate",
                               "u1_start", "u2_start", "eta_start", "x1d_start", "x2d_start",
                               "x3d_start"}}
PLANT_IO = {"input": {"u1", "u2"}, "output": {"x1", "x2", "x3"},
            "parameter": {"x1_start", "x2_start", "x3_start", "disturbance_scale"}}


@pytest.mark.parametrize("model", slow_except(list(build_fmu.FMUS.values()), "T3Controller",
                                               "NWRPlant"))
def test_fmpy_validate_finds_no_problem(dist, model):
    path = dist / f"{model}.fmu"
    assert validate_fmu(str(path)) == []
    r = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "problem" not in r.stdout.lower().replace("no problems", ""), r.stdout


@pytest.mark.parametrize("model, io", [("T3Controller", CONTROLLER_IO), ("NWRPlant", PLANT_IO)])
def test_model_description_follows_the_interface(dist, model, io):
    md = read_model_description(str(dist / f"{model}.fmu"))
    by_name = {v.name: v for v in md.modelVariables}
    for causality, names in io.items():
        for name in names:
            assert by_name[name].causality == causality, name
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in units, (v.name, v.unit)
        if v.causality == "parameter":
            assert v.variability in ("fixed", "tunable"), v.name
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.initialUnknowns] == outputs
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 20.0, 1e-3)
    assert md.coSimulation.canGetAndSetFMUstate
    assert md.coSimulation.canSerializeFMUstate
    assert model.endswith("Controller") == (model == "T3Controller")


def test_each_fmu_bundles_the_package_under_its_own_script_name(dist):
    scripts = set()
    for model in ("T3Controller", "NWRPlant"):
        with zipfile.ZipFile(dist / f"{model}.fmu") as zf:
            names = zf.namelist()
            assert "resources/t3nwr/controller.py" in names
            scripts.add(zf.read("resources/slavemodule.txt").decode())
    assert len(scripts) == 2


def test_rolled_back_step_is_bit_identical(dist):
    r = run_child("rollback", dist)
    assert r["changed"], "the test steps must move the controller"
    assert r["controller_same"] and r["restored_twice_same"] and r["plant_same"]


@pytest.mark.parametrize("model", slow_except(sorted(build_fmu.FMUS.values()), "T3Controller",
                                               "NWRPlant"))
def test_a_serialised_state_carries_an_instance_over_to_another(dist, model):
    """fmi2SerializeFMUstate in one instance, fmi2DeSerializeFMUstate in a fresh one: the two
    go on the same, to the bit (the MPC to its solver's tolerance: its warm start is not
    part of the state, docs/fmi-notes.md)."""
    r = run_child("serialised_state", dist, model)
    assert r["errors"] == [] and r["bytes"] > 0
    if model == "MPCController":
        np.testing.assert_allclose(r["second"], r["first"], rtol=0, atol=1e-5)
    else:
        assert r["second"] == r["first"]


def test_reset_instance_behaves_like_a_fresh_one(dist):
    r = run_child("reset", dist)
    assert r["moved"] and r["same_after_reset"]


def test_two_instances_and_two_fmus_in_one_process(dist):
    r = run_child("two_instances", dist)
    assert r["a_equals_lone"], "instance a was disturbed by instance b"
    assert r["b_differs"], "different parameters must give different outputs"
    assert r["plant_x1"] == pytest.approx(3.0 + 3.0 * 1e-3, abs=1e-12)


def test_outputs_are_valid_after_exit_initialization(dist):
    r = run_child("initial_outputs", dist)
    c = r["controller"]
    assert all(math.isfinite(v) for v in c.values())
    assert c["u1"] == 2.0 and c["u2"] == -2.0 and c["x1d"] == 2.0
    assert c["e1"] == pytest.approx(0.5) and c["e3"] == pytest.approx(0.5)
    assert r["plant"] == [2.5, 0.75, 0.5]


@pytest.fixture(scope="module")
def bad_inputs(dist):
    return run_child("bad_inputs", dist)


def test_every_bad_input_is_discarded_with_an_error_log(bad_inputs):
    assert len(bad_inputs) == 12
    for label, r in bad_inputs.items():
        assert r["status"] == 2, (label, "expected fmi2Discard")
        errors = [log["message"] for log in r["logs"] if log["status"] == 3]
        assert errors, (label, "no error-level log message")
        named = label.split()[2]          # the parameter, input or 'h'
        assert any(named in m and "t = 0 s" in m for m in errors), (label, errors)


def test_bad_input_instances_recover(bad_inputs):
    for label, r in bad_inputs.items():
        if "again" in r:           # a bad parameter keeps discarding until reset
            assert r["again"] == 2, label
        if "after_fix" in r:
            assert r["after_fix"] == 0, label


@pytest.mark.parametrize("ordering", ["jacobi", "controller-first", "plant-first"])
@pytest.mark.slow
def test_another_master_in_each_ordering_tracks(dist, ordering):
    r = run_child("loop", dist, ordering, 12.0)
    assert "failed_at" not in r, r
    assert max(r["late_max"]) < 0.1, r


@pytest.mark.parametrize("model", ["T3Controller", "NWRPlant"])
def test_a_wrong_resource_location_is_refused_not_a_crash(model, dist):
    """pythonfmu 0.7 alone crashes the host (a segmentation fault) on a resource location
    without the FMU's slavemodule.txt; the loader refuses it with a message naming it."""
    out = run_child("bad_resources", dist, model)
    good = out.pop("good")
    for location, result in out.items():
        if location == good:
            assert not result["null"] and result["errors"] == []
        else:
            assert result["null"], location
            assert len(result["errors"]) == 1 and repr(location) in result["errors"][0]


def test_a_state_saved_after_a_refused_initialisation_restores(dist, tmp_path):
    """Outputs read before initialisation build the law; a bad parameter then makes
    exitInitializationMode refuse it.  Saving and restoring that state must work and leave the
    instance as it was: refusing steps, its outputs NaN (found by review: the restore built
    the step's buffers for a law there was not)."""
    import json

    ops = [["getsome", ["v1"]], ["set", "k", -1.0], ["init"], ["save"], ["restore"],
           ["get", ["v1", "u1"]], ["step", 0.0, 1e-3]]
    path = tmp_path / "ops.json"
    path.write_text(json.dumps({"sequences": [ops], "outputs": ["v1", "u1"]}))
    first_get, after, statuses = run_child("values", dist, "T3Controller", path)
    assert statuses == [0, 0, 0, 0, 0, 0, 2]       # everything OK until the step: discard
    assert first_get != "[nan]" and after.startswith("[nan, ")
