"""The loader's value cache (fmu_src/native/fmu_loader.c, t3nwr_fmu/value_cache.py): sets of
inputs and gets of current outputs answered in C.  It must change nothing but the cost: random
call sequences give the same statuses and values, bit for bit, with the cache and without it
(T3NWR_VALUE_CACHE=0), and in a master's loop only doStep and the gets of outputs that an
input set made stale reach Python."""
import json

import pytest
from hypothesis import HealthCheck, Phase, given, settings, strategies as st

from conftest import run_child, slow_except
from test_fmi_behaviour import SPECS, concrete, op_strategy

CACHED = ["T3Controller", "NWRPlant", "Sensor", "Actuator", "SMCController", "MPCController",
          "T3FLCController"]


def with_partial_gets(spec):
    """The behaviour test's operations, and gets of a few outputs and inputs in any order."""
    names = spec.outputs + sorted(spec.inputs)
    some = st.lists(st.sampled_from(names), min_size=1, max_size=4).map(
        lambda chosen: ("getsome", chosen))
    return st.one_of(op_strategy(spec), some, some)


@pytest.mark.parametrize("model", slow_except(CACHED, "T3Controller"))
def test_same_statuses_and_values_with_and_without_the_cache(model, tmp_path_factory, dist):
    spec = SPECS[model]

    # no shrinking: each example runs two child processes
    @settings(max_examples=2, deadline=None, derandomize=True, phases=[Phase.generate],
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(st.lists(st.lists(with_partial_gets(spec), min_size=5, max_size=30), min_size=6,
                    max_size=6))
    def check(sequences):
        sequences = [seq + [("get",)] for seq in sequences]     # every sequence reads
        ops = [concrete(seq, spec)[0] for seq in sequences]
        path = tmp_path_factory.mktemp("ops") / "ops.json"
        path.write_text(json.dumps({"sequences": ops, "outputs": spec.outputs}))
        cached = run_child("values", dist, model, path)
        plain = run_child("values", dist, model, path, env={"T3NWR_VALUE_CACHE": "0"})
        assert cached == plain
    check()


def test_only_steps_and_stale_outputs_reach_python(dist):
    steps = 50
    cached = run_child("python_calls", dist, steps)
    plain = run_child("python_calls", dist, steps, env={"T3NWR_VALUE_CACHE": "0"})
    # every call goes to Python without the cache
    assert plain == {"T3Controller.set_real": steps, "T3Controller.get_real": 2 * steps,
                     "T3Controller.do_step": steps, "NWRPlant.set_real": steps,
                     "NWRPlant.get_real": steps + 1, "NWRPlant.do_step": steps}
    # with it: the steps, and the controller's outputs after each set of x (they depend on x)
    assert cached == {"T3Controller.get_real": steps, "T3Controller.do_step": steps,
                      "NWRPlant.do_step": steps}


@pytest.mark.parametrize("model", ["T3Controller", "NWRPlant"])
def test_inputs_set_after_restoring_a_state_from_before_initialisation(model, tmp_path, dist):
    """A state saved before initialisation, restored after it: the cache of the first
    initialisation is still attached, so the next sets land in C, and the next
    exitInitializationMode must take them (found by review: it built from the old inputs)."""
    spec = SPECS[model]
    name, nominal = sorted(spec.inputs.items())[0]
    ops = [["save"], ["init"], ["step", 0.0, 1e-3], ["restore"], ["set", name, nominal + 0.5],
           ["init"], ["getsome", spec.outputs + [name]], ["step", 0.0, 1e-3], ["get", spec.outputs]]
    path = tmp_path / "ops.json"
    path.write_text(json.dumps({"sequences": [ops], "outputs": spec.outputs}))
    cached = run_child("values", dist, model, path)
    assert cached == run_child("values", dist, model, path, env={"T3NWR_VALUE_CACHE": "0"})
    first_get = next(v for v in cached if isinstance(v, str))
    assert repr(nominal + 0.5) in first_get         # the input set after the restore counts
