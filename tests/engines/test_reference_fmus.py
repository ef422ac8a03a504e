"""FMUs that others wrote: the Modelica Association's Reference FMUs (FMI 2.0, copies in
tests/fmus/reference/ with their licence) through every engine that runs FMUs: our master
(Gauss-Seidel and Jacobi), libcosim and ecos.

VanDerPol feeds Feedthrough, whose Integer, Boolean, String and Enumeration inputs are set
and whose outputs of every type drive a second Feedthrough; the engines' rows are compared
with each other, with fmpy.simulate_fmu on the same FMU, and with what the models compute
(Feedthrough passes its inputs on, Dahlquist's fixed-step Euler has a closed form).  A refused
system raises CosimError naming both ends, and the strict Reference FMUs log no "Illegal call
sequence" (each would log one for an fmi2Terminate on an instance that was never initialised
or that failed).  An engine that cannot run a system says so and this process goes on.

Every engine runs in this process through make_engine (libcosim in its own child process,
ecos as its own program).
"""
import io
import math
import re
from ctypes import c_int

import fmpy
import numpy as np
import pytest

from conftest import ROOT, read_results, run_cosim
from harness.core import ssp
from harness.core.errors import CosimError
from harness.core.fmu import FmuInstance, FmuState, value_refs
from harness.core.system import System
from harness.engines import libcosim as libcosim_engine
from harness.engines import make_engine
from harness.engines.master import MasterEngine

REFERENCE = ROOT / "tests" / "fmus" / "reference"
ENGINES = [("master", "gauss-seidel"), ("master", "jacobi"), ("libcosim", None), ("ecos", None)]
ECOS_RESOLUTION = 1e-6          # ecos's CSV has six decimals
STOP, STEP = 2.0, 0.01
ILLEGAL = "Illegal call sequence"


def fmu(name):
    return REFERENCE / f"{name}.fmu"


def feedthrough_system():
    """vdp -> ft (Real), ft -> ft2 (one output of each type), ft's other inputs set."""
    wired = [("Float64_continuous_output", "Float64_continuous_input"),
             ("Int32_output", "Int32_input"), ("Boolean_output", "Boolean_input"),
             ("String_output", "String_input"), ("Enumeration_output", "Enumeration_input")]
    return System(
        {"vdp": fmu("VanDerPol"), "ft": fmu("Feedthrough"), "ft2": fmu("Feedthrough")},
        [(("vdp", "x0"), ("ft", "Float64_continuous_input"))]
        + [(("ft", out), ("ft2", into)) for out, into in wired],
        ["vdp", "ft", "ft2"],
        {("ft", "Int32_input"): 3.0, ("ft", "Boolean_input"): 1.0,
         ("ft", "String_input"): "hello", ("ft", "Enumeration_input"): "Option 2"})


def run(engine_name, system, stop, step, master=None, settings=None, echo=None):
    """(engine, time, {column: values}) of a whole run through the engine interface."""
    if engine_name == "master":
        engine = MasterEngine(system, stop, step, master, echo=echo)
    else:
        engine = make_engine(engine_name, system, stop, step)
    rows = []
    try:
        engine.initialise(settings or {})
        engine.run(lambda t, values: rows.append([t, *values]))
        strings = ({name: fmu_.slave.getString([fmu_.vars["String_output"].valueReference])[0]
                    for name, fmu_ in engine.fmus.items() if "String_output" in fmu_.vars}
                   if engine_name == "master" else {})
    finally:
        engine.free()
    data = np.array(rows)
    engine.strings = strings
    return engine, data[:, 0], {c: data[:, i + 1] for i, c in enumerate(engine.columns)}


@pytest.fixture(scope="module")
def feedthrough_runs():
    """The Feedthrough system through every engine, 2 s at 10 ms."""
    return {(name, master): run(name, feedthrough_system(), STOP, STEP, master)
            for name, master in ENGINES}


