"""harness/engines/reference.py: the reference engine (the paper's loop in one process, no
FMUs) behind the engine interface, with the FMUs' variable names."""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.engines.reference import ALGORITHM, ReferenceEngine, build, column_names
from t3nwr.control import ControllerParams
from t3nwr.paper import PLANT_X0
from t3nwr.simulate import COLUMNS


def test_columns_are_named_as_the_fmus_outputs():
    names = column_names()
    assert len(names) == len(COLUMNS)
    assert "plant.x1" in names and "controller.x1d" in names and "controller.e3" in names
    assert all(n.startswith("plant.x") == (n.split(".")[1] in ("x1", "x2", "x3"))
               for n in names)


def test_build_maps_the_fmus_variables_onto_the_loop():
    controller, plant, x0, init = build({
        ("plant", "x2_start"): 0.75, ("plant", "f_linear"): -1.3,
        ("plant", "sine_amplitude"): 6.0, ("controller", "k"): 12.0,
        ("controller", "use_fuzzy"): 0.0, ("controller", "x3d_start"): 0.25,
        ("controller", "u1_start"): 2.0})
    assert x0 == (PLANT_X0[0], 0.75, PLANT_X0[2])
    assert controller.p.k == 12.0 and controller.p.use_fuzzy is False
    assert init.xd[2] == 0.25 and init.u1 == 2.0
    default = build({})[1]
    x, u = (8.0, 6.0, -300.0), (1.0, 1.0)
    assert plant.derivatives(7.0, x, *u)[2] != default.derivatives(7.0, x, *u)[2]
    assert build({})[2] == tuple(PLANT_X0) and build({})[0].p == ControllerParams()


@pytest.mark.parametrize("settings, said", [
    ({("plant", "x9_start"): 1.0}, "unknown variable plant.x9_start; plant has: x1_start, "),
    ({("controller", "gain"): 1.0}, "unknown variable controller.gain; controller has: "),
    ({("sensor", "delay"): 1.0}, "unknown FMU 'sensor' in sensor.delay; the reference engine "
                                 "has 'plant' and 'controller'"),
])
def test_build_refuses_a_variable_it_does_not_have(settings, said):
    with pytest.raises(ValueError, match=said):
        build(settings)


@pytest.fixture
def system(tmp_path):
    return load_config(PAPER_CONFIG, tmp_path)          # its FMUs are not run, nor needed


def test_a_run_passes_every_row(system):
    engine = ReferenceEngine(system, 0.01, 1e-3)
    assert (engine.name, engine.algorithm, engine.n) == ("reference", ALGORITHM, 10)
    engine.initialise({("plant", "x1_start"): 3.0})
    rows, progress = [], []
    assert engine.run(lambda t, v: rows.append((t, list(v))),
                      lambda k, n: progress.append((k, n))) == engine.wall_s > 0
    assert [t for t, _ in rows] == pytest.approx(np.arange(11) * 1e-3, abs=1e-15)
    assert rows[0][1][engine.columns.index("plant.x1")] == 3.0
    assert progress[-1] == (10, 10) and not engine.interrupted
    engine.free()


def test_a_run_stops_between_rows_when_told(system):
    engine = ReferenceEngine(system, 1.0, 1e-3)
    engine.initialise({})
    rows = []
    assert engine.run(lambda t, v: rows.append(t), None, lambda: len(rows) >= 3) is None
    assert engine.interrupted and len(rows) == 3


def test_system_parameters_apply_and_a_bad_setting_is_a_cosim_error(system):
    system.parameters[("plant", "x1_start")] = 4.0
    engine = ReferenceEngine(system, 0.01, 1e-3)
    engine.initialise({})
    assert engine.built[2][0] == 4.0
    engine.initialise({("plant", "x1_start"): 2.0})
    assert engine.built[2][0] == 2.0
    with pytest.raises(CosimError, match="unknown variable plant.gain"):
        engine.initialise({("plant", "gain"): 1.0})


@pytest.mark.slow
def test_a_run_that_diverges_is_a_cosim_error_after_its_rows(system):
    """The printed surface of eq. 41 diverges (docs/paper-deviations.md, defect 1)."""
    engine = ReferenceEngine(system, 10.0, 1e-3)
    engine.initialise({("controller", "printed_surface"): 1.0})
    rows = []
    with pytest.raises(CosimError, match=r"diverged at t = \d") as exc:
        engine.run(lambda t, v: rows.append(t))
    assert 1.0 < rows[-1] < 10.0 and f"{rows[-1]:.4f}" in str(exc.value)
