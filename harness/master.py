"""Co-simulation masters on fmpy's FMI 2.0 API (fmpy.fmi2.FMU2Slave): Jacobi and
Gauss-Seidel with a fixed communication step, over any FMUs wired by a System (config.py).

At every communication point t_k the master sets every connected input from its source's
output, records every output, then steps:
  jacobi        every FMU steps from t_k with the inputs of t_k;
  gauss-seidel  the FMUs step one after another in `system.order`; each one's inputs are set
                from the outputs its predecessors have just computed at t_k + h.
So recorded rows hold the values of every FMU at the same instant.

The stepping loop calls the FMI functions through ctypes directly, with value-reference and
value arrays prepared once (fmpy's wrappers convert lists on every call), reads each FMU's
outputs straight into the recorded row, and transfers a connection only when its source's
outputs can have changed (the source stepped, or an input that the outputs depend on
directly was set).  harness/bench.py measures what is left of the master's own cost.
"""
from contextlib import nullcontext
from ctypes import CDLL, addressof, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass, field
import math
import sys
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi1 import calloc, free

from harness.core.stepping import CHUNK, STEP, NativeLoop, Recording, library as stepping_library

MASTERS = ("gauss-seidel", "jacobi")
_EXTRACTED = {}     # FMU file -> its folder, one per process: the library is then loaded once


def extract_once(path):
    key = str(Path(path).resolve())
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(key)
    return _EXTRACTED[key]
STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


def value_refs(vrs):
    """(value references, their count) as the ctypes objects FMI's get and set functions take."""
    return (c_uint * len(vrs))(*vrs), c_size_t(len(vrs))


class CosimError(Exception):
    """A failure the user can act on: names the FMU, the call and the simulated time."""


@dataclass
class LogRecord:
    instance: str
    status: str
    category: str
    message: str


