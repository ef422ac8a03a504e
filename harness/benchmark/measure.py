"""Speed of the controller FMU and of our co-simulation, measured side by side in one process
(command: harness/bench.py).

1. The floor: fmi2DoStep, fmi2GetReal and fmi2SetReal of three Reals on a do-nothing pythonfmu
   FMU (harness/benchmark/noop_fmu.py), called the way our master calls them, with pythonfmu's
   binary and with ours (the loader, fmu_src/native/).
2. The controller's step: T3Controller.fmu's fmi2DoStep against that floor, and the same step
   of the algorithm package (t3nwr) called directly in Python, on the same inputs; and
   T3UnicycleController.fmu's fmi2DoStep beside T3Controller.fmu's, timed in turns; and the
   standalone T3Controller.fmu (build_fmu.py --standalone) beside the ordinary one in a
   native host: size, first fmi2Instantiate, step cost.
3. The paper's 20 s case at 1 ms: our Gauss-Seidel and Jacobi masters (and Gauss-Seidel with
   its loop in Python throughout), the direct-call baseline (the very step functions the FMUs
   call, in a plain Python loop: the floor for our FMUs), the in-process reference simulation
   and the libcosim engine on the same FMUs.
4. Growth: with the fuzzy sets per input (3, 5, 7: 27, 125, 343 rules) and with the
   communication steps over the same 20 s (1e3 to 1e6), and the memory over the longest run.
5. Studies on Dask: a batch of Monte Carlo cases run serially in this process and on a local
   cluster of two single-threaded workers; the parallel efficiency, the distributed path's
   overhead per case and the cases per core-hour (harness/benchmark/parallel.py).

Times are medians over `repeats` runs (wall clock, so run it on a quiet machine).  `quick`:
2 s instead of 20 s, at most 1e4 steps and 4 Dask cases, not 8 (for the tests; its figures
are not the benchmark's).
"""
import importlib
import json
import os
import platform
import statistics
import subprocess
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from ctypes import c_double
from pathlib import Path

import build_fmu
import numpy as np
from t3nwr.control import ControllerParams
from t3nwr.controller import InitialState, SampledStep, T3Law
from t3nwr.model import Plant
from t3nwr.paper import PLANT_X0
from t3nwr.simulate import simulate

from harness.benchmark import parallel
from harness.core.config import PAPER_CONFIG, load_config
from harness.core.experiment import steps_for
from harness.core.fmu import FmuInstance, value_refs
from harness.engines import execution
from harness.engines.master import MasterEngine
from harness.studies.catalog import ensure_built, fmu_folder

NOOP_SCRIPT = Path(__file__).resolve().with_name("noop_fmu.py")
PLANT_MAX_STEP = 2.5e-4        # NWRPlant.fmu's default max_internal_step
CONTROLLER_MAX_STEP = 1e-3     # T3Controller.fmu's default max_internal_step
TARGETS = {"cosim / direct": 1.25, "master overhead": 0.10, "controller step [us]": 50.0,
           "20 s loop [s]": 2.0, "robot / paper step": 1.2, "dask efficiency": 0.85,
           "dask overhead": 0.03}


def machine():
    """What the figures were measured on: CPU, cores, Python, numpy."""
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "system": platform.platform()}


def median_of(repeats, run):
    """run() -> dict of numbers, repeated; the median of each."""
    return medians([run() for _ in range(repeats)])


def medians(results):
    """The median of each number over a list of dicts with the same keys."""
    return {key: statistics.median(r[key] for r in results) for key in results[0]}


# --- 1. the floor ----------------------------------------------------------------------------
def build_noop(folder):
    """The do-nothing FMU, built by pythonfmu into `folder`."""
    from pythonfmu import FmuBuilder

    return FmuBuilder.build_FMU(NOOP_SCRIPT, dest=folder)


def with_our_binary(fmu, folder):
    """A copy of a pythonfmu FMU in `folder` with our Linux binary (the loader, as build_fmu.py
    puts it in) in place of pythonfmu's."""
    return build_fmu.native_loader.with_loader(fmu, Path(folder) / "ours" / Path(fmu).name)


