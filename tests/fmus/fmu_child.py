"""Drive the built FMUs through plain fmpy (not our harness) in a child process and print one
JSON object; the tests run it with subprocess and check the exit code, so a host crash, at
exit included, fails the test instead of killing pytest.

    python tests/fmus/fmu_child.py CASE DIST_DIR [ARGS...]
"""
import json
import os
import math
import sys
from pathlib import Path

import numpy as np
from fmpy import extract, instantiate_fmu, read_model_description
from fmpy.fmi1 import FMICallException


class Fmu:
    """One instance, its value references by name, and the log messages it sent."""

    def __init__(self, path, name, logs):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.name, self.logs = name, logs

        def logger(env, instance, status, category, message):
            logs.append({"instance": (instance or b"").decode(), "status": status,
                         "category": (category or b"").decode(),
                         "message": (message or b"").decode()})

        self._logger = logger
        # fmpy's own instantiation (not our harness), logging on, our logger callback
        self.s = instantiate_fmu(extract_once(path), self.md, "CoSimulation",
                                 debug_logging=True, logger=logger)

    def init(self, **values):
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for var, value in values.items():
            self.set(var, value)
        self.s.exitInitializationMode()

    def set(self, var, value):
        if self.types[var] == "Boolean":
            self.s.setBoolean([self.vr[var]], [bool(value)])
        elif self.types[var] == "Integer":
            self.s.setInteger([self.vr[var]], [int(value)])
        else:
            self.s.setReal([self.vr[var]], [float(value)])

    def get(self, *names):
        return self.s.getReal([self.vr[n] for n in names])

    def step(self, t, h):
        """doStep status: 0 ok, 2 discard (fmpy raises on anything above warning)."""
        try:
            self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            return 0
        except FMICallException as exc:
            return exc.status

    def free(self):
        """Free the instance but keep the library loaded (as harness/core/fmu.py does): fmpy's
        freeInstance would dlclose it, and reloading pythonfmu's native layer has aborted
        hosts at exit."""
        self.s.terminate()
        self.s.fmi2FreeInstance(self.s.component)


_EXTRACTED = {}


def extract_once(path):
    key = str(Path(path).resolve())
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(key)
    return _EXTRACTED[key]


CONTROLLER_OUT = ("u1", "u2", "x1d", "x2d", "x3d", "e1", "e2", "e3", "s", "psi1", "psi2",
                  "psi3", "f_hat", "phi_hat")


def drive(c, steps, t0=0.0, h=1e-3, x=(2.5, 0.5, 0.5)):
    """Step a controller with fixed inputs; return the outputs after each step."""
    out = []
    for k in range(steps):
        c.s.setReal([c.vr["x1"], c.vr["x2"], c.vr["x3"]], list(x))
        assert c.step(t0 + k * h, h) == 0
        out.append(c.get(*CONTROLLER_OUT))
    return out


def case_rollback(dist):
    logs = []
    c = Fmu(dist / "T3Controller.fmu", "c", logs)
    c.init()
    drive(c, 200)                       # the T3-FLS parameters have learnt something by now
    state = c.s.getFMUstate()
    first = drive(c, 50, t0=0.2)
    c.s.setFMUstate(state)
    again = drive(c, 50, t0=0.2)
    c.s.setFMUstate(state)             # a state can be restored more than once
    twice = drive(c, 50, t0=0.2)
    c.s.freeFMUstate(state)
    p = Fmu(dist / "NWRPlant.fmu", "p", logs)
    p.init()
    for k in range(100):
        p.step(k * 1e-3, 1e-3)
    pstate = p.s.getFMUstate()
    p.step(0.1, 1e-3)
    x_first = p.get("x1", "x2", "x3")
    p.s.setFMUstate(pstate)
    p.step(0.1, 1e-3)
    x_again = p.get("x1", "x2", "x3")
    c.free()
    p.free()
    return {"controller_same": first == again, "restored_twice_same": first == twice,
            "changed": first[0] != first[-1], "plant_same": x_first == x_again}