class FmuInstance:
    """One FMU instantiated through fmpy, its variables by name, FMI calls that name it."""

    def __init__(self, name, path, log, echo=sys.stderr):
        self.name, self.path, self.log = name, path, log
        self.step_s, self.steps = 0.0, 0      # wall time in fmi2DoStep, and its count
        try:
            self.md = read_model_description(str(path))
        except Exception as exc:        # noqa: BLE001 -- fmpy raises many kinds here
            raise CosimError(f"FMU {name} ({path}) is not a valid FMU: {exc}") from None
        if self.md.coSimulation is None:
            raise CosimError(f"FMU {name} ({path}): not a co-simulation FMU")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v for v in self.md.modelVariables
                        if v.causality == "output" and v.type == "Real"]
        self.output_vrs = [v.valueReference for v in self.outputs]
        # outputs that depend on an input without delay make the outputs stale when an
        # input is set; without any, only a step does
        self.feedthrough = any(self.direct_inputs(v.name) for v in self.outputs)
        # bumped by each step / by each step and, when outputs depend on inputs, each input set
        self.version = self.changes = 0
        self.io_s = 0.0                             # wall time in fmi2Get/SetReal of the loop
        self._read_at = None
        self.unzipdir = extract_once(path)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self._echo = echo
        self._callbacks = self._make_callbacks()
        self.time = 0.0
        self.call("fmi2Instantiate", self.slave.instantiate, callbacks=self._callbacks,
                  loggingOn=True)
        # the loop's functions without argument types: ctypes then passes the ctypes objects
        # it is given as they are, where converting each argument to its declared type costs
        # more than the call (fmpy's own function objects keep theirs)
        dll = CDLL(self.slave.dll._name, handle=self.slave.dll._handle)
        self._do_step, self._get, self._set = dll.fmi2DoStep, dll.fmi2GetReal, dll.fmi2SetReal
        self._component, self._true = c_void_p(self.slave.component), c_int(1)
        self._outputs_refs = value_refs(self.output_vrs)
        self.recorded = None        # its outputs in the master's row, as ctypes doubles

    # --- the stepping loop's calls: prepared arrays, status checked here -----------------
    def record_into(self, row, offset):
        """Outputs are read into row[offset:offset + len(outputs)] (a numpy array)."""
        self.recorded = (c_double * len(self.outputs)).from_address(row.ctypes.data + 8 * offset)

    def outputs_read(self):
        """Whether the recorded row holds this FMU's outputs as they are now."""
        return self._read_at == self.changes

    def read_outputs(self):
        if self.outputs_read():
            return
        start = time.perf_counter()
        status = self._get(self._component, *self._outputs_refs, self.recorded)
        self.io_s += time.perf_counter() - start
        if status > 1:
            self.failed("fmi2GetReal", status)
        self._read_at = self.changes

    def do_step(self, t, h):
        self.time = t
        start = time.perf_counter()
        status = self._do_step(self._component, c_double(t), c_double(h), self._true)
        self.step_s += time.perf_counter() - start
        self.steps += 1
        if status > 1:
            self.failed("fmi2DoStep", status)
        self.version += 1
        self.changes += 1

    def get_reals(self, refs, values):
        """Get the Reals of refs (from value_refs) into values (ctypes doubles)."""
        start = time.perf_counter()
        status = self._get(self._component, *refs, values)
        self.io_s += time.perf_counter() - start
        if status > 1:
            self.failed("fmi2GetReal", status)

    def set_reals(self, refs, values):
        start = time.perf_counter()
        status = self._set(self._component, *refs, values)
        self.io_s += time.perf_counter() - start
        if status > 1:
            self.failed("fmi2SetReal", status)
        if self.feedthrough:
            self.changes += 1

    def failed(self, what, status):
        """Raise the CosimError of a non-OK status (what call() raises for fmpy's calls)."""
        raise CosimError(f"FMU {self.name}: {what} returned "
                         f"{STATUS[status] if 0 <= status < len(STATUS) else status} at "
                         f"t = {self.time:.6g} s{self._reason()}") from None

    def _reason(self):
        said = [r.message for r in self.log if r.instance == self.name and
                r.status in ("discard", "error", "fatal")]
        return f": {said[-1]}" if said else ""

    def _make_callbacks(self):
        from fmpy.logging import addLoggerProxy

        def text(raw):
            return (raw or b"").decode(errors="replace")

        def logger(env, instance, status, category, message):
            # fmpy's proxy sends every instance's messages to the last logger registered:
            # the record's instance name, not self, says whose message it is
            record = LogRecord(text(instance), STATUS[status] if 0 <= status < len(STATUS)
                               else str(status), text(category), text(message))
            self.log.append(record)
            if status >= 2 and self._echo is not None:
                print(f"[{record.instance}] {record.status}: {record.message}", file=self._echo)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        return callbacks

    def call(self, what, function, *args, **kwargs):
        """Call an FMI function; a non-OK status becomes a CosimError naming FMU, call, time."""
        try:
            return function(*args, **kwargs)
        except FMICallException as exc:
            self.failed(what, exc.status)
        except Exception as exc:        # e.g. instantiation returning NULL
            raise CosimError(f"FMU {self.name}: {what} failed at t = {self.time:.6g} s: "
                             f"{exc}") from None

    def variable(self, var, causalities, role):
        """The model variable `var`, checked to have one of `causalities`."""
        if var not in self.vars:
            usable = sorted(n for n, v in self.vars.items() if v.causality in causalities)
            raise CosimError(f"{role}: FMU {self.name} has no variable {var!r}; its "
                             f"{' and '.join(c + 's' for c in causalities)} are "
                             + ", ".join(usable))
        v = self.vars[var]
        if v.causality not in causalities:
            article = "an" if v.causality[0] in "aeiou" else "a"
            raise CosimError(f"{role}: {self.name}.{var} is {article} {v.causality}, expected "
                             + " or ".join(causalities))
        return v

    def direct_inputs(self, output):
        """The inputs an output depends on without delay (ModelStructure/Outputs); all inputs
        when the FMU does not say."""
        for unknown in self.md.outputs:
            if unknown.variable.name == output and unknown.dependencies is not None:
                return {v.name for v in unknown.dependencies if v.causality == "input"}
        return {v.name for v in self.md.modelVariables if v.causality == "input"}

    def set_value(self, var, value):
        """Set a parameter or input by name with the setter of its type."""
        v = self.variable(var, ("parameter", "input"), f"setting {self.name}.{var}")
        if v.variability == "constant":
            raise CosimError(f"setting {self.name}.{var}: it is a constant")
        setter = {"Real": (self.slave.setReal, float), "Integer": (self.slave.setInteger, int),
                  "Boolean": (self.slave.setBoolean, bool)}.get(v.type)
        if setter is None:
            raise CosimError(f"setting {self.name}.{var}: type {v.type} is not supported")
        function, kind = setter
        if kind is not float and float(value) != int(value):
            raise CosimError(f"setting {self.name}.{var}: {value} is not a valid {v.type}")
        self.call(f"fmi2Set{v.type}({var})", function, [v.valueReference], [kind(value)])

    def free(self):
        try:
            self.slave.terminate()
        except Exception:       # noqa: BLE001 -- a failed instance may refuse; free it anyway
            pass
        # fmi2FreeInstance only: fmpy's freeInstance would also dlclose the library, and
        # unloading and reloading pythonfmu's native layer has aborted hosts (docs/fmi-notes.md)
        self.slave.fmi2FreeInstance(self.slave.component)