def initialised(name, path):
    """An instance of an FMU, through initialisation, with no parameter set."""
    fmu = FmuInstance(name, path, [], echo=None)
    for call in ("setupExperiment", "enterInitializationMode", "exitInitializationMode"):
        fmu.call(f"fmi2{call[0].upper()}{call[1:]}", getattr(fmu.slave, call))
    return fmu


def floor(noop, calls):
    """Microseconds per fmi2DoStep, fmi2GetReal(3) and fmi2SetReal(3) of the noop FMU."""
    fmu = initialised("noop", noop)
    inputs = [v.valueReference for v in fmu.md.modelVariables if v.causality == "input"]
    vrs, values = value_refs(inputs), (c_double * 3)(1.0, 2.0, 3.0)
    out_vrs = value_refs(fmu.output_vrs)
    timed = {"do_step": lambda k: fmu.do_step(k * 1e-3, 1e-3),
             "get_real": lambda k: fmu.get_reals(out_vrs, values),
             "set_real": lambda k: fmu.set_reals(vrs, values)}
    result = {}
    for name, call in timed.items():
        start = time.perf_counter()
        for k in range(calls):
            call(k)
        result[f"{name}_us"] = 1e6 * (time.perf_counter() - start) / calls
    fmu.free()
    return result


# --- 2. and 3.: co-simulation and the direct-call baseline -------------------------------------
def cosim(algorithm, stop, step, settings=None, on_row=None, native=True):
    """One run of our master on the paper's system; wall and per-FMU call times.  native
    False: its Python loop throughout (harness/core/stepping.py).  The engine is driven
    here, not through harness.run, because the figures are of its FMUs' calls (their step
    and get/set times), which a Result does not hold."""
    system = load_config(PAPER_CONFIG, fmu_folder())
    engine = MasterEngine(system, stop, step, algorithm, echo=None, native=native)
    rows = np.empty((steps_for(stop, step) + 1, len(engine.columns))) if on_row is None else None

    def keep(t, row):              # as DirectLoop keeps its rows: into an array made once
        rows[round(t / step)] = row

    try:
        engine.initialise(settings or {})
        engine.run(on_row or keep)
        fmus = engine.fmus
        inside = sum(f.step_s + f.io_s for f in fmus.values())
        c = fmus["controller"]
        result = {"wall_s": engine.wall_s, "fmi_s": inside,
                  "overhead_fraction": (engine.wall_s - inside) / engine.wall_s,
                  "controller_step_us": 1e6 * c.step_s / c.steps,
                  "plant_step_us": 1e6 * fmus["plant"].step_s / c.steps,
                  "io_us": 1e6 * sum(f.io_s for f in fmus.values()) / c.steps}
    finally:
        engine.free()
    return result, (engine.columns, rows)


class DirectLoop:
    """The paper's loop with no FMI in between: the step functions the two FMUs call
    (t3nwr.controller.SampledStep's outputs and step, which reuses what the outputs' evaluation
    kept, and t3nwr.model.Plant.step), in Gauss-Seidel order, the same row recorded per
    step."""

    def __init__(self, sets_per_input=3):
        from t3nwr.fuzzy import T3FLS, T3FLSConfig
        from t3nwr.model import ChainedModel, Reference, paper_plus_sine

        self.law = T3Law(ControllerParams(), fuzzy=T3FLS(T3FLSConfig(
            sets_per_input=sets_per_input)), reference=Reference())
        self.plant = Plant(ChainedModel(), disturbance=paper_plus_sine())
        self.stepper = SampledStep(self.law)

    COLUMNS = [f"controller.{name}" for name in T3Law.OUTPUTS] + [
        f"plant.x{i}" for i in (1, 2, 3)]

    def run(self, stop, step, keep_rows=True):
        law, plant, stepper = self.law, self.plant, self.stepper
        n = steps_for(stop, step)
        x = PLANT_X0
        z = law.initial_state(InitialState(), x)
        z_next, h_last = np.empty_like(z), None
        rows = np.empty((n + 1, len(T3Law.OUTPUTS) + 3)) if keep_rows else None
        start = time.perf_counter()
        for k in range(n + 1):
            t = k * step        # the FMU's time too: it keeps to the grid k h of our master
            values = stepper.outputs(t, z, x, h_last, CONTROLLER_MAX_STEP)
            if keep_rows:
                rows[k, :-3] = values
                rows[k, -3:] = x
            if k == n:
                break
            z, z_next = stepper.step(t, z, x, step, CONTROLLER_MAX_STEP, 0, z_next, True), z
            x = plant.step(t, x, float(z[0]), float(z[1]), step, PLANT_MAX_STEP)
            h_last = step
        return time.perf_counter() - start, rows