def case_serialised_state(dist, model):
    """A state serialised to bytes by one instance, read back by a fresh one: both then step
    the same to the bit.  Inputs: a fixed pseudo-random sequence."""
    logs = []
    a, b = Fmu(dist / f"{model}.fmu", "a", logs), Fmu(dist / f"{model}.fmu", "b", logs)
    a.init()
    b.init()
    inputs = [v.name for v in a.md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in a.md.modelVariables if v.causality == "output"]
    values = np.random.default_rng(7).uniform(-0.5, 0.5, size=(300, len(inputs)))

    def run(instance, start, stop):
        for k in range(start, stop):
            for name, value in zip(inputs, values[k]):
                instance.set(name, value)
            assert instance.step(k * 1e-3, 1e-3) == 0
        return instance.get(*outputs)

    run(a, 0, 200)
    state = a.s.getFMUstate()
    serial = a.s.serializeFMUstate(state)
    a.s.freeFMUstate(state)
    copy = b.s.deSerializeFMUstate(serial)
    b.s.setFMUstate(copy)
    b.s.freeFMUstate(copy)
    first, second = run(a, 200, 300), run(b, 200, 300)
    a.free()
    b.free()
    return {"first": first, "second": second, "bytes": len(serial),
            "errors": [m for m in logs if m["status"] > 1]}


def case_reset(dist):
    logs = []
    c = Fmu(dist / "T3Controller.fmu", "c", logs)
    c.init()
    fresh = drive(c, 100)
    c.s.reset()
    c.init()
    after = drive(c, 100)
    c.free()
    return {"same_after_reset": fresh == after, "moved": fresh[0] != fresh[-1]}


def case_two_instances(dist):
    logs = []
    a = Fmu(dist / "T3Controller.fmu", "a", logs)
    b = Fmu(dist / "T3Controller.fmu", "b", logs)
    p = Fmu(dist / "NWRPlant.fmu", "p", logs)
    a.init()
    b.init(learning_rate=0.0, delta=8.0)
    p.init(x1_start=3.0)
    out_a, out_b = drive(a, 100), drive(b, 100)
    p.step(0.0, 1e-3)
    x_plant = p.get("x1")
    for f in (a, b, p):
        f.free()
    lone = Fmu(dist / "T3Controller.fmu", "lone", [])
    lone.init()
    out_lone = drive(lone, 100)
    lone.free()
    return {"a_equals_lone": out_a == out_lone, "b_differs": out_a != out_b,
            "plant_x1": x_plant[0]}


def case_bad_inputs(dist):
    """Each bad input of docs/interface.md: the status of the first doStep, the error-level log
    messages it caused, and whether a fixed cause lets the instance step again."""
    results = {}
    bad_params = {"a0": 6.0, "k": -1.0, "b3": math.nan, "learning_rate": -1.0,
                  "max_internal_step": 0.0}
    for var, value in bad_params.items():
        logs = []
        c = Fmu(dist / "T3Controller.fmu", f"c_{var}", logs)
        c.init(**{var: value})
        status = c.step(0.0, 1e-3)
        status_again = c.step(0.0, 1e-3)
        c.s.reset()
        c.init()
        after_reset = c.step(0.0, 1e-3)
        results[f"controller parameter {var}"] = {
            "status": status, "again": status_again, "after_fix": after_reset, "logs": logs}
        c.free()
    for label, fmu, var, value, h in (
            ("controller input x3 = nan", "T3Controller.fmu", "x3", math.nan, 1e-3),
            ("controller input x1 = inf", "T3Controller.fmu", "x1", math.inf, 1e-3),
            ("plant input u2 = nan", "NWRPlant.fmu", "u2", math.nan, 1e-3),
            ("controller step h = 0", "T3Controller.fmu", None, None, 0.0),
            ("controller step h = -1e-3", "T3Controller.fmu", None, None, -1e-3),
            ("plant step h = nan", "NWRPlant.fmu", None, None, math.nan)):
        logs = []
        f = Fmu(dist / fmu, "f", logs)
        f.init()
        good = {"x1": 2.5, "x2": 0.5, "x3": 0.5, "u1": 3.0, "u2": -2.0}
        if var is not None:
            f.set(var, value)
        status = f.step(0.0, h)
        if var is not None:
            f.set(var, good[var])
        after_fix = f.step(0.0, 1e-3)
        results[label] = {"status": status, "after_fix": after_fix, "logs": logs}
        f.free()
    logs = []
    p = Fmu(dist / "NWRPlant.fmu", "p", logs)
    p.init(disturbance_scale=math.inf)
    results["plant parameter disturbance_scale"] = {"status": p.step(0.0, 1e-3), "logs": logs}
    p.free()
    return results


