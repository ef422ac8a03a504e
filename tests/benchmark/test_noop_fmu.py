"""harness/benchmark/noop_fmu.py: the do-nothing pythonfmu FMU of the bench's FMI call floor,
as its class declares it (the bench builds and runs it, tests/benchmark/test_measure.py)."""
from pythonfmu import Fmi2Causality, Fmi2Slave

from harness.benchmark.noop_fmu import Noop
from harness.benchmark.measure import NOOP_SCRIPT


def test_noop_has_three_real_inputs_three_real_outputs_and_a_step_that_does_nothing():
    noop = Noop(instance_name="noop", resources=None)
    assert isinstance(noop, Fmi2Slave)
    by_causality = {}
    for v in noop.vars.values():
        by_causality.setdefault(v.causality, []).append(v.name)
    assert by_causality == {Fmi2Causality.input: ["a", "b", "c"],
                            Fmi2Causality.output: ["y1", "y2", "y3"]}
    before = {name: getattr(noop, name) for name in ("a", "b", "c", "y1", "y2", "y3")}
    assert noop.do_step(0.0, 1e-3) is True
    assert {name: getattr(noop, name) for name in before} == before


def test_the_bench_builds_this_script():
    assert NOOP_SCRIPT.name == "noop_fmu.py" and NOOP_SCRIPT.is_file()