def slave_class(script, name):
    """The slave class `name` of the FMU script fmu_src/<script>.py."""
    return getattr(importlib.import_module(f"fmu_src.{script}"), name)


class SlaveLoop:
    """The paper's loop on the FMUs' own Python classes (fmu_src/*_fmu.py) driven directly:
    the calls our master makes per step (set, get, doStep), with no FMI transport (ctypes,
    pythonfmu's native layer) in between.  It splits the co-simulation's overhead into what
    our FMU classes add to the package and what the FMI layer and the master add."""

    def __init__(self):
        NWRPlant = slave_class("nwr_plant_fmu", "NWRPlant")
        ControllerSlave = slave_class("t3_controller_fmu", "T3Controller")
        self.plant = NWRPlant(instance_name="plant", resources=None)
        self.controller = ControllerSlave(instance_name="controller", resources=None)
        for slave in (self.plant, self.controller):
            slave.setup_experiment(0.0)
            slave.enter_initialization_mode()
            slave.exit_initialization_mode()

    def vrs(self, slave, names=None, causality="output"):
        return [vr for vr, v in slave.vars.items()
                if (v.name in names if names else v.causality.name == causality)]

    def run(self, stop, step):
        plant, ctrl = self.plant, self.controller
        plant_out, ctrl_out = self.vrs(plant), self.vrs(ctrl)
        x_in, u_out = self.vrs(ctrl, ("x1", "x2", "x3")), self.vrs(ctrl, ("u1", "u2"))
        u_in = self.vrs(plant, ("u1", "u2"))
        n = steps_for(stop, step)
        rows = np.empty((n + 1, len(plant_out) + len(ctrl_out)))
        start = time.perf_counter()
        x = plant.get_real(plant_out)
        ctrl.set_real(x_in, x)
        for k in range(n + 1):
            rows[k] = x + ctrl.get_real(ctrl_out)
            if k == n:
                break
            t = k * step
            ctrl.do_step(t, step)
            plant.set_real(u_in, ctrl.get_real(u_out))
            plant.do_step(t, step)
            x = plant.get_real(plant_out)
            ctrl.set_real(x_in, x)
        return time.perf_counter() - start, rows


def controller_replay(states, step):
    """Microseconds per controller step on a recorded plant trajectory: the FMU's
    fmi2DoStep (after the master's set of x and read of the outputs, as in a run) and the
    package's SampledStep.step called directly after the same output evaluation."""
    fmu = initialised("controller", fmu_folder() / "T3Controller.fmu")
    inputs = [fmu.vars[f"x{i}"].valueReference for i in (1, 2, 3)]
    vrs, values = value_refs(inputs), (c_double * 3)()
    row = np.empty(len(fmu.outputs))
    fmu.record_into(row, 0)
    fmu_s = 0.0
    for k, x in enumerate(states):
        values[:] = x
        fmu.set_reals(vrs, values)
        fmu.read_outputs()
        start = time.perf_counter()
        fmu.do_step(k * step, step)
        fmu_s += time.perf_counter() - start
    fmu.free()
    direct = DirectLoop()
    z = direct.law.initial_state(InitialState(), tuple(states[0]))
    z_next, h_last = np.empty_like(z), None
    direct_s = 0.0
    for k, x in enumerate(states):
        x = tuple(x)
        direct.stepper.outputs(k * step, z, x, h_last, CONTROLLER_MAX_STEP)
        start = time.perf_counter()
        z, z_next = direct.stepper.step(k * step, z, x, step, CONTROLLER_MAX_STEP, 0, z_next,
                                        True), z
        direct_s += time.perf_counter() - start
        h_last = step
    return {"fmu_step_us": 1e6 * fmu_s / len(states),
            "direct_step_us": 1e6 * direct_s / len(states)}