def case_initial_outputs(dist):
    c = Fmu(dist / "T3Controller.fmu", "c", [])
    c.init(u1_start=2.0)
    out = dict(zip(CONTROLLER_OUT, c.get(*CONTROLLER_OUT)))
    c.free()
    p = Fmu(dist / "NWRPlant.fmu", "p", [])
    p.init(x2_start=0.75)
    x = p.get("x1", "x2", "x3")
    p.free()
    return {"controller": out, "plant": x}


def case_loop(dist, ordering, stop, *plant_settings):
    """The closed loop by a master written here: 'jacobi', 'controller-first' or
    'plant-first' Gauss-Seidel; plant_settings are name=value, c.name=value sets a controller
    parameter, and controller=MODEL picks the controller FMU.  Returns the RMSE and the
    largest |e| from 10 s on, with e = plant x - controller xd (not the controller's own e
    outputs), and the largest |u1|, |u2| over every step (or where u stopped being finite)."""
    stop, h = float(stop), 1e-3
    settings = dict(item.split("=") for item in plant_settings)
    model = settings.pop("controller", "T3Controller")     # controller=SMCController: a baseline
    own = {k[2:]: float(settings.pop(k)) for k in list(settings) if k.startswith("c.")}
    c, p = Fmu(dist / f"{model}.fmu", "c", []), Fmu(dist / "NWRPlant.fmu", "p", [])
    c.init(input_sample_lead=1.0 if ordering == "plant-first" else 0.0, **own)
    p.init(**{k: float(v) for k, v in settings.items()})
    peak_u = [0.0, 0.0]
    xs, us = ["x1", "x2", "x3"], ["u1", "u2"]

    def to_controller():
        c.s.setReal([c.vr[n] for n in xs], p.get(*xs))

    def to_plant():
        u = c.get(*us)
        for i in (0, 1):
            peak_u[i] = max(peak_u[i], abs(u[i])) if math.isfinite(u[i]) else math.inf
        p.s.setReal([p.vr[n] for n in us], u)

    n, sq, late, rows = int(round(stop / h)), [0.0] * 3, [0.0] * 3, 0
    for k in range(n + 1):
        x, xd = p.get(*xs), c.get("x1d", "x2d", "x3d")
        for i in range(3):
            e = x[i] - xd[i]
            sq[i] += e * e
            if k * h >= 10.0:
                late[i] = max(late[i], abs(e))
        rows += 1
        if k == n:
            break
        t = k * h
        if ordering == "jacobi":
            to_controller()
            to_plant()
            status = c.step(t, h) or p.step(t, h)
        elif ordering == "controller-first":
            to_controller()
            status = c.step(t, h)
            to_plant()
            status = status or p.step(t, h)
        else:
            to_plant()
            status = p.step(t, h)
            to_controller()
            status = status or c.step(t, h)
        if status:
            return {"failed_at": t, "peak_u": peak_u}
    c.free()
    p.free()
    return {"rmse": [math.sqrt(s / rows) for s in sq], "late_max": late, "peak_u": peak_u}


# the paper's outputs that a step changes and a get does not evaluate: states and errors
UNEVALUATED = {"plant": ("x1", "x2", "x3"),
               "controller": ("u1", "u2", "x1d", "x2d", "x3d", "e1", "e2", "e3")}


