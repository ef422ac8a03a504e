"""harness/core/wiring.py: connections checked (names, causality, type, one driver per input)
and ordered so that values pass through direct feedthrough within a step; an algebraic loop
refused.  On FMU files that hold a model description only: connect() reads the FMUs' variables
and dependencies (FmuInstance.variable, FmuInstance.direct_inputs) and instantiates none."""
import pytest

from conftest import fake_fmu
from harness.core.errors import CosimError
from harness.core.fmu import FmuInstance, read_description
from harness.core.wiring import TypedWire, Wire, connect


class Described:
    """What connect() asks of an FmuInstance, from the model description alone."""
    variable = FmuInstance.variable
    direct_inputs = FmuInstance.direct_inputs

    def __init__(self, name, path):
        self.name, self.md = name, read_description(name, path)
        self.vars = {v.name: v for v in self.md.modelVariables}


@pytest.fixture
def fmus(tmp_path):
    """src: outputs y1, y2 (no direct dependency) and an Integer output;
    pass_: output w follows input v at once; sink: inputs a, b and an Integer input;
    silent: output s whose dependencies the FMU does not say, input r."""
    files = {
        "src": [("y1", "output", "Real", []), ("y2", "output", "Real", []),
                ("count", "output", "Integer", []), ("back", "input", "Real")],
        "pass_": [("v", "input", "Real"), ("w", "output", "Real", ["v"])],
        "sink": [("a", "input", "Real"), ("b", "input", "Real"), ("n", "input", "Integer"),
                 ("z", "output", "Real", [])],
        "silent": [("r", "input", "Real"), ("s", "output", "Real")],
    }
    return {name: Described(name, fake_fmu(tmp_path / f"{name}.fmu", variables))
            for name, variables in files.items()}


def vr(fmu, name):
    return fmu.vars[name].valueReference


def test_a_chain_is_ordered_through_the_feedthrough_fmu(fmus):
    # listed last to first: the wire into pass_ must still come before the one out of it
    wiring = connect(fmus, [(("pass_", "w"), ("sink", "a")), (("src", "y1"), ("pass_", "v"))])
    assert [(dst, w.src.name) for dst, w in wiring.propagation] == [("pass_", "src"),
                                                                    ("sink", "pass_")]
    assert [w.src.name for w in wiring.by_destination["sink"]] == ["pass_"]
    assert wiring.by_destination["src"] == [] and wiring.by_destination["silent"] == []
    assert wiring.by_destination["pass_"][0] is wiring.propagation[0][1]    # the same Wire


def test_connections_from_one_fmu_to_another_are_one_wire(fmus):
    wiring = connect(fmus, [(("src", "y2"), ("sink", "b")), (("src", "y1"), ("sink", "a"))])
    assert len(wiring.propagation) == 1
    dst, w = wiring.propagation[0]
    assert dst == "sink" and isinstance(w, Wire) and w.src is fmus["src"]
    assert w.src_vrs == [vr(fmus["src"], "y2"), vr(fmus["src"], "y1")]
    assert w.dst_vrs == [vr(fmus["sink"], "b"), vr(fmus["sink"], "a")]


def test_a_ring_without_feedthrough_is_no_loop(fmus):
    connect(fmus, [(("src", "y1"), ("sink", "a")), (("sink", "z"), ("src", "back"))])


def test_an_algebraic_loop_is_refused(fmus, tmp_path):
    other = Described("other", fake_fmu(tmp_path / "other.fmu", [
        ("i", "input", "Real"), ("o", "output", "Real", ["i"])]))
    with pytest.raises(CosimError, match=r"algebraic loop through (pass_\.w -> other\.o|"
                                         r"other\.o -> pass_\.w)"):
        connect({**fmus, "other": other}, [(("pass_", "w"), ("other", "i")),
                                        (("other", "o"), ("pass_", "v"))])


def test_an_fmu_that_does_not_say_its_dependencies_feeds_through_all_inputs(fmus):
    assert fmus["silent"].direct_inputs("s") == {"r"}
    assert fmus["src"].direct_inputs("y1") == set()
    with pytest.raises(CosimError, match="algebraic loop"):
        connect(fmus, [(("silent", "s"), ("pass_", "v")), (("pass_", "w"), ("silent", "r"))])


def test_an_input_driven_twice_is_refused(fmus):
    with pytest.raises(CosimError, match=r"connection pass_\.w -> sink\.a: sink\.a is already "
                                         r"driven by src\.y1"):
        connect(fmus, [(("src", "y1"), ("sink", "a")), (("pass_", "w"), ("sink", "a"))])


@pytest.mark.parametrize("connection, said", [
    ((("src", "count"), ("sink", "a")), "connection src.count -> sink.a: type mismatch, "
                                        "Integer -> Real"),
    ((("src", "y1"), ("sink", "n")), "type mismatch, Real -> Integer"),
    ((("robot", "y1"), ("sink", "a")), "no FMU 'robot'; the system has src, pass_, sink, silent"),
    ((("src", "y1"), ("robot", "a")), "no FMU 'robot'"),
    ((("src", "y9"), ("sink", "a")), "FMU src has no variable 'y9'; its outputs are count, y1, y2"),
    ((("src", "back"), ("sink", "a")), "src.back is an input, expected output"),
    ((("src", "y1"), ("sink", "z")), "sink.z is an output, expected input"),
])
def test_a_bad_connection_is_refused_by_name(fmus, connection, said):
    with pytest.raises(CosimError, match=said.replace(".", r"\.")):
        connect(fmus, [connection])


def test_an_integer_connection_is_a_wire_of_its_own_type(fmus):
    """Real and Integer connections between the same two FMUs are two wires: each makes the
    fmi2Get* / fmi2Set* calls of its type."""
    wiring = connect(fmus, [(("src", "y1"), ("sink", "a")), (("src", "count"), ("sink", "n"))])
    kinds = {w.kind: w for _, w in wiring.propagation}
    assert set(kinds) == {"Real", "Integer"}
    assert type(kinds["Real"]) is Wire and isinstance(kinds["Integer"], TypedWire)
    assert kinds["Integer"].src_names == ["count"]
    assert kinds["Integer"].dst_vrs == [vr(fmus["sink"], "n")]