def robot_controller_replay(stop, step):
    """Microseconds per controller step of T3UnicycleController.fmu and of T3Controller.fmu
    at the same communication step and internal step (one RK4 substep each), on inputs
    recorded beforehand: the robot's on the circle from the configs' start (the package's
    loop, t3nwr.robot_loop), the paper's plant's.  A step is what a master calls per step: set
    the inputs, get the outputs, fmi2DoStep (T3Controller's doStep reuses the evaluation its
    outputs made).  Timed in turns, so that a machine whose speed drifts slows both alike."""
    from t3nwr.diffdrive import DiffDrive
    from t3nwr.robot_loop import offset_pose, simulate_robot
    from t3nwr.trajectory import Circle
    from t3nwr.unicycle import UnicycleT3

    circle = Circle()
    run = simulate_robot(UnicycleT3(), DiffDrive(pose=offset_pose(circle.state(0.0))), circle,
                         stop, step, max_step=step)
    poses = np.stack([run.columns[n] for n in ("x", "y", "theta")], axis=1)[:-1]
    refs = [circle.state(t) for t in run.time[:-1]]
    robot = initialised("controller", fmu_folder() / "T3UnicycleController.fmu")
    names = ("x", "y", "theta", "x_ref", "y_ref", "theta_ref", "v_ref", "omega_ref", "dv_ref",
             "domega_ref", "ddomega_ref")
    robot_vrs = value_refs([robot.vars[n].valueReference for n in names])
    robot_values = (c_double * len(names))()
    paper = initialised("controller", fmu_folder() / "T3Controller.fmu")
    paper_vrs, paper_values = value_refs([paper.vars[f"x{i}"].valueReference
                                          for i in (1, 2, 3)]), (c_double * 3)()
    rows = [np.empty(len(fmu.outputs)) for fmu in (robot, paper)]     # where outputs are read
    robot.record_into(rows[0], 0)
    paper.record_into(rows[1], 0)
    sim = simulate(stop=stop, step=step)
    states = np.stack([sim.columns[f"x{i}"] for i in (1, 2, 3)], axis=1)
    spent = {"robot": 0.0, "paper": 0.0}
    for k, (pose, ref) in enumerate(zip(poses, refs)):
        robot_values[:] = (*pose, ref.x, ref.y, ref.theta, ref.v, ref.omega, ref.dv,
                           ref.domega, ref.ddomega)
        paper_values[:] = states[k]
        for name, fmu, vrs, values in (("robot", robot, robot_vrs, robot_values),
                                       ("paper", paper, paper_vrs, paper_values)):
            start = time.perf_counter()
            fmu.set_reals(vrs, values)
            fmu.read_outputs()
            fmu.do_step(k * step, step)
            spent[name] += time.perf_counter() - start
    robot.free()
    paper.free()
    n = len(refs)
    return {"robot_step_us": 1e6 * spent["robot"] / n, "paper_step_us": 1e6 * spent["paper"] / n,
            "ratio": spent["robot"] / spent["paper"]}


PAPER_HOST = Path(__file__).resolve().with_name("native") / "paper_host.c"