def case_recorded_loop(dist, stop, reads="unevaluated"):
    """The paper's loop as a plain FMPy master records it: controller-first Gauss-Seidel at
    t = k h, h = 1 ms, reading at each communication point the UNEVALUATED outputs, or
    (reads="all") every output of both FMUs.  Returns {"fmu.variable": [value per row]} of
    the UNEVALUATED columns; JSON gives each float back to the bit."""
    stop, h = float(stop), 1e-3
    c, p = Fmu(dist / "T3Controller.fmu", "c", []), Fmu(dist / "NWRPlant.fmu", "p", [])
    fmus = {"controller": c, "plant": p}
    c.init(input_sample_lead=0.0)
    p.init()
    read = {name: ([v.name for v in fmu.md.modelVariables if v.causality == "output"]
                   if reads == "all" else list(UNEVALUATED[name]))
            for name, fmu in fmus.items()}
    columns = {f"{name}.{var}": [] for name, names in UNEVALUATED.items() for var in names}
    xs, us = ["x1", "x2", "x3"], ["u1", "u2"]
    c.s.setReal([c.vr[n] for n in xs], p.get(*xs))
    n = int(round(stop / h))
    for k in range(n + 1):
        for name, fmu in fmus.items():
            values = dict(zip(read[name], fmu.get(*read[name])))
            for var in UNEVALUATED[name]:
                columns[f"{name}.{var}"].append(values[var])
        if k == n:
            break
        t = k * h
        if c.step(t, h):
            return {"failed_at": t}
        p.s.setReal([p.vr[v] for v in us], c.get(*us))
        if p.step(t, h):
            return {"failed_at": t}
        c.s.setReal([c.vr[v] for v in xs], p.get(*xs))
    c.free()
    p.free()
    return columns


ROBOT_REFERENCE = ("x_ref", "y_ref", "theta_ref", "v_ref", "omega_ref", "dv_ref",
                   "domega_ref", "ddomega_ref")


def case_robot_loop(dist, controller, stop, h, *settings):
    """A robot's loop by a master written here: Trajectory, a robot controller (model name)
    and DiffDrivePlant, controller-first Gauss-Seidel with the reference stepped last.
    settings: t.name=value (trajectory), c.name=value (controller), p.name=value (plant),
    nan_at=T (the controller's x input is NaN for the step at t = T, which the master retries
    with the measurement when the controller refuses it), unlinked=1 (the
    reference's derivatives are not connected).  Returns the largest position error
    hypot(dx, dy) and |heading error| (wrapped here) from 10 s on, computed from the plant's
    pose and the trajectory's outputs, the peaks of |v| and |omega|, whether every command
    was finite, and the statuses of the steps that were not ok with their times."""
    stop, h = float(stop), float(h)
    pairs = dict(item.split("=", 1) for item in settings)
    nan_at = float(pairs.pop("nan_at", "nan"))
    unlinked = pairs.pop("unlinked", "0") == "1"
    by = {prefix: {k[2:]: float(v) for k, v in pairs.items() if k.startswith(prefix + ".")}
          for prefix in "tcp"}
    logs = []
    tr = Fmu(dist / "Trajectory.fmu", "t", logs)
    c = Fmu(dist / f"{controller}.fmu", "c", logs)
    p = Fmu(dist / "DiffDrivePlant.fmu", "p", logs)
    for f, prefix in ((tr, "t"), (c, "c"), (p, "p")):
        f.init(**by[prefix])
    linked = ROBOT_REFERENCE[:5] if unlinked else ROBOT_REFERENCE
    pose = ("x", "y", "theta")
    late_pos = late_head = peak_v = peak_w = 0.0
    finite, refused = True, []
    n = int(round(stop / h))
    for k in range(n + 1):
        t = k * h
        x, y, th = p.get(*pose)
        xr, yr, thr = tr.get("x_ref", "y_ref", "theta_ref")
        if t >= 10.0:
            dth = math.atan2(math.sin(th - thr), math.cos(th - thr))
            late_pos = max(late_pos, math.hypot(x - xr, y - yr))
            late_head = max(late_head, abs(dth))
        if k == n:
            break
        bad = abs(t - nan_at) < 0.5 * h
        c.s.setReal([c.vr[v] for v in pose], [math.nan if bad else x, y, th])
        c.s.setReal([c.vr[v] for v in linked], tr.get(*linked))
        status = c.step(t, h)
        if status:      # refused: the master retries the step with the measurement it has
            refused.append([t, status])
            c.s.setReal([c.vr[v] for v in pose], [x, y, th])
            status = c.step(t, h)
            if status:
                return {"failed_at": t, "fmu": c.name, "logs": logs[-3:]}
        v, w = c.get("v", "omega")
        finite = finite and math.isfinite(v) and math.isfinite(w)
        peak_v, peak_w = max(peak_v, abs(v)), max(peak_w, abs(w))
        p.s.setReal([p.vr["v"], p.vr["omega"]], [v, w])
        for f in (p, tr):
            status = f.step(t, h)
            if status:
                return {"failed_at": t, "fmu": f.name, "logs": logs[-3:]}
    for f in (c, p, tr):
        f.free()
    return {"late_position": late_pos, "late_heading": late_head, "peak_v": peak_v,
            "peak_omega": peak_w, "finite": finite, "refused": refused,
            "errors": [m["message"] for m in logs if m["status"] >= 3]}


