"""Property-based test of every FMU at the FMI boundary: random call sequences and values,
driven through fmpy in a child process (tests/fmus/fmu_child.py), checked against the behaviour
table of docs/fmi-behaviour.md, which `allowed` below encodes.  Also: the child exits
cleanly, and a reset instance behaves like a fresh one."""
import copy
import json
import math
from dataclasses import dataclass, field, fields

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import run_child, slow_except
from t3nwr.baselines import SMCParams, T3FLCParams
from t3nwr.kanayama import KanayamaParams
from t3nwr.mpc import MPCParams

NAN, INF = math.nan, math.inf
# a robot controller's inputs: a pose near the circle's reference, and the reference
ROBOT_INPUTS = {"x": 2.3, "y": 0.2, "theta": 1.77, "x_ref": 2.0, "y_ref": 0.0,
                "theta_ref": math.pi / 2, "v_ref": 0.5, "omega_ref": 0.25, "dv_ref": 0.0,
                "domega_ref": 0.0, "ddomega_ref": 0.0}


@dataclass
class Spec:
    inputs: dict                 # input -> nominal value
    good: list                   # (parameter, value) that is valid
    bad: list                    # (parameter, value) that configure() refuses
    outputs: list
    defaults: dict = None        # parameter -> default, where default_of's table is not it


def baseline_defaults(params):
    """A baseline controller's parameter defaults, with those of the shared wrapper."""
    return {**{f.name: f.default for f in fields(params)}, "x1d_start": 2.0,
            "input_sample_lead": 0.0, "u1d_sine_amplitude": 0.0, "u1d_sine_frequency": 1.0}


SPECS = {
    "T3Controller": Spec({"x1": 2.5, "x2": 0.5, "x3": 0.5}, [("k", 12.0), ("learning_rate", 2.0)],
                         [("a0", 6.0), ("k", -1.0), ("rho1", NAN), ("input_sample_lead", 0.5)],
                         ["u1", "u2", "x3d", "e3", "psi3", "f_hat"]),
    "NWRPlant": Spec({"u1": 3.0, "u2": -2.0}, [("disturbance_scale", 2.0), ("x1_start", 3.0)],
                     [("max_internal_step", 0.0), ("f_linear", INF)], ["x1", "x2", "x3"]),
    "Sensor": Spec({"x1": 2.5, "x2": 0.5, "x3": 0.5}, [("noise_std", 0.01), ("delay", 2e-3)],
                   [("noise_std", -1.0), ("input_sample_lead", 0.5)], ["y1", "y2", "y3"]),
    "SMCController": Spec({"x1": 2.5, "x2": 0.5, "x3": 0.5},
                          [("surface_gain", 5.0), ("x1d_start", 2.2)],
                          [("boundary_layer", 0.0), ("reaching_gain", NAN),
                           ("input_sample_lead", 0.5)], ["u1", "u2", "x3d", "e3", "s2"],
                          baseline_defaults(SMCParams)),
    "MPCController": Spec({"x1": 2.5, "x2": 0.5, "x3": 0.5},
                          [("weight_x3e", 50.0), ("u1_limit", 10.0)],
                          [("prediction_step", 0.0), ("u2_limit", -1.0),
                           ("u1d_sine_frequency", 0.0)], ["u1", "u2", "x3d", "e3", "qp_status"],
                          baseline_defaults(MPCParams)),
    "T3FLCController": Spec({"x1": 2.5, "x2": 0.5, "x3": 0.5},
                            [("learning_rate", 10.0), ("u1d_sine_amplitude", 0.5)],
                            [("x1_gain", -1.0), ("fuzzy_parameter_bound", INF)],
                            ["u1", "u2", "x3d", "e3", "fuzzy_term"],
                            baseline_defaults(T3FLCParams)),
    "Actuator": Spec({"u1_command": 3.0, "u2_command": -2.0},
                     [("u1_limit", 2.0), ("u2_time_constant", 0.01)],
                     [("u1_time_constant", -1.0), ("u2_limit", NAN)], ["u1", "u2"]),
    "T3UnicycleController": Spec(
        ROBOT_INPUTS, [("k", 12.0), ("max_speed", 1.0)],
        [("turn_in_place_until", 2.0), ("max_turn_rate", -1.0), ("rho1", NAN)],
        ["v", "omega", "e_along", "e_theta"],
        {"k": 10.0, "max_speed": 2.0, "turn_in_place_until": 0.6, "max_turn_rate": 40 / 3,
         "rho1": 3.0}),
    "KanayamaController": Spec(
        ROBOT_INPUTS, [("x_gain", 5.0)], [("y_gain", 0.0), ("theta_gain", -1.0)],
        ["v", "omega", "e_cross"], {f.name: f.default for f in fields(KanayamaParams)}),
    "DiffDrivePlant": Spec(
        {"v": 0.5, "omega": 0.25}, [("slip", 0.05), ("x_start", 1.0)],
        [("slip", 1.5), ("wheel_radius", 0.0), ("max_internal_step", 0.0)],
        ["x", "y", "theta", "v_actual"],
        {"slip": 0.0, "x_start": 0.0, "wheel_radius": 0.05, "max_internal_step": 1e-3}),
    "Trajectory": Spec({}, [("period", 20.0), ("stop_time", 5.0)],
                       [("shape", 3), ("speed", -1.0)], ["x_ref", "omega_ref", "ddomega_ref"],
                       {"period": 0.0, "stop_time": 1e12, "shape": 0, "speed": 0.0}),
}