def paper_host_figures(folder, stop):
    """fmi2Instantiate's and the loop's wall [s] of T3Controller unzipped in `folder`, in
    the native host paper_host.c (no Python in the process: a standalone FMU starts its own
    runtime, an ordinary one the build's)."""
    host = Path(folder).parent / "paper_host"
    if not host.exists():
        subprocess.run(["cc", "-O2", str(PAPER_HOST), "-ldl", "-lm", "-o", str(host)],
                       check=True, capture_output=True)
    root = ET.parse(Path(folder) / "modelDescription.xml").getroot()
    vr = {v.get("name"): v.get("valueReference") for v in root.iter("ScalarVariable")}
    cmd = [str(host), str(folder), "T3Controller", root.get("guid"), "1", repr(stop),
           ",".join(vr[n] for n in ("x1", "x2", "x3")), ",".join(vr[n] for n in ("u1", "u2")),
           ",".join(vr[n] for n in ("x1d", "x2d", "x3d"))]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.splitlines()
    return json.loads(out[0])


def standalone_figures(stop):
    """The standalone T3Controller.fmu beside the ordinary one: the files' sizes [MB], the
    first fmi2Instantiate and the controller's cost per step in the native host [us]
    (each host process starts its Python afresh).  The standalone FMU is built, when missing
    or stale, where `build_fmu.py --standalone` puts it: standalone/ in the FMU folder."""
    built = build_fmu.build_all(fmu_folder() / "standalone", report_current=False,
                                standalone=True, models=["T3Controller"])[0]
    with tempfile.TemporaryDirectory(prefix="t3nwr_bench_") as tmp:
        out, ordinary = {}, fmu_folder() / "T3Controller.fmu"
        for kind, fmu in (("standalone", built), ("ordinary", ordinary)):
            folder = Path(tmp) / kind
            with zipfile.ZipFile(fmu) as archive:
                archive.extractall(folder)
            run = paper_host_figures(folder, stop)
            out[kind] = {"size_mb": fmu.stat().st_size / 1e6,
                         "first_instantiate_s": run["instantiate_s"],
                         "step_us": 1e6 * run["loop_s"] / steps_for(stop, 1e-3)}
    return out


def engine_wall(engine, stop, step):
    """Wall time of an engine's loop on the paper's system, run through harness.run: for
    libcosim its steps and the reading of every output from its observer, as our master
    reads them, on the same FMUs; for the reference engine the integration alone."""
    return execution.run(load_config(PAPER_CONFIG, fmu_folder()), engine, stop, step, echo=None).check().wall_s