@dataclass
class Wire:
    """The connections from one source FMU to one destination FMU, as value references."""
    src: FmuInstance
    src_vrs: list = field(default_factory=list)
    dst_vrs: list = field(default_factory=list)

    def prepare(self, dst):
        """Arrays for the loop, and whether the outputs wired depend on a source input."""
        n = len(self.src_vrs)
        self.dst = dst
        # in the order of the source's outputs, so that outputs side by side in its row are
        # set straight from it whatever order the connections were listed in
        position = self.src.output_vrs.index
        pairs = sorted(zip(self.src_vrs, self.dst_vrs), key=lambda pair: position(pair[0]))
        self.src_vrs, self.dst_vrs = [s for s, _ in pairs], [d for _, d in pairs]
        self.src_refs, self.dst_refs = value_refs(self.src_vrs), value_refs(self.dst_vrs)
        self.values = (c_double * n)()
        self.row_index = [position(vr) for vr in self.src_vrs]
        first = self.row_index[0]
        # outputs side by side in the row are set straight from it, not copied first
        side_by_side = self.row_index == list(range(first, first + n))
        self.row_values = ((c_double * n).from_address(addressof(self.src.recorded) + 8 * first)
                           if side_by_side else None)
        names = {v.valueReference: v.name for v in self.src.outputs}
        self.feedthrough = any(self.src.direct_inputs(names[vr]) for vr in self.src_vrs)
        # what the wired outputs are a function of, as the source's count (its steps, and its
        # input sets when they depend on inputs directly), when last transferred
        self.sent = None

    def transfer(self):
        """Set the destination's inputs from the source's outputs, if those can have changed
        since the last time."""
        src = self.src
        state = src.changes if self.feedthrough else src.version
        if state == self.sent:
            return
        if not src.feedthrough:     # nothing set later changes them: read them for the row
            src.read_outputs()
        read = src.outputs_read()
        if read and self.row_values is not None:
            values = self.row_values
        elif read:
            values = self.values
            for i, k in enumerate(self.row_index):
                values[i] = src.recorded[k]
        else:
            values = self.values
            src.get_reals(self.src_refs, values)
        self.dst.set_reals(self.dst_refs, values)
        self.sent = state


