"""harness/core/algorithm.py: the Jacobi and Gauss-Seidel masters: how each couples the FMUs,
what they refuse (an unknown master, an algebraic loop, a setting of no FMU), and the order
facts the engine's sample lead is made of.  (The loop in C: tests/core/test_stepping.py; the
engine and its runs of the paper's loop: tests/engines/test_master_engine.py.)"""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.algorithm import MASTERS, Master
from harness.core.stepping import CHUNK
from harness.core.system import System
from harness.engines.execution import run


@pytest.fixture(scope="module")
def system(dist):
    return load_config(PAPER_CONFIG, dist)


def test_masters_differ_in_the_control_the_plant_holds(system):
    """Jacobi steps the plant with u(t), Gauss-Seidel (controller first) with u(t + h):
    x1' = u1 makes that exact in x1 after one step."""
    h = 1e-3
    jac = run(system, "master", 2 * h, h, master="jacobi", echo=None).check().columns
    gs = run(system, "master", 2 * h, h, master="gauss-seidel", echo=None).check().columns
    assert jac["plant.x1"][1] == pytest.approx(2.5 + h * jac["controller.u1"][0], abs=1e-14)
    assert gs["plant.x1"][1] == pytest.approx(2.5 + h * gs["controller.u1"][1], abs=1e-14)
    assert gs["controller.u1"][1] != gs["controller.u1"][0]


def test_unknown_master_is_refused_before_any_fmu_loads(tmp_path):
    system = System({"plant": tmp_path / "missing.fmu"}, [], ["plant"])
    with pytest.raises(CosimError, match="unknown master 'newton'; choose from gauss-seidel, "
                                         "jacobi"):
        Master(system, "newton")
    assert MASTERS == ("gauss-seidel", "jacobi")


def test_an_algebraic_loop_is_refused(dist):
    """The Sensor's y follows its x at once, the Actuator's u its command: wired in a ring
    neither can be set before the other within a step."""
    system = System({"sensor": dist / "Sensor.fmu", "actuator": dist / "Actuator.fmu"},
                    [(("sensor", "y1"), ("actuator", "u1_command")),
                     (("actuator", "u1"), ("sensor", "x1"))], ["sensor", "actuator"])
    with pytest.raises(CosimError, match="algebraic loop through .*sensor.y1.*actuator.u1"):
        Master(system, echo=None)


def test_a_chain_through_feedthrough_fmus_is_no_loop(dist):
    """plant -> sensor -> controller -> actuator -> plant: a ring, but through the plant and
    the controller, whose wired outputs do not follow their inputs at once."""
    system = load_config(PAPER_CONFIG.with_name("sensor_actuator.toml"), dist)
    master = Master(system, echo=None)
    try:
        order = [(dst, wire.src.name) for dst, wire in master.propagation]
        # the sensor's y reach the controller after the plant's x reach the sensor
        assert order.index(("sensor", "plant")) < order.index(("controller", "sensor"))
        assert order.index(("actuator", "controller")) < order.index(("plant", "actuator"))
    finally:
        master.free()


def test_a_setting_of_no_fmu_is_refused(system):
    master = Master(system, echo=None)
    try:
        with pytest.raises(CosimError, match="setting robot.x1_start: no FMU 'robot'; the "
                                             "system has plant, controller"):
            master.initialise(1.0, {("robot", "x1_start"): 3.0})
    finally:
        master.free()


@pytest.mark.parametrize("order, algorithm, ahead", [
    (["controller", "plant"], "gauss-seidel", {"plant": True, "controller": False}),
    (["plant", "controller"], "gauss-seidel", {"plant": False, "controller": True}),
    (["plant", "controller"], "jacobi", {"plant": False, "controller": False}),
])
def test_inputs_from_ahead_follows_the_order(system, order, algorithm, ahead):
    system = System(dict(system.fmus), list(system.connections), order)
    master = Master(system, algorithm, echo=None)
    try:
        assert {name: master.inputs_from_ahead(name) for name in master.fmus} == ahead
        assert [fmu.name for fmu in master.stepping] == (
            order if algorithm == "gauss-seidel" else list(system.fmus))
        assert master.columns == [f"{n}.{v.name}" for n, f in master.fmus.items()
                                  for v in f.outputs]
        assert master.row.shape == (len(master.columns),)
    finally:
        master.free()


@pytest.mark.parametrize("native", [False, True])
def test_a_run_passes_every_row_and_stops_when_told(system, native):
    """should_stop() is asked between steps: after every row in Python, after each CHUNK of
    iterations once the loop runs in C (iterations 0, 1 and 2 in Python first)."""
    master = Master(system, echo=None, native=native)
    rows = []
    try:
        master.initialise(1.0, {})
        master.run(1.0, 1e-3, lambda t, row: rows.append((t, row.copy())), None,
                   lambda: len(rows) >= 5)
    finally:
        master.free()
    expected = 3 + CHUNK if native else 5
    assert master.interrupted and [t for t, _ in rows] == [k * 1e-3 for k in range(expected)]
    assert master.native_iterations == (CHUNK if native else 0)
    assert not np.array_equal(rows[0][1], rows[4][1])      # copies of a row that changed