# --- 4. growth -------------------------------------------------------------------------------
def resident_mib():
    """This process's resident memory [MiB]."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def memory_run(stop, step):
    """A run that keeps no rows, with the resident memory sampled ten times as it goes."""
    n = steps_for(stop, step)
    samples = []

    def sample(t, row):
        if round(t / step) % max(n // 10, 1) == 0:
            samples.append(resident_mib())

    result, _ = cosim("gauss-seidel", stop, step, on_row=sample)
    return {**result, "rss_mib": samples}


def growth(stop, step_counts, sets, repeats):
    """The cost against the fuzzy sets per input and against the number of steps."""
    by_sets = {}
    for n_sets in sets:
        settings = {("controller", "fuzzy_sets_per_input"): float(n_sets)}
        by_sets[n_sets] = median_of(repeats, lambda: cosim(
            "gauss-seidel", stop, 1e-3, settings, on_row=lambda t, r: None)[0])
    by_steps = {}
    for n in step_counts[:-1]:
        by_steps[n] = median_of(repeats, lambda: cosim(
            "gauss-seidel", stop, stop / n, on_row=lambda t, r: None)[0])
    longest = step_counts[-1]
    by_steps[longest] = memory_run(stop, stop / longest)
    return by_sets, by_steps


# --- the report --------------------------------------------------------------------------------
def paper_case(stop, step, repeats):
    """The case on every engine, {engine: [(figures, rows or None), ...]}.  The engines take
    turns in every round, so that a machine whose speed drifts (a virtual one does, by up to
    1.5x within minutes) slows them alike and their ratios hold."""
    def rows_of(run):
        return lambda: (lambda wall, rows: ({"wall_s": wall}, rows))(*run())

    engines = {"gauss-seidel": lambda: cosim("gauss-seidel", stop, step),
               "jacobi": lambda: (cosim("jacobi", stop, step)[0], None),
               "python loop": lambda: (cosim("gauss-seidel", stop, step, native=False)[0], None),
               "direct": rows_of(lambda: DirectLoop().run(stop, step)),
               "slaves": rows_of(lambda: SlaveLoop().run(stop, step)),
               "reference": lambda: ({"wall_s": engine_wall("reference", stop, step)}, None),
               "libcosim": lambda: ({"wall_s": engine_wall("libcosim", stop, step)}, None)}
    runs = {name: [] for name in engines}
    for _ in range(repeats):
        for name, run in engines.items():
            runs[name].append(run())
    return runs


def measure(repeats=3, quick=False):
    """Every figure of the benchmark, as the dict bench.json holds."""
    stop = 2.0 if quick else 20.0
    step = 1e-3
    ensure_built()
    out = {"machine": machine(), "stop": stop, "step": step, "repeats": repeats}
    with tempfile.TemporaryDirectory() as tmp:
        noop = build_noop(tmp)
        ours = with_our_binary(noop, tmp)
        out["floor"] = median_of(repeats, lambda: floor(noop, 20000))
        out["floor_ours"] = median_of(repeats, lambda: floor(ours, 20000))
    runs = paper_case(stop, step, repeats)
    (columns, rows), direct_rows = runs["gauss-seidel"][0][1], runs["direct"][0][1]
    same_order = [DirectLoop.COLUMNS.index(c) for c in columns]
    out["direct_equals_cosim"] = float(np.max(np.abs(direct_rows[:, same_order] - rows)))
    out["slaves_equal_cosim"] = float(np.max(np.abs(runs["slaves"][0][1] - rows)))
    states = rows[:-1, [columns.index(f"plant.x{i}") for i in (1, 2, 3)]]
    out["controller"] = median_of(repeats, lambda: controller_replay(states, step))
    out["robot_controller"] = median_of(repeats, lambda: robot_controller_replay(stop, step))
    out["standalone"] = standalone_figures(stop)
    figures = {name: medians([r[0] for r in rs]) for name, rs in runs.items()}
    gs, jacobi = figures["gauss-seidel"], figures["jacobi"]
    engines = {name: f["wall_s"] for name, f in figures.items()}
    out["engines_wall_s"] = engines
    out["gauss_seidel"], out["jacobi"] = gs, jacobi
    counts = (1000, 10000) if quick else (1000, 10000, 100000, 1000000)
    sets, steps = growth(stop, counts, (3, 5, 7), 1 if quick else repeats)
    out["sets"] = {str(k): v for k, v in sets.items()}
    out["steps"] = {str(k): v for k, v in steps.items()}
    out.update(cosim_wall_s=gs["wall_s"], direct_wall_s=engines["direct"],
               master_overhead_fraction=gs["overhead_fraction"],
               controller_step_us=gs["controller_step_us"],
               noop_step_us=out["floor"]["do_step_us"])
    out["dask"] = parallel.bench_figures(repeats, quick)
    return out


def table(b):
    """The benchmark's figures as the text it prints."""
    floor_us = b["noop_step_us"]
    gs = b["cosim_wall_s"]
    lines = [f"machine: {b['machine']['cpu']}, {b['machine']['cores']} cores, Python "
             f"{b['machine']['python']}, numpy {b['machine']['numpy']}; medians of "
             f"{b['repeats']} runs",
             "",
             f"{'FMI call floor (do-nothing pythonfmu FMU), us':42s} {'pythonfmu':>9s} "
             f"{'ours':>9s}",
             *(f"{'  ' + label:42s} {b['floor'][key]:9.2f} {b['floor_ours'][key]:9.2f}"
               for label, key in (("fmi2DoStep", "do_step_us"),
                                  ("fmi2GetReal, 3 Reals", "get_real_us"),
                                  ("fmi2SetReal, 3 Reals", "set_real_us"))),
             "",
             f"{'controller step (27 rules)':52s} {'us':>9s} {'x floor':>9s}",
             f"{'  T3Controller fmi2DoStep, in the 20 s run':52s} "
             f"{b['controller_step_us']:9.1f} {b['controller_step_us'] / floor_us:9.1f}",
             f"{'  T3Controller fmi2DoStep, replayed inputs':52s} "
             f"{b['controller']['fmu_step_us']:9.1f} "
             f"{b['controller']['fmu_step_us'] / floor_us:9.1f}",
             f"{'  t3nwr SampledStep.step called directly, same inputs':52s} "
             f"{b['controller']['direct_step_us']:9.1f} "
             f"{b['controller']['direct_step_us'] / floor_us:9.1f}",
             f"{'  T3UnicycleController set, get, doStep (the circle)':52s} "
             f"{b['robot_controller']['robot_step_us']:9.1f} "
             f"{b['robot_controller']['robot_step_us'] / floor_us:9.1f}",
             f"{'  T3Controller set, get, doStep, in turns with it':52s} "
             f"{b['robot_controller']['paper_step_us']:9.1f} "
             f"{b['robot_controller']['paper_step_us'] / floor_us:9.1f}",
             "",
             f"{'T3Controller.fmu, standalone and ordinary':36s} {'size MB':>8s} "
             f"{'1st instantiate s':>18s} {'step us':>8s}",
             *(f"  {kind:34s} {f['size_mb']:8.1f} {f['first_instantiate_s']:18.3f} "
               f"{f['step_us']:8.1f}" for kind, f in b["standalone"].items()),
             "  (a native host, paper_host.c, with a plant in C; each in a fresh process)",
             "",
             f"{'the ' + format(b['stop'], 'g') + ' s case at 1 ms':52s} {'wall [s]':>9s} "
             f"{'x ours':>9s}"]
    names = {"gauss-seidel": "our master, Gauss-Seidel (ours)", "jacobi": "our master, Jacobi",
             "python loop": "our master, Gauss-Seidel, its loop in Python",
             "direct": "direct-call baseline (t3nwr's steps, no FMI)",
             "slaves": "our FMU classes called in Python (no FMI)",
             "reference": "reference simulation",
             "libcosim": "libcosim engine, same FMUs"}
    for key, wall in b["engines_wall_s"].items():
        lines.append(f"{'  ' + names[key]:52s} {wall:9.3f} {wall / gs:9.2f}")
    lines += [f"  master overhead (wall outside FMU calls): "
              f"{100 * b['master_overhead_fraction']:.1f} % of the Gauss-Seidel wall",
              f"  direct-call baseline and FMU classes equal the co-simulation to "
              f"{b['direct_equals_cosim']:.1e} and {b['slaves_equal_cosim']:.1e}", "",
              f"{'fuzzy sets per input (rules)':32s} {'wall [s]':>9s} {'controller us':>14s}"]
    for n, r in b["sets"].items():
        lines.append(f"  {n} ({int(n) ** 3}){'':24s} {r['wall_s']:9.3f} "
                     f"{r['controller_step_us']:14.1f}")
    lines += ["", f"{'communication steps over ' + format(b['stop'], 'g') + ' s':32s} "
              f"{'wall [s]':>9s} {'us per step':>14s}"]
    for n, r in b["steps"].items():
        lines.append(f"  {int(n):<30d} {r['wall_s']:9.3f} {1e6 * r['wall_s'] / int(n):14.1f}")
    longest = b["steps"][max(b["steps"], key=int)]
    rss = longest["rss_mib"]
    lines.append(f"  resident memory over the {int(max(b['steps'], key=int)):.0e}-step run: "
                 f"{min(rss):.1f} to {max(rss):.1f} MiB ({len(rss)} samples)")
    lines += ["", *dask_lines(b["dask"]), "", "targets"] + [f"  {line}" for line in verdicts(b)]
    return "\n".join(lines)