@dataclass
class Model:
    """What docs/fmi-behaviour.md says an instance is in; `allowed` gives the legal statuses."""
    spec: Spec
    initialised: bool = False
    terminated: bool = False
    time: float = 0.0
    bad_params: set = field(default_factory=set)     # set before initialisation
    fault: bool = False
    rejected: set = field(default_factory=set)       # fixed parameters set after it
    active: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)

    def __post_init__(self):
        self.inputs = dict(self.spec.inputs)

    def apply(self, op):
        """Return the set of statuses allowed for op, and update the model."""
        kind = op[0]
        if kind == "set" and op[1] in self.inputs:
            self.inputs[op[1]] = op[2]
        elif kind == "set":
            name, value = op[1], op[2]
            if not self.initialised:
                self.active[name] = value
                is_bad = (name, value) in self.spec.bad or (isinstance(value, float)
                                                           and math.isnan(value))
                (self.bad_params.add if is_bad else self.bad_params.discard)(name)
            elif not (value == self.active.get(name, default_of(self.spec, name))):
                self.rejected.add(name)
            else:
                self.rejected.discard(name)
        elif kind == "init" and not self.initialised:
            self.initialised, self.time, self.fault = True, 0.0, bool(self.bad_params)
        elif kind == "reset":
            self.__init__(self.spec)
        elif kind == "terminate":
            self.terminated = True
        elif kind == "step":
            return self.step(op[1], op[2])
        return {0}

    def step(self, t, h):
        blocked = (not self.initialised or self.terminated or self.fault or self.rejected
                   or not (math.isfinite(h) and h > 0) or t != self.time
                   or not all(math.isfinite(v) for v in self.inputs.values()))
        if blocked:
            return {2}
        wild = any(abs(v - self.spec.inputs[k]) > 10 for k, v in self.inputs.items())
        self.time = t + h
        return {0, 2} if wild else {0}


def default_of(spec, name):
    if spec.defaults is not None:
        return spec.defaults[name]
    return {"k": 10.0, "learning_rate": 12.5, "a0": 3.0, "rho1": 3.0, "input_sample_lead": 0.0,
            "disturbance_scale": 1.0, "x1_start": 2.5, "max_internal_step": 2.5e-4,
            "f_linear": -1.0, "noise_std": 0.0, "delay": 0.0, "u1_limit": 0.0,
            "u2_limit": 0.0, "u1_time_constant": 0.0, "u2_time_constant": 0.0}[name]


def op_strategy(spec):
    value = st.one_of(st.floats(-0.5, 0.5), st.sampled_from([NAN, INF, -INF, 1e300]))
    sets = [st.tuples(st.just("set"), st.sampled_from(sorted(spec.inputs)), value)] \
        if spec.inputs else []     # Trajectory has no inputs
    return st.one_of(
        *sets,
        st.sampled_from(spec.good + spec.bad).map(lambda p: ("set", *p)),
        st.tuples(st.just("step"), st.sampled_from(["ok", "ok", "ok", "zero", "negative",
                                                    "nan", "back", "skip"])),
        st.sampled_from([("init",), ("init",), ("reset",), ("terminate",), ("save",),
                         ("restore",), ("get",)]))


def concrete(ops, spec):
    """Turn symbolic steps into (t, h) from the model's time, input offsets into values, and
    check each against the model; returns (ops for the child, allowed statuses, kinds)."""
    model, out, allowed, saved = Model(spec), [], [], None
    for op in ops:
        if op[0] == "set" and op[1] in spec.inputs and math.isfinite(op[2]) and abs(op[2]) < 1:
            op = ("set", op[1], spec.inputs[op[1]] + op[2])
        if op[0] == "step":
            t, h = model.time, 1e-3
            t, h = {"ok": (t, h), "zero": (t, 0.0), "negative": (t, -h), "nan": (t, NAN),
                    "back": (t - h, h), "skip": (t + 1.0, h)}[op[1]]
            op = ("step", t, h)
        if op[0] == "get":
            op = ("get", spec.outputs)
        if op[0] == "save":
            saved = copy.deepcopy(model)
        if op[0] == "restore" and saved is not None:
            model = copy.deepcopy(saved)
        reads = ("save", "restore", "get", "getsome")
        allowed.append({0} if op[0] in reads else model.apply(op))
        out.append(list(op))
    return out, allowed


PROBE_STEPS = 5


def probe(spec):
    ops = [["init"]] + [["set", k, v] for k, v in spec.inputs.items()]
    return ops + [["step", k * 1e-3, 1e-3] for k in range(PROBE_STEPS)]


@pytest.mark.parametrize("model", slow_except(list(SPECS), "T3Controller", "NWRPlant"))
def test_random_call_sequences_follow_the_behaviour_table(model, tmp_path_factory, dist):
    spec = SPECS[model]

    @settings(max_examples=4, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(st.lists(st.lists(op_strategy(spec), min_size=1, max_size=25), min_size=8, max_size=8))
    def check(sequences):
        prepared = [concrete(ops, spec) for ops in sequences]
        path = tmp_path_factory.mktemp("ops") / "ops.json"
        path.write_text(json.dumps({"sequences": [ops for ops, _ in prepared],
                                    "probe": probe(spec), "outputs": spec.outputs}))
        results = run_child("sequences", dist, model, path)
        for (ops, allowed), result in zip(prepared, results):
            for op, ok, status in zip(ops, allowed, result["statuses"]):
                assert status in ok, (model, op, status, ok, ops)
            assert result["reset_like_fresh"], (model, ops)
            assert result["nonfinite_after_ok_step"] == 0, (model, ops)   # finite or discarded
            assert result["probe_statuses"] == [0] * len(result["probe_statuses"])
    check()