def case_robot_rollback(dist, controller, theta_start="0.3", saved_at="100"):
    """A robot controller and the plant: a state saved after `saved_at` steps, 50 steps, the
    state restored, the same 50 steps again; the commands must be the same to the bit.  With
    theta_start = 3.4 the robot starts facing away, and the state is saved while it turns
    in place (the law stopped, its weights kept) and restored before the law starts again."""
    logs = []
    c, p = Fmu(dist / f"{controller}.fmu", "c", logs), Fmu(dist / "DiffDrivePlant.fmu", "p", logs)
    c.init()
    p.init(x_start=0.2, y_start=-0.1, theta_start=float(theta_start))
    h, saved_at = 0.01, int(saved_at)

    def run(k0, steps):
        out = []
        for k in range(k0, k0 + steps):
            t = k * h
            c.s.setReal([c.vr[n] for n in ("x", "y", "theta", "v_ref", "omega_ref")],
                        [*p.get("x", "y", "theta"), 0.5, 0.25])
            c.s.setReal([c.vr[n] for n in ("x_ref", "y_ref", "theta_ref")],
                        [2.0 * math.sin(0.25 * t), 2.0 - 2.0 * math.cos(0.25 * t), 0.25 * t])
            c.step(t, h)
            out.append(c.get("v", "omega"))
            p.s.setReal([p.vr["v"], p.vr["omega"]], out[-1])
            p.step(t, h)
        return out

    run(0, saved_at)
    states = c.s.getFMUstate(), p.s.getFMUstate()
    first = run(saved_at, 50)
    c.s.setFMUstate(states[0])
    p.s.setFMUstate(states[1])
    again = run(saved_at, 50)
    c.free()
    p.free()
    return {"same": first == again, "changed": first[0] != first[-1],
            "turning_then": first[0][0] == 0.0, "law_after": first[-1][0] != 0.0}


def run_ops(f, ops, outputs=(), seen=None):
    """Apply ops to an instance; return each op's status (0 ok, else the fmpy status), and
    how many OK steps left a non-finite output among `outputs`.  The values of each "get"
    (or "getsome": the same) go into `seen` as text, so that NaN compares."""
    statuses, saved, nonfinite, restores = [], None, 0, 0
    for op in ops:
        kind = op[0]
        try:
            if kind == "set":
                f.set(op[1], op[2])
            elif kind in ("get", "getsome"):
                values = f.get(*op[1])
                assert all(isinstance(v, float) for v in values)
                if seen is not None:
                    seen.append(repr(values))
            elif kind == "step":
                statuses.append(f.step(op[1], op[2]))
                if statuses[-1] == 0 and outputs:
                    nonfinite += not all(math.isfinite(v) for v in f.get(*outputs))
                continue
            elif kind == "init":
                f.init()
            elif kind == "reset":
                f.s.reset()
            elif kind == "terminate":
                f.s.terminate()
            elif kind == "save":        # the state, and its copy through bytes
                state = f.s.getFMUstate()
                saved = [state, f.s.deSerializeFMUstate(f.s.serializeFMUstate(state))]
            elif kind == "restore" and saved is not None:
                restores += 1           # from the state and from its copy, in turns
                f.s.setFMUstate(saved[restores % 2])
            statuses.append(0)
        except FMICallException as exc:
            statuses.append(exc.status)
    return statuses, nonfinite