def dask_lines(d):
    """The table's lines of studies on Dask (harness/benchmark/parallel.py)."""
    stop, workers = format(d["stop"], "g"), d["workers"]
    title = f"studies on Dask: {d['cases']} Monte Carlo cases of {stop} s"
    return [f"{title:52s} {'wall [s]':>9s}",
            f"{'  serial, in this process':52s} {d['serial_wall_s']:9.3f}",
            f"{f'  local cluster, {workers} single-threaded workers':52s} "
            f"{d['cluster_wall_s']:9.3f}",
            f"  (its start-up, not in its wall: {d['startup_s']:.2f} s)",
            f"{f'  plain pool, {workers} spawned processes, no Dask':52s} "
            f"{d['pool_wall_s']:9.3f}",
            f"  parallel efficiency, serial / ({workers} x cluster): {d['efficiency']:.3f}",
            f"    the machine's own, serial / ({workers} x pool): {d['pool_efficiency']:.3f}; "
            f"pool / cluster: {d['cluster_vs_pool']:.3f}",
            f"  overhead per case on the workers (busy wall outside the case): "
            f"{1e3 * d['overhead_per_case_s']:.1f} ms,",
            f"    {100 * d['overhead_fraction']:.2f} % of a serial case "
            f"({d['mean_case_s']:.3f} s, its loop {d['mean_loop_s']:.3f} s); "
            f"FMU extraction {1e3 * d['extract_s']:.0f} ms per worker",
            f"  cases of {stop} s one core runs per hour: {d['cases_per_core_hour']:.0f}",
            "  the cluster's results equal the serial ones to the bit (but wall time): "
            + ("yes" if d["equal_results"] else "NO")]


