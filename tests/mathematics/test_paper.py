"""t3nwr.paper: the paper scenario's constants, and that the reference simulation, the
package's defaults and every FMU's start values are taken from them."""
import importlib
import inspect

import numpy as np
import pytest

from t3nwr.control import ControllerParams
from t3nwr.controller import InitialState, T3Law
from t3nwr.fuzzy import T3FLS, T3FLSConfig
from t3nwr.paper import (ETA_START, FUZZY_RANGES, PLANT_X0, REFERENCE_X0, STEP, STOP, TABLE2,
                         TABLE2_PROPOSED, U1_START, U2_START)
from t3nwr.simulate import simulate, simulate_sampled


def test_the_constants_are_the_paper_scenarios():
    assert PLANT_X0 == (2.5, 0.5, 0.5) and REFERENCE_X0 == (2.0, 0.0, 0.0)
    assert (U1_START, U2_START, ETA_START) == (3.0, -2.0, 0.6)        # section 5
    assert (STOP, STEP) == (20.0, 1e-3)
    assert TABLE2["proposed"] == (0.5014, 0.0871, 0.4871, 0.1220)
    assert set(TABLE2) == {"predictive [39]", "T3-FLC [40]", "SMC [7]", "proposed"}
    assert TABLE2_PROPOSED == dict(zip(("x1e", "x2e", "x3e"), TABLE2["proposed"][:3]))
    # Table 2: the proposed controller has the smallest of each error
    for row in TABLE2.values():
        assert all(mine <= theirs for mine, theirs in zip(TABLE2["proposed"][:3], row[:3]))


@pytest.mark.slow
def test_fuzzy_ranges_cover_the_reference():
    """x1d and x2d over the whole run; x3d (-1.42e5 at 20 s) up to 19.9 s, after which the
    T3-FLS clips it to its outermost centre."""
    r = simulate(stop=STOP)
    for (lo, hi), name in zip(FUZZY_RANGES, ("x1d", "x2d")):
        assert lo < r.columns[name].min() and r.columns[name].max() < hi, name
    lo, hi = FUZZY_RANGES[2]
    x3d = r.columns["x3d"]
    assert lo < x3d[r.time <= 19.9].min() and x3d.max() < hi
    assert x3d[-1] == pytest.approx(-1.42e5, rel=0.01)


def test_the_package_defaults_are_the_constants():
    assert InitialState() == InitialState(U1_START, U2_START, ETA_START, REFERENCE_X0)
    assert T3FLSConfig().ranges is FUZZY_RANGES
    assert [c[[0, -1]].tolist() for c in T3FLS().centres] == [list(r) for r in FUZZY_RANGES]
    defaults = {name: p.default for name, p in inspect.signature(simulate).parameters.items()}
    assert (defaults["x0"], defaults["stop"], defaults["step"]) == (PLANT_X0, STOP, STEP)
    defaults = {name: p.default
                for name, p in inspect.signature(simulate_sampled).parameters.items()}
    assert (defaults["x0"], defaults["xd0"]) == (PLANT_X0, REFERENCE_X0)
    assert (defaults["stop"], defaults["step"]) == (STOP, STEP)


def test_the_reference_simulation_starts_from_the_constants():
    r = simulate(stop=10 * STEP)
    first = {name: column[0] for name, column in r.columns.items()}
    assert (first["x1"], first["x2"], first["x3"]) == PLANT_X0
    assert (first["x1d"], first["x2d"], first["x3d"]) == REFERENCE_X0
    assert (first["u1"], first["u2"]) == (U1_START, U2_START)
    assert first["s"] == 0.0               # s = eta - x3 (eq. 33): the observer starts at x3
    paper_eta = simulate(T3Law(ControllerParams(observer_starts_at_measurement=False)),
                         stop=10 * STEP)
    assert paper_eta.columns["s"][0] == ETA_START - PLANT_X0[2]       # section 5's eta(0)
    np.testing.assert_allclose(r.time[1:] - r.time[:-1], STEP, rtol=1e-9)


def slave(module, name):
    """An FMU's slave class, instantiated in this process as pythonfmu instantiates it."""
    cls = getattr(importlib.import_module(f"fmu_src.{module}"), name)
    return cls(instance_name=name, resources=None)


FMUS = [("t3_controller_fmu", "T3Controller"), ("nwr_plant_fmu", "NWRPlant"),
        ("sensor_fmu", "Sensor"), ("actuator_fmu", "Actuator"),
        ("smc_controller_fmu", "SMCController"), ("mpc_controller_fmu", "MPCController"),
        ("t3flc_controller_fmu", "T3FLCController")]
CONTROLLERS = ["T3Controller", "SMCController", "MPCController", "T3FLCController"]


@pytest.mark.parametrize("module,name", FMUS, ids=[name for _, name in FMUS])
def test_every_fmus_default_experiment_is_the_scenarios(module, name):
    experiment = type(slave(module, name)).default_experiment     # what pythonfmu writes
    assert (experiment.start_time, experiment.stop_time, experiment.step_size) == (0.0, STOP,
                                                                                    STEP)


@pytest.mark.parametrize("module,name", [f for f in FMUS if f[1] in CONTROLLERS],
                         ids=CONTROLLERS)
def test_every_controller_fmu_starts_from_the_constants(module, name):
    fmu = slave(module, name)
    assert (fmu.x1, fmu.x2, fmu.x3) == PLANT_X0                       # the measured inputs
    assert (fmu.x1d_start, fmu.x2d_start, fmu.x3d_start) == REFERENCE_X0


def test_the_proposed_controller_fmu_starts_from_section_5():
    fmu = slave("t3_controller_fmu", "T3Controller")
    assert (fmu.u1_start, fmu.u2_start, fmu.eta_start) == (U1_START, U2_START, ETA_START)
    described = {v.name: v.description for v in fmu.vars.values()}
    assert described["u1_start"] == "u1(0) (section 5: 3)"
    assert described["u2_start"] == "u2(0) (section 5: -2)"
    assert described["eta_start"] == ("observer state eta(0) (section 5: 0.6), with "
                                      "observer_starts_at_measurement false")
    assert fmu.observer_starts_at_measurement is True


def test_the_plant_and_actuator_fmus_start_from_the_constants():
    plant = slave("nwr_plant_fmu", "NWRPlant")
    assert (plant.x1_start, plant.x2_start, plant.x3_start) == PLANT_X0
    assert tuple(plant.state) == PLANT_X0 and (plant.u1, plant.u2) == (U1_START, U2_START)
    assert [plant.output(i) for i in range(3)] == list(PLANT_X0)      # before initialisation
    actuator = slave("actuator_fmu", "Actuator")
    assert (actuator.u1_command, actuator.u2_command) == (U1_START, U2_START)
    assert actuator.y.tolist() == [U1_START, U2_START]