def case_sequences(dist, model, ops_file):
    """The sequences one after another on one instance, reset between them; after each, the
    reset instance runs a fixed probe whose outputs must equal a never-used instance's."""
    spec = json.loads(Path(ops_file).read_text())
    fresh_fmu = Fmu(dist / f"{model}.fmu", "fresh", [])
    fresh = run_ops(fresh_fmu, spec["probe"])[0], probe_outputs(fresh_fmu, spec["outputs"])
    fresh_fmu.free()
    logs, out = [], []
    f = Fmu(dist / f"{model}.fmu", "f", logs)
    for ops in spec["sequences"]:
        logs.clear()
        statuses, nonfinite = run_ops(f, ops, spec["outputs"])
        errors = sum(1 for log in logs if log["status"] == 3)
        f.s.reset()
        after_reset = run_ops(f, spec["probe"])[0], probe_outputs(f, spec["outputs"])
        f.s.reset()
        out.append({"statuses": statuses, "reset_like_fresh": after_reset == fresh,
                    "nonfinite_after_ok_step": nonfinite, "probe_statuses": after_reset[0],
                    "errors": errors})
    f.free()
    return out


def probe_outputs(f, names):
    return [v if math.isfinite(v) else repr(v) for v in f.get(*names)]


def case_sensor_actuator(dist):
    """The Sensor's delay, seeded noise and quantisation, and the Actuator's saturation, lag
    and rate limit, stepped by hand with known inputs."""
    out = {}
    s = Fmu(dist / "Sensor.fmu", "s", [])
    s.init(delay=2e-3)
    seen = []
    for k in range(6):
        s.set("x1", float(k))
        seen.append(s.get("y1")[0])
        s.step(k * 1e-3, 1e-3)
    s.free()
    out["delayed"] = seen
    noise = []
    for seed in (1, 1, 2):
        n = Fmu(dist / "Sensor.fmu", "n", [])
        n.init(noise_std=0.01, seed=seed)
        ys = []
        for k in range(200):
            n.step(k * 1e-3, 1e-3)
            ys.append(n.get("y2")[0])
        noise.append(ys)
        n.free()
    out["noise"] = noise
    q = Fmu(dist / "Sensor.fmu", "q", [])
    q.init(quantum=0.25)
    q.set("x3", 0.6)
    out["quantised"] = q.get("y3")[0]
    q.free()
    a = Fmu(dist / "Actuator.fmu", "a", [])
    a.init(u1_limit=2.0, u2_time_constant=0.01, u2_rate_limit=0.0)
    a.set("u1_command", 5.0)
    a.set("u2_command", 1.0)
    out["saturated"] = a.get("u1")[0]
    a.step(0.0, 1e-3)
    out["lagged"] = a.get("u2")[0]
    a.free()
    r = Fmu(dist / "Actuator.fmu", "r", [])
    r.init(u1_rate_limit=100.0)
    r.set("u1_command", 10.0)
    r.step(0.0, 1e-3)
    out["rate_limited"] = r.get("u1")[0]
    r.free()
    logs = []
    w = Fmu(dist / "Sensor.fmu", "w", logs)
    w.init()
    w.s.setReal([w.vr["seed"]], [3.0])         # a Real set on an Integer: refused, logged
    out["wrong_type"] = {"step": w.step(0.0, 1e-3), "logs": [g["message"] for g in logs]}
    w.free()
    return out