@pytest.fixture(scope="module")
def fmpy_vanderpol():
    """fmpy's own simulation of VanDerPol.fmu at the same communication step."""
    return fmpy.simulate_fmu(str(fmu("VanDerPol")), stop_time=STOP, output_interval=STEP,
                             fmi_type="CoSimulation")


def tolerance(name):
    return ECOS_RESOLUTION if name == "ecos" else 1e-12


# ---- VanDerPol -> Feedthrough -> Feedthrough through every engine -------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name, master", ENGINES)
def test_every_engine_records_the_same_columns_and_leaves_out_strings(feedthrough_runs, name,
                                                                       master):
    engine, t, cols = feedthrough_runs[(name, master)]
    numeric = ["Float64_continuous_output", "Float64_discrete_output", "Int32_output",
               "Boolean_output", "Enumeration_output"]
    assert list(cols) == ["vdp.x0", "vdp.x1"] + [f"{f}.{v}" for f in ("ft", "ft2")
                                                  for v in numeric]
    assert engine.not_recorded == ["ft.String_output", "ft2.String_output"]
    assert engine.info["not_recorded"] == engine.not_recorded
    assert len(t) == round(STOP / STEP) + 1 and t[-1] == pytest.approx(STOP)


@pytest.mark.slow
@pytest.mark.parametrize("name, master", ENGINES)
def test_vanderpol_is_fmpy_s_simulation_under_every_engine(feedthrough_runs, fmpy_vanderpol,
                                                            name, master):
    """VanDerPol has no input: each engine steps it as fmpy.simulate_fmu does."""
    _, t, cols = feedthrough_runs[(name, master)]
    assert np.allclose(t, fmpy_vanderpol["time"], rtol=0, atol=1e-12)
    for var in ("x0", "x1"):
        assert np.abs(cols[f"vdp.{var}"] - fmpy_vanderpol[var]).max() <= tolerance(name)


@pytest.mark.slow
@pytest.mark.parametrize("name, master", ENGINES)
def test_the_values_set_reach_feedthrough_s_outputs(feedthrough_runs, name, master):
    """Int32_input = 3, Boolean_input = 1, Enumeration_input = 'Option 2' (2) come out of
    ft as the numbers they are, and out of ft2, which ft's outputs drive.  libcosim has no
    Boolean sample at t = 0 (harness/engines/libcosim.py): NaN there."""
    _, _, cols = feedthrough_runs[(name, master)]
    expected = {"Int32_output": 3.0, "Boolean_output": 1.0, "Enumeration_output": 2.0}
    for var, value in expected.items():
        for fmu_ in ("ft", "ft2"):
            column = cols[f"{fmu_}.{var}"]
            if name == "libcosim" and var == "Boolean_output":
                assert math.isnan(column[0])
                column = column[1:]
            # libcosim and ecos transfer once per step, after it: ft2 gets ft's values one
            # step late, its defaults (0, false, 1) before
            late = 1 if fmu_ == "ft2" and name in ("libcosim", "ecos") else 0
            assert np.all(column[late:] == value), (fmu_, var, column[:3])


@pytest.mark.slow
@pytest.mark.parametrize("name, master", ENGINES)
def test_feedthrough_passes_vanderpol_on(feedthrough_runs, name, master):
    """Feedthrough's Float64 output is its input.  Our masters set inputs in feedthrough order
    within the step, so it is x0 of the same instant, and ft2's the same again.  ecos
    transfers once, after the steps, and logs after the transfer: ft's output is x0 of the
    same instant, ft2's one step late.  libcosim samples it when ft's step ends, before the
    transfer: ft's is x0 of the step before, ft2's of two steps before."""
    _, _, cols = feedthrough_runs[(name, master)]
    x0, ft, ft2 = (cols["vdp.x0"], cols["ft.Float64_continuous_output"],
                   cols["ft2.Float64_continuous_output"])
    late = {"master": 0, "ecos": 0, "libcosim": 1}[name]
    n = len(x0)
    assert np.abs(ft[late:] - x0[:n - late]).max() <= tolerance(name)
    assert np.abs(ft2[late + (name != "master"):] - x0[:n - late - (name != "master")]).max() \
        <= tolerance(name)
    if name == "master":
        assert np.array_equal(ft, x0) and np.array_equal(ft2, x0)