def verdicts(b):
    """Each target, met or missed, with its figure."""
    gs, engines, target = b["cosim_wall_s"], b["engines_wall_s"], TARGETS
    checks = [(f"co-simulation <= {target['cosim / direct']:g} x direct-call baseline",
               gs / engines["direct"], gs <= target["cosim / direct"] * engines["direct"]),
              (f"master overhead <= {100 * target['master overhead']:g} % of the wall",
               b["master_overhead_fraction"],
               b["master_overhead_fraction"] <= target["master overhead"]),
              (f"controller fmi2DoStep <= {target['controller step [us]']:g} us at 27 rules",
               b["controller_step_us"], b["controller_step_us"] <= target["controller step [us]"]),
              (f"20 s loop < {target['20 s loop [s]']:g} s", gs,
               gs < target["20 s loop [s]"] or b["stop"] != 20.0),
              ("faster than libcosim", engines["libcosim"] / gs, gs < engines["libcosim"]),
              (f"T3UnicycleController step <= {target['robot / paper step']:g} x "
               "T3Controller's (27 rules, same h)", b["robot_controller"]["ratio"],
               b["robot_controller"]["ratio"] <= target["robot / paper step"])]
    # where every FMU does one internal RK4 step per communication step, a step costs the
    # same: so the wall must grow with the count alone
    per_step = [r["wall_s"] / int(n) for n, r in b["steps"].items()
                if b["stop"] / int(n) <= PLANT_MAX_STEP]
    checks.append(("cost linear in steps (us per step where h <= 2.5e-4 s, within 25 %)",
                   max(per_step) / min(per_step), max(per_step) <= 1.25 * min(per_step)))
    rss = b["steps"][max(b["steps"], key=int)]["rss_mib"]
    checks.append(("memory flat over the longest run (growth < 5 MiB)", max(rss) - rss[0],
                   max(rss) - rss[0] < 5.0))
    dask = b["dask"]
    checks += [(f"Dask parallel efficiency >= {target['dask efficiency']:g} on "
                f"{dask['workers']} workers", dask["efficiency"],
                dask["efficiency"] >= target["dask efficiency"]),
               (f"Dask overhead <= {100 * target['dask overhead']:g} % of a case",
                dask["overhead_fraction"], dask["overhead_fraction"] <= target["dask overhead"])]
    return [f"{'met   ' if ok else 'MISSED'} {name}: {value:.3g}" for name, value, ok in checks]