def case_instances(dist, *models):
    """Each FMU instantiated, stepped and freed three times in one process, then two of its
    instances alive at once: returns, per model, the u or x it output after each step."""
    out = {}
    for model in models:
        values = []
        fmus = [Fmu(dist / f"{model}.fmu", f"{model}{i}", []) for i in range(2)]
        for i in range(3):
            f = Fmu(dist / f"{model}.fmu", f"{model}-{i}", [])
            f.init()
            values.append([f.step(0.0, 1e-3), *f.get(*first_outputs(f))])
            f.free()
        for f in fmus:
            f.init()
            values.append([f.step(0.0, 1e-3), *f.get(*first_outputs(f))])
            f.free()
        out[model] = values
    return out


def first_outputs(f):
    return [v.name for v in f.md.modelVariables if v.causality == "output"][:2]


def case_beside_stock(dist, stock_fmu, order):
    """Our controller (its loader finds this process's Python) and a stock pythonfmu FMU in one
    Python host, instantiated in the given order ('ours-first' or 'stock-first'), both stepped
    together, then freed: each one's outputs, and the stock one's view of sys.prefix."""
    paths = {"ours": dist / "T3Controller.fmu", "stock": Path(stock_fmu)}
    names = ["ours", "stock"] if order == "ours-first" else ["stock", "ours"]
    fmus = {name: Fmu(paths[name], name, []) for name in names}
    for f in fmus.values():
        f.init()
    ours, stock = fmus["ours"], fmus["stock"]
    ours.set("x1", 2.5), ours.set("x2", 0.5), ours.set("x3", 0.5)
    statuses = [[ours.step(k * 1e-3, 1e-3), stock.step(k * 1e-3, 1e-3)] for k in range(20)]
    out = {"statuses": statuses, "u": ours.get("u1", "u2"), "y": stock.get("y")[0],
           "prefix": stock.s.getString([stock.vr["prefix"]])[0].decode(),
           "host_prefix": sys.prefix}
    for f in fmus.values():
        f.free()
    return out

def case_failing_slave(dist, fmu):
    """A slave whose do_step raises and whose second construction raises (Fragile in
    tests/fmus/test_native_host.py): each call's status, and the messages logged."""
    logs = []
    f = Fmu(Path(fmu), "fragile", logs)
    f.init()

    def status(call, *args):
        try:
            call(*args)
            return 0
        except FMICallException as exc:
            return exc.status

    statuses = {"step": status(f.s.doStep, 0.0, 1e-3),
                "reset": status(f.s.reset),
                "step after": status(f.s.doStep, 0.0, 1e-3),
                "get after": status(f.s.getReal, [f.vr["y"]]),
                "reset again": status(f.s.reset)}
    f.s.freeInstance()
    return {"statuses": statuses, "messages": [m["message"] for m in logs]}