@pytest.mark.slow
def test_the_engines_agree_with_each_other(feedthrough_runs):
    """Jacobi and Gauss-Seidel agree on this chain (no loop) to the bit; ecos agrees with them
    on vdp and ft to its CSV resolution, and libcosim with ecos on vdp, and on ft one step
    later (the test above says why)."""
    _, _, gs = feedthrough_runs[("master", "gauss-seidel")]
    _, _, jac = feedthrough_runs[("master", "jacobi")]
    _, _, lc = feedthrough_runs[("libcosim", None)]
    _, _, ec = feedthrough_runs[("ecos", None)]
    for column in gs:
        assert np.array_equal(gs[column], jac[column]), column
        if not column.startswith("ft2."):
            assert np.abs(gs[column] - ec[column]).max() <= ECOS_RESOLUTION, column
        shift = 0 if column.startswith("vdp.") else 1
        later, ecos_ = lc[column][shift:], ec[column][:len(ec[column]) - shift]
        known = ~np.isnan(later)        # libcosim's Boolean at t = 0
        assert known.sum() >= len(known) - 1
        assert np.abs(later[known] - ecos_[known]).max() <= ECOS_RESOLUTION, column


@pytest.mark.slow
@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_a_string_is_set_and_passed_on_by_our_master(feedthrough_runs, master):
    engine, _, _ = feedthrough_runs[("master", master)]
    assert engine.strings == {"ft": b"hello", "ft2": b"hello"}


# ---- Dahlquist and Stair: closed forms and fmpy ------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name, master", ENGINES)
def test_dahlquist_is_its_exact_solution_under_every_engine(name, master):
    """x' = -k x with k = 2 set as a parameter: the FMU steps forward Euler with its own
    step of 0.1 s, so at t_n = n h (h = 0.1) x = (1 - k h)^n exactly; that is the ODE's
    solution exp(-k t) but for Euler's first-order error, at most about k h / (2 e) = 0.037
    (0.040 with the higher orders, at t = 0.5 s)."""
    h, k = 0.1, 2.0
    system = System({"d": fmu("Dahlquist")}, [], ["d"], {("d", "k"): k})
    _, t, cols = run(name, system, 3.0, h, master)
    n = np.rint(t / h)
    euler = (1 - k * h) ** n
    assert np.abs(cols["d.x"] - euler).max() <= max(tolerance(name), 1e-14)
    assert np.abs(cols["d.x"] - np.exp(-k * t)).max() < 0.041


@pytest.mark.slow
@pytest.mark.parametrize("name, master", ENGINES)
def test_stair_s_integer_output_is_fmpy_s(name, master):
    """Stair counts up by one each second (an Integer output): as fmpy.simulate_fmu has it."""
    system = System({"s": fmu("Stair")}, [], ["s"])
    _, t, cols = run(name, system, 5.0, 0.2, master)
    theirs = fmpy.simulate_fmu(str(fmu("Stair")), stop_time=5.0, output_interval=0.2,
                               fmi_type="CoSimulation")
    assert np.array_equal(cols["s.counter"], theirs["counter"].astype(float))
    assert cols["s.counter"][-1] > cols["s.counter"][0]