class Master:
    """Instantiate the system's FMUs, initialise them, and step them with a fixed step."""

    def __init__(self, system, algorithm="gauss-seidel", echo=sys.stderr, native=True):
        if algorithm not in MASTERS:
            raise CosimError(f"unknown master {algorithm!r}; choose from {', '.join(MASTERS)}")
        self.system, self.algorithm, self.log = system, algorithm, []
        # the repeating iterations in C (harness/stepping.py), when its library can be built
        self.native = native and stepping_library() is not None
        self.native_iterations = 0      # of the last run, stepped in C
        self.wall_s, self.interrupted = 0.0, False
        self.fmus = {}
        try:
            for name, path in system.fmus.items():
                self.fmus[name] = FmuInstance(name, path, self.log, echo)
            self.wires = self._wire()
        except Exception:
            self.free()
            raise
        self.columns = [f"{name}.{v.name}" for name, fmu in self.fmus.items() for v in fmu.outputs]
        self.row = np.empty(len(self.columns))     # each FMU reads its outputs into its part
        offset = 0
        for fmu in self.fmus.values():
            fmu.record_into(self.row, offset)
            offset += len(fmu.outputs)
        for name, wire in self.propagation:
            wire.prepare(self.fmus[name])
        order = system.order if algorithm == "gauss-seidel" else list(self.fmus)
        self.stepping = [self.fmus[name] for name in order]     # the order they step in
        # [(FMU, the connections set just before it steps)]: Gauss-Seidel sets each FMU's
        # inputs from the FMUs stepped before it; Jacobi steps all from the values at t
        self.plan = [(fmu, self.wires[fmu.name] if algorithm == "gauss-seidel" and i else [])
                     for i, fmu in enumerate(self.stepping)]

    def _wire(self):
        """Check every connection (names, causality, type, one driver per input) and group
        them: {destination: [Wire, ...]} for Gauss-Seidel, and self.propagation, the same
        connections in the order that respects direct feedthrough (a sensor's output is set
        from its input before it is read)."""
        driven, links = {}, []
        for (sf, sv), (df, dv) in self.system.connections:
            for fmu, var in ((sf, sv), (df, dv)):
                if fmu not in self.fmus:
                    raise CosimError(f"connection {sf}.{sv} -> {df}.{dv}: no FMU {fmu!r}; the "
                                     f"system has {', '.join(self.fmus)}")
            role = f"connection {sf}.{sv} -> {df}.{dv}"
            src = self.fmus[sf].variable(sv, ("output",), role)
            dst = self.fmus[df].variable(dv, ("input",), role)
            if src.type != dst.type:
                raise CosimError(f"{role}: type mismatch, {src.type} -> {dst.type}")
            if src.type != "Real":
                raise CosimError(f"{role}: only Real connections are supported, not {src.type}")
            if (df, dv) in driven:
                raise CosimError(f"{role}: {df}.{dv} is already driven by {driven[(df, dv)]}")
            driven[(df, dv)] = f"{sf}.{sv}"
            links.append((sf, sv, df, dv, src.valueReference, dst.valueReference))
        self.propagation = self._feedthrough_levels(links)
        # the same Wire objects, by destination: each remembers what it last sent
        return {name: [wire for dst, wire in self.propagation if dst == name]
                for name in self.fmus}

    def _feedthrough_levels(self, links):
        """[(dst FMU, [Wire, ...]), ...] level by level: a connection whose source output
        depends directly on an input comes after the connection that drives that input."""
        level = {}

        def depth(link, seen=()):
            if link in level:
                return level[link]
            if link in seen:
                raise CosimError("algebraic loop through " + " -> ".join(
                    f"{sf}.{sv}" for sf, sv, *_ in seen + (link,)))
            sf, sv = link[0], link[1]
            feeds = self.fmus[sf].direct_inputs(sv)
            parents = [lk for lk in links if lk[2] == sf and lk[3] in feeds]
            level[link] = 1 + max((depth(p, seen + (link,)) for p in parents), default=-1)
            return level[link]

        batches = {}
        for link in links:
            sf, _, df, _, svr, dvr = link
            wire = batches.setdefault((depth(link), df, sf), Wire(self.fmus[sf]))
            wire.src_vrs.append(svr)
            wire.dst_vrs.append(dvr)
        return [(df, wire) for (_, df, _), wire in sorted(batches.items(), key=lambda i: i[0][0])]

    def initialise(self, stop, settings):
        """setupExperiment, parameters and start values ({(fmu, var): value}), init mode."""
        for (fmu, var) in settings:
            if fmu not in self.fmus:
                raise CosimError(f"setting {fmu}.{var}: no FMU {fmu!r}; the system has "
                                 f"{', '.join(self.fmus)}")
        settings = {**self.sample_leads(), **settings}
        for name, fmu in self.fmus.items():
            fmu.call("fmi2SetupExperiment", fmu.slave.setupExperiment, startTime=0.0,
                     stopTime=stop)
            fmu.call("fmi2EnterInitializationMode", fmu.slave.enterInitializationMode)
            for (target, var), value in settings.items():
                if target == name:
                    fmu.set_value(var, value)
        for fmu in self.fmus.values():
            fmu.call("fmi2ExitInitializationMode", fmu.slave.exitInitializationMode)

    def sample_leads(self):
        """{(fmu, 'input_sample_lead'): 0 or 1} for FMUs that declare the parameter: 1 when
        Gauss-Seidel steps all of an FMU's sources before it (its inputs are then the values
        at t + h), else 0 (SCENARIO.md, defect 7)."""
        leads = {}
        for name, fmu in self.fmus.items():
            if "input_sample_lead" not in fmu.vars or not self.wires[name]:
                continue
            position = self.system.order.index
            ahead = all(position(w.src.name) < position(name) for w in self.wires[name])
            lead = self.algorithm == "gauss-seidel" and ahead
            leads[(name, "input_sample_lead")] = 1.0 if lead else 0.0
        return leads

    def read_outputs(self):
        """The row of every FMU's outputs now (the master's array: copy it to keep it)."""
        for fmu in self.fmus.values():
            fmu.read_outputs()
        return self.row

    def step(self, t, h):
        """One communication step from t; afterwards every input holds the values at t + h."""
        for fmu, wires in self.plan:
            for wire in wires:
                wire.transfer()
            fmu.do_step(t, h)
        t_next = t + h
        for fmu in self.stepping:
            fmu.time = t_next
        self.propagate()

    def propagate(self):
        """Set every connected input from its source, feedthrough order respected."""
        for _, wire in self.propagation:
            wire.transfer()

    def run(self, stop, step, on_row, progress=None, should_stop=None):
        """Step from 0 to stop; on_row(t, values) gets every communication point.  Returns
        the wall time of the stepping loop without on_row; a CosimError stops the run after
        everything up to the last completed step has been passed to on_row.  should_stop()
        is asked between steps (every CHUNK steps once the loop runs in C; a Ctrl-C flag: a
        KeyboardInterrupt raised inside an FMU's Python code would make it fmi2Fatal); when it
        says yes, run returns early with self.interrupted set.

        Iterations 1 and 2 are recorded; when they made the same FMI calls, the iterations
        after them, up to the last, run in C (harness/stepping.py), unless native is off."""
        n = steps_for(stop, step)
        ask = should_stop or (lambda: False)
        self._io_s, start = 0.0, time.perf_counter()
        self.native_iterations, recorded, native = 0, [], None
        try:
            self.propagate()
            k = 0
            while k <= n:
                if native is not None and k < n:
                    k = self._run_native(native, k, n, step, on_row, progress)
                    told = k < n and ask()
                else:
                    recording = Recording(self.fmus.values()) if self.native and k in (1, 2) \
                        else None
                    told = self._iteration(k, n, step, on_row, progress, ask, recording)
                    if recording is not None:
                        recorded.append((recording.calls, recording.reads))
                        native = self._native_loop(recorded)
                    k += 1
                if told:
                    self.interrupted = True
                    break
        finally:
            self.wall_s = time.perf_counter() - start - self._io_s
        return self.wall_s

    def _iteration(self, k, n, step, on_row, progress, ask, recording):
        """Iteration k in Python: read, pass the row on, step unless k is the last; True when
        told to stop before the step."""
        with recording or nullcontext():
            row = self.read_outputs()
            if recording is not None:
                recording.reads = len(recording.calls)
            self._pass_on(k, n, step, row, on_row, progress)
            if k < n and ask():
                return True
            if k < n:
                self.step(k * step, step)
        return False

    def _pass_on(self, k, n, step, row, on_row, progress):
        """on_row and progress of iteration k; their wall time is not the loop's."""
        t_io = time.perf_counter()
        on_row(k * step, row)
        if progress is not None:
            progress(k, n)
        self._io_s += time.perf_counter() - t_io

    def _native_loop(self, recorded):
        """The loop in C, once two recorded iterations made the same calls (and stepped), and
        no connection copies values in Python (outputs not side by side in the row:
        Wire.transfer), which the C loop would not repeat."""
        if len(recorded) < 2 or recorded[0] != recorded[1]:
            return None
        if any(wire.row_values is None for _, wire in self.propagation):
            return None
        calls, reads = recorded[0]
        if all(kind != STEP for _, kind, *_ in calls[reads:]):
            return None
        return NativeLoop(stepping_library(), calls, reads, self.row)

    def _run_native(self, loop, k, n, step, on_row, progress):
        """Iterations k .. at most k + CHUNK - 1 (not n) in C, their rows passed on; returns
        the next k, or raises the CosimError of a call that failed."""
        last = min(k + CHUNK, n)
        rows, failure = loop.run(k, last, step)
        self.native_iterations += len(rows)
        for j, row in enumerate(rows):
            self._pass_on(k + j, n, step, row, on_row, progress)
        if failure is not None:
            fmu, what, status, times = failure
            for other, t in times.items():
                other.time = t
            fmu.failed(what, status)
        for fmu in self.fmus.values():      # as the Python loop leaves them: t + h
            fmu.time = (last - 1) * step + step
        return last

    def free(self):
        for fmu in self.fmus.values():
            fmu.free()
        self.fmus = {}