def case_libcosim_ssp(dist, ssp, steps):
    """Open an .ssp with libcosim's own SSP loader (its step and parameters from the file, no
    help from our harness), step it, and report what libcosim holds.  dist is unused."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    import shutil
    import tempfile

    log_output_level(CosimLogLevel.WARNING)
    # libcosim extracts the package into the temporary directory and removes it only when the
    # execution is destroyed, which this host never does: a folder of ours, removed below
    os.environ["TMPDIR"] = tmp = tempfile.mkdtemp(prefix="fmu_child-libcosim-")
    execution = CosimExecution.from_ssp_file(ssp)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    slaves = {s.name.decode(): s.index for s in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in slaves.items()}
    ok = execution.step(int(steps))
    values = {f"{name}.{var}": observer.last_real_values(slaves[name], [refs[name][var]])[0]
              for name, var in (("plant", "x1"), ("controller", "u1"), ("controller", "x1d"))}
    # the execution is left to the end of the process
    shutil.rmtree(tmp, ignore_errors=True)
    return {"ok": ok, "slaves": sorted(slaves), "time": execution.status().current_time * 1e-9,
            "values": values}


def case_values(dist, model, ops_file):
    """The sequences on one instance, reset between them: the values of every get, and the
    statuses; for the same sequences with and without the value cache."""
    spec = json.loads(Path(ops_file).read_text())
    f = Fmu(dist / f"{model}.fmu", "f", [])
    seen = []
    for ops in spec["sequences"]:
        seen.append(run_ops(f, ops, seen=seen)[0])
        f.s.reset()
    f.free()
    return seen


def case_python_calls(dist, steps):
    """How often the controller's and the plant's Python set_real, get_real and do_step run
    while a Gauss-Seidel loop written here makes its FMI calls (set x, get every output, step
    the controller, get u, set u on the plant, step it, get x)."""
    c, p = (Fmu(dist / f"{m}.fmu", m, []) for m in ("T3Controller", "NWRPlant"))
    c.init()
    p.init()
    counts = {}
    for module in ("t3_controller_fmu", "nwr_plant_fmu"):
        cls = next(v for v in vars(sys.modules[module]).values()
                   if isinstance(v, type) and v.__module__ == module)
        for method in ("set_real", "get_real", "do_step"):
            def counted(self, *args, _f=getattr(cls, method), _key=f"{cls.__name__}.{method}"):
                counts[_key] = counts.get(_key, 0) + 1
                return _f(self, *args)
            setattr(cls, method, counted)
    outputs = [v.name for v in c.md.modelVariables if v.causality == "output"]
    x = p.get("x1", "x2", "x3")
    for k in range(int(steps)):
        c.s.setReal([c.vr[n] for n in ("x1", "x2", "x3")], x)
        c.get(*outputs)
        c.step(k * 1e-3, 1e-3)
        p.s.setReal([p.vr["u1"], p.vr["u2"]], c.get("u1", "u2"))
        p.step(k * 1e-3, 1e-3)
        x = p.get("x1", "x2", "x3")
    c.free()
    p.free()
    return counts


def case_bad_resources(dist, model):
    """fmi2Instantiate with resource locations that are not the FMU's resources folder (pythonfmu
    0.7 alone crashes the host on them): each gives NULL and an error message; a good one after
    them still instantiates."""
    from ctypes import byref

    from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE, fmi2CoSimulation)
    from fmpy.logging import addLoggerProxy     # formats the message's printf arguments

    path = dist / f"{model}.fmu"
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract_once(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bad")
    messages = []

    def logger(env, instance, status, category, message):
        messages.append((status, (message or b"").decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    addLoggerProxy(byref(callbacks))
    out = {}
    good = Path(extract_once(path), "resources").as_uri()
    for location in ("file:///nonexistent/resources", "", good + "/missing", good):
        messages.clear()
        c = s.fmi2Instantiate(b"bad", fmi2CoSimulation, md.guid.encode(), location.encode(),
                              byref(callbacks), 0, 1)
        out[location] = {"null": not c, "errors": [m for st, m in messages if st == 3]}
        if c:
            s.fmi2FreeInstance(c)
    out["good"] = good
    return out


CASES = {"beside_stock": case_beside_stock, "failing_slave": case_failing_slave, "sensor_actuator": case_sensor_actuator,
         "instances": case_instances, "sequences": case_sequences, "rollback": case_rollback,
         "reset": case_reset, "serialised_state": case_serialised_state, "two_instances": case_two_instances,
         "bad_inputs": case_bad_inputs, "initial_outputs": case_initial_outputs,
         "loop": case_loop, "recorded_loop": case_recorded_loop, "robot_loop": case_robot_loop,
         "robot_rollback": case_robot_rollback, "libcosim_ssp": case_libcosim_ssp,
         "values": case_values, "python_calls": case_python_calls,
         "bad_resources": case_bad_resources}

if __name__ == "__main__":
    case, dist, *rest = sys.argv[1:]
    print(json.dumps(CASES[case](Path(dist), *rest)), flush=True)
    # and the process exits normally: the tests check that it does, with status 0