def test_the_loop_in_c_runs_real_systems_only():
    """VanDerPol alone is all Real: the master repeats its iterations in C, and gets what
    its Python loop gets; the Feedthrough system has other types and stays in Python."""
    alone = System({"vdp": fmu("VanDerPol")}, [], ["vdp"])
    runs = {}
    for native in (True, False):
        engine = MasterEngine(alone, 1.0, STEP, native=native, echo=None)
        rows = []
        try:
            engine.initialise({})
            engine.run(lambda t, values: rows.append(np.array(values)))
            runs[native] = (engine.master.native_iterations, np.array(rows))
        finally:
            engine.free()
    assert runs[True][0] > 0 and runs[False][0] == 0
    assert np.array_equal(runs[True][1], runs[False][1])
    engine = MasterEngine(feedthrough_system(), 0.1, STEP, echo=None)
    try:
        assert not engine.master.native
    finally:
        engine.free()


# ---- refusals: before starting, naming both ends, no illegal call ------------------------

TO_PARAMETER = (("vdp", "x0"), ("ft", "Float64_fixed_parameter"))
REFUSED = [     # (connection, what our master says, what the SSP writer for libcosim and ecos says)
    (TO_PARAMETER, "connection vdp.x0 -> ft.Float64_fixed_parameter: "
                   "ft.Float64_fixed_parameter is a parameter, expected input",
     "connection vdp.x0 -> ft.Float64_fixed_parameter: FMU ft has no input "
     "'Float64_fixed_parameter'"),
    ((("vdp", "x0"), ("ft", "Int32_input")),
     "connection vdp.x0 -> ft.Int32_input: type mismatch, Real -> Integer", None),
    ((("ft2", "Boolean_output"), ("ft", "Int32_input")),
     "connection ft2.Boolean_output -> ft.Int32_input: type mismatch, Boolean -> Integer", None),
    ((("ft2", "String_output"), ("ft", "Float64_discrete_input")),
     "connection ft2.String_output -> ft.Float64_discrete_input: type mismatch, String -> Real",
     None),
]


def refused_system(connection):
    return System({"vdp": fmu("VanDerPol"), "ft": fmu("Feedthrough"),
                   "ft2": fmu("Feedthrough")}, [connection], ["vdp", "ft", "ft2"])


@pytest.mark.parametrize("connection, said, _", REFUSED)
def test_our_master_refuses_a_bad_connection_without_an_illegal_call(connection, said, _):
    """The system is refused after its FMUs were instantiated: they are freed with
    fmi2FreeInstance alone (an fmi2Terminate would make each log an illegal call)."""
    echo = io.StringIO()
    with pytest.raises(CosimError, match=re.escape(said)):
        MasterEngine(refused_system(connection), STOP, STEP, echo=echo)
    assert ILLEGAL not in echo.getvalue() and "error" not in echo.getvalue()


@pytest.mark.parametrize("settings, said", [
    ({("ft", "Enumeration_input"): 7.0},
     "setting ft.Enumeration_input: 7 is not the value of an item of Option"),
    ({("ft", "Enumeration_input"): "Option 9"},
     "setting ft.Enumeration_input: 'Option 9' is not an item of Option"),
    ({("ft", "Boolean_input"): 2.0},
     "setting ft.Boolean_input: 2.0 is not a valid Boolean (0 or 1)"),
    ({("ft", "String_input"): 1.0}, "setting ft.String_input: 1.0 is not a String"),
    ({("ft", "Int32_input"): "three"}, "setting ft.Int32_input: 'three' is not a valid Integer"),
])
def test_a_refused_setting_leaves_no_illegal_call(settings, said):
    """Refused in initialisation mode: each instance is freed without fmi2Terminate."""
    echo = io.StringIO()
    engine = MasterEngine(feedthrough_system(), STOP, STEP, echo=echo)
    try:
        with pytest.raises(CosimError, match=re.escape(said)):
            engine.initialise(settings)
    finally:
        engine.free()
    assert ILLEGAL not in echo.getvalue()


