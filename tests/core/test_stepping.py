"""harness/core/stepping.py: the master's loop in C (harness/core/native/stepping.c).  It must
give what the Python loop gives, to the bit, stop where it does with the same error, and keep
the FMUs' counts and times."""
import ctypes
from ctypes import CFUNCTYPE, POINTER, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import slow_except
from harness.core import stepping
from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.algorithm import MASTERS, Master

SENSOR_ACTUATOR = Path(PAPER_CONFIG).with_name("sensor_actuator.toml")


def test_the_loop_builds_here(dist):
    """CI has a C compiler (.ci/run installs gcc): without one the master would run its
    Python loop, and the tests below would compare it with itself."""
    assert stepping.library() is not None, "harness/core/native/stepping.c did not build (no cc?)"


def run(system, algorithm, stop, native, settings=None):
    master = Master(system, algorithm, echo=None, native=native)
    rows, error = [], None
    try:
        master.initialise(stop, {**system.parameters, **(settings or {})})
        master.run(stop, 1e-3, lambda t, row: rows.append([t, *row]))
    except CosimError as exc:
        error = str(exc)
    finally:
        counts = {name: (fmu.steps, fmu.time) for name, fmu in master.fmus.items()}
        in_c = master.native_iterations
        master.free()
    return np.array(rows), error, counts, in_c


@pytest.mark.parametrize("config", [PAPER_CONFIG, SENSOR_ACTUATOR], ids=["paper", "sensor"])
@pytest.mark.parametrize("algorithm", MASTERS)
@pytest.mark.parametrize("stop", slow_except([1.0, 0.01], 0.01))  # 0.01: 10 h is not 9 h + h
def test_the_loop_in_c_gives_the_python_loops_rows(dist, config, algorithm, stop):
    system = load_config(config, dist)
    settings = {("sensor", "noise_std"): 0.01} if config == SENSOR_ACTUATOR else {}
    rows, error, counts, in_c = run(system, algorithm, stop, True, settings)
    python_rows, python_error, python_counts, none_in_c = run(system, algorithm, stop, False,
                                                              settings)
    assert error is None and python_error is None
    # all but iterations 0, 1, 2 and the last
    assert in_c == round(stop / 1e-3) - 3 and none_in_c == 0
    assert np.array_equal(rows, python_rows)
    assert counts == python_counts          # steps, and times to the bit


@pytest.mark.parametrize("wiring", ["x2 listed first", "x2 not wired"])
@pytest.mark.parametrize("algorithm", MASTERS)
def test_connections_in_any_order_and_those_that_copy_in_python(dist, algorithm, wiring):
    """Connections listed in another order are set in the order of the source's outputs, so
    x1, x2, x3 still come straight from the row and the loop runs in C.  x1 and x3 alone are
    not side by side: Wire.transfer copies them in Python, which the C loop would not repeat
    (found by review: it set iteration 2's values ever after), so the master keeps its Python
    loop.  Either way the rows are the Python loop's."""
    system = load_config(PAPER_CONFIG, dist)
    if wiring == "x2 listed first":
        connections = sorted(system.connections, key=lambda c: c[0][1] != "x2")
    else:
        connections = [c for c in system.connections if c[0][1] != "x2"]
    system = replace(system, connections=connections)
    rows, error, counts, in_c = run(system, algorithm, 0.3, True)
    python_rows, _, python_counts, _ = run(system, algorithm, 0.3, False)
    assert error is None and in_c == (300 - 3 if wiring == "x2 listed first" else 0)
    assert np.array_equal(rows, python_rows) and counts == python_counts


@pytest.mark.slow
def test_a_failure_in_the_loop_in_c_stops_where_the_python_loop_stops(dist):
    """The printed surface of eq. 41 diverges at about 7.5 s: the controller discards a step."""
    system = load_config(PAPER_CONFIG, dist)
    settings = {("controller", "printed_surface"): 1.0}
    rows, error, counts, in_c = run(system, "gauss-seidel", 10.0, True, settings)
    python_rows, python_error, python_counts, _ = run(system, "gauss-seidel", 10.0, False,
                                                      settings)
    assert in_c > 5000
    assert error == python_error and error.startswith("FMU controller: fmi2DoStep returned")
    assert np.array_equal(rows, python_rows) and counts == python_counts


class FakeFmu:
    """What NativeLoop keeps up to date on an FmuInstance."""
    def __init__(self):
        self.steps, self.step_s, self.io_s = 0, 0.0, 0.0


GET_REAL = CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
SET_REAL = CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
DO_STEP = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)


@pytest.mark.parametrize("fail", ["get", "set after the step", "step", None])
def test_the_loop_times_counts_and_stops_at_the_call_that_fails(dist, fail):
    """Fake FMI functions: get writes the step count into the row, step counts, set copies.
    The row of an iteration is copied after its reads; a failed read loses it, a failed step
    keeps it (as the Python loop passes a row on before stepping)."""
    state = {"steps": 0, "times": [], "set": []}
    row = np.zeros(2)
    vr = (c_uint * 1)(0)
    buffer = (c_double * 1)()

    def get(component, vrs, n, values):
        values[0] = state["steps"]
        return 3 if fail == "get" and state["steps"] == 5 else 0

    def set_(component, vrs, n, values):
        state["set"].append(values[0])
        return 2 if fail == "set after the step" and state["steps"] == 7 else 0

    def step(component, t, h, flag):
        state["times"].append(t)
        state["steps"] += 1
        return 4 if fail == "step" and state["steps"] == 6 else 0

    functions = [GET_REAL(get), DO_STEP(step), SET_REAL(set_)]
    address = [ctypes.cast(f, c_void_p).value for f in functions]
    a, b = FakeFmu(), FakeFmu()
    row_slot = ctypes.addressof((c_double * 1).from_address(row.ctypes.data))
    calls = [(a, stepping.GET, address[0], 1, (row_slot, 1, row_slot)),
             (b, stepping.STEP, address[1], 2, ()),
             (a, stepping.SET, address[2], 1, (ctypes.addressof(vr), 1, row_slot))]
    loop = stepping.NativeLoop(stepping.library(), calls, 1, row)
    rows, failure = loop.run(3, 13, 0.5)
    # the failing iteration's k: 8 (get at count 5), 9 (set at count 7: after its step, so at
    # t = (k + 1) h, as the master's propagation), 8 (the 6th step)
    expected = {"get": (5, (a, "fmi2GetReal", 3, {a: 4.0, b: 4.0})),
                "set after the step": (7, (a, "fmi2SetReal", 2, {a: 5.0, b: 5.0})),
                "step": (6, (b, "fmi2DoStep", 4, {a: 4.0, b: 4.0})), None: (10, None)}[fail]
    assert len(rows) == expected[0] and failure == expected[1]
    assert rows[:, 0].tolist() == list(range(len(rows)))    # each row as its reads left it
    assert state["times"][:3] == [1.5, 2.0, 2.5]             # t = k h from the first k
    full = len(rows) - (fail in ("step", "set after the step"))
    assert b.steps == full + (fail == "step" or fail == "set after the step")
    assert a.io_s > 0 and b.step_s > 0 and b.io_s == 0 and a.step_s == 0


def test_the_loop_is_off_with_t3nwr_native_loop_0(dist, monkeypatch):
    """T3NWR_NATIVE_LOOP=0: no library (the master then runs its Python loop)."""
    monkeypatch.setenv("T3NWR_NATIVE_LOOP", "0")
    assert stepping.library.__wrapped__() is None
    monkeypatch.setenv("T3NWR_NATIVE_LOOP", "1")
    assert stepping.library.__wrapped__() is not None