def run_and_exit(main):
    """Run a command's main() and end the process with its exit code, without the C exit
    handlers: there pythonfmu 0.7's native layer releases its interpreter state twice, a
    write to freed heap memory that now and then aborts a process that loaded one of its
    FMUs ('corrupted double-linked list'; docs/fmi-notes.md).  Python's own clean-up is
    skipped too, so main() must have closed its files and pools."""
    import os
    import traceback

    try:
        code = main()
    except SystemExit as exc:
        code = exc.code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        code = 130
    except BaseException:       # noqa: BLE001 -- reported, then the same exit as Python's
        traceback.print_exc()
        code = 1
    if isinstance(code, str):
        print(code, file=sys.stderr)
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)


def steps_for(stop, step):
    n = int(round(stop / step))
    if n < 1 or not math.isclose(n * step, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise CosimError(f"stop {stop} s is not a whole number of steps of {step} s")
    return n


def simulate_system(system, algorithm="gauss-seidel", stop=20.0, step=1e-3, settings=None,
                    step_us=None):
    """Run a system to the end in memory: (time array, {column: array}, wall_s).  A
    CosimError propagates after the FMUs are freed.  A dict passed as step_us receives
    each FMU's mean fmi2DoStep time in microseconds."""
    n = steps_for(stop, step)
    master = Master(system, algorithm, echo=None)
    data = np.full((n + 1, 1 + len(master.columns)), np.nan)
    rows = [0]

    def keep(t, values):
        data[rows[0], 0], data[rows[0], 1:] = t, values
        rows[0] += 1

    try:
        master.initialise(stop, {**system.parameters, **(settings or {})})
        master.run(stop, step, keep)
    finally:
        if step_us is not None:
            step_us.update({name: 1e6 * fmu.step_s / max(fmu.steps, 1)
                            for name, fmu in master.fmus.items()})
        master.free()
    data = data[:rows[0]]
    return data[:, 0], {c: data[:, i + 1] for i, c in enumerate(master.columns)}, master.wall_s