@pytest.mark.parametrize("connection, said, ssp_said", REFUSED)
@pytest.mark.parametrize("name", ["libcosim", "ecos"])
def test_libcosim_and_ecos_refuse_a_bad_connection_before_starting(connection, said, ssp_said,
                                                                    name):
    """Refused when the package is written, before libcosim or ecos starts."""
    def start():
        engine = make_engine(name, refused_system(connection), STOP, STEP)
        try:
            engine.initialise({})
        finally:
            engine.free()
    with pytest.raises(CosimError, match=re.escape(ssp_said or said)):
        start()


def test_after_an_error_the_instance_is_freed_without_terminate():
    """Stair's counter may be set before initialisation only: setting it once stepping is an
    fmi2Error, after which FMI 2.0 allows fmi2FreeInstance alone (the FMU, which has moved
    to its terminated state, would log an illegal fmi2Terminate)."""
    log, echo = [], io.StringIO()
    stair = FmuInstance("s", fmu("Stair"), log, echo)
    try:
        stair.setup_experiment(0.0, 1.0)
        stair.enter_initialisation()
        stair.exit_initialisation()
        stair.do_step(0.0, 0.2)
        counter = stair.vars["counter"].valueReference
        with pytest.raises(CosimError, match="FMU s: fmi2SetInteger returned error at t = 0 s"):
            stair.set_values("Integer", value_refs([counter]), (c_int * 1)(5))
        assert stair.state is FmuState.ERROR
    finally:
        stair.free()
    assert stair.state is FmuState.FREED
    assert [r.status for r in log] == ["error"] and ILLEGAL not in echo.getvalue()


def test_an_initialised_instance_is_terminated_then_freed():
    log = []
    vdp = FmuInstance("v", fmu("VanDerPol"), log, None)
    vdp.setup_experiment(0.0, 1.0)
    vdp.enter_initialisation()
    vdp.exit_initialisation()
    assert vdp.state is FmuState.STEPPING
    vdp.free()
    assert vdp.state is FmuState.FREED and not [r for r in log if r.status != "ok"]
    vdp.free()          # a second free makes no call


# ---- an engine that cannot run a system says so ----------------------------------------------

def test_an_abort_inside_libcosim_is_an_error_of_this_process(monkeypatch):
    """The package we wrote for libcosim before it took Enumerations (ssc:Enumeration
    connectors, FMUs as they are) makes libcosim's SSP reader abort its process: the child's,
    which this process reports, with libcosim's last words, and survives."""
    def without_integer_enumerations(*args, integer_enumerations=False, **kwargs):
        return ssp.export_ssp(*args, **kwargs)

    monkeypatch.setattr(libcosim_engine, "export_ssp", without_integer_enumerations)
    with pytest.raises(CosimError, match=r"libcosim ended its process \(signal SIGABRT\) "
                                         r"while loading the system: .*Don't know how to "
                                         r"handle Enumeration type"):
        libcosim_engine.LibcosimEngine(feedthrough_system(), STOP, STEP)


# ---- the command line, as the new user met it -----------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("engine", ["fmpy", "libcosim", "ecos"])
def test_the_command_line_runs_vanderpol_into_feedthrough(tmp_path, engine):
    """`cosim.py --config sys.toml` on every FMU engine: it completes, notes the String output
    it does not record, and prints no paper table for a system that tracks nothing."""
    config = tmp_path / "sys.toml"
    config.write_text(f"""order = ["vdp", "ft"]
[fmus]
vdp = "{fmu('VanDerPol')}"
ft = "{fmu('Feedthrough')}"
[[connections]]
from = "vdp.x0"
to = "ft.Float64_continuous_input"
[parameters.ft]
String_input = "hello"
Enumeration_input = "Option 2"
[experiment]
stop = 1.0
step = 0.01
""")
    r = run_cosim("--config", config, "--engine", engine, "--no-plots", "--no-progress",
                  "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "note: String outputs are not recorded: ft.String_output" in r.stderr
    assert "paper" not in r.stdout and "completed" in r.stdout
    cols = read_results(tmp_path / "out")
    assert "ft.String_output" not in cols and np.all(cols["ft.Enumeration_output"] == 2.0)
