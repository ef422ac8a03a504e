"""One FMU instance on fmpy's FMI 2.0 co-simulation API (fmpy.fmi2.FMU2Slave).

`FmuInstance` is the thin FMI layer of the harness: it loads and instantiates an FMU, finds
its variables by name, and makes the calls of the stepping loop through ctypes with value
reference and value arrays prepared once (fmpy's wrappers convert lists on every call).  A
non-OK status becomes a `CosimError` that names the FMU, the call, the simulated time and the
last error the FMU logged.
"""
from ctypes import CDLL, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass
import atexit
import shutil
import sys
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from harness.core.errors import CosimError

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
_EXTRACTED = {}     # FMU file -> its folder, one per process: the library is then loaded once


def extract_once(path):
    """The folder an FMU file is extracted to, extracting it on the first call only."""
    key = str(Path(path).resolve())
    if key not in _EXTRACTED:
        if not _EXTRACTED:
            atexit.register(remove_extracted)
        _EXTRACTED[key] = extract(key)
    return _EXTRACTED[key]


def remove_extracted():
    """Remove the folders this process extracted FMUs into.  A library loaded from one stays
    mapped (Linux keeps a removed file's pages), so this runs at the very end of a process,
    at interpreter exit."""
    for folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _EXTRACTED.clear()


def value_refs(vrs):
    """(value references, their count) as the ctypes objects FMI's get and set functions take."""
    return (c_uint * len(vrs))(*vrs), c_size_t(len(vrs))


def read_description(name, path):
    """The model description of an FMU file; CosimError naming it when it is not an FMU."""
    try:
        return read_model_description(str(path))
    except Exception as exc:        # noqa: BLE001 -- fmpy raises many kinds here
        raise CosimError(f"FMU {name} ({path}) is not a valid FMU: {exc}") from None


@dataclass
class LogRecord:
    """One message an FMU logged: its instance name, status, category and text."""
    instance: str
    status: str
    category: str
    message: str


class FmuInstance:
    """One FMU instantiated through fmpy, its variables by name, FMI calls that name it."""

    def __init__(self, name, path, log, echo=sys.stderr):
        self.name, self.path, self.log = name, path, log
        self.step_s, self.steps = 0.0, 0      # wall time in fmi2DoStep, and its count
        self.md = read_description(name, path)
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
        # its outputs in the master's row, as ctypes doubles (record_into); until a row is
        # given, into an array of its own, so that a read never writes through NULL
        self.recorded = (c_double * len(self.outputs))()

    # --- the stepping loop's calls: prepared arrays, status checked here -----------------
    def record_into(self, row, offset):
        """Outputs are read into row[offset:offset + len(outputs)] (a numpy array)."""
        self.recorded = (c_double * len(self.outputs)).from_address(row.ctypes.data + 8 * offset)

    def outputs_read(self):
        """Whether the recorded row holds this FMU's outputs as they are now."""
        return self._read_at == self.changes

    def read_outputs(self):
        """Read every Real output into the recorded row, unless it holds them already."""
        if self.outputs_read():
            return
        start = time.perf_counter()
        status = self._get(self._component, *self._outputs_refs, self.recorded)
        self.io_s += time.perf_counter() - start
        if status > 1:
            self.failed("fmi2GetReal", status)
        self._read_at = self.changes

    def do_step(self, t, h):
        """fmi2DoStep from t over h, timed; a non-OK status raises CosimError."""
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
        """Set the Reals of refs (from value_refs) from values (ctypes doubles)."""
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
        from fmpy.logging import addLoggerProxy  # noqa: PLC0415 -- fmpy's optional module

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
        """fmi2Terminate (when it can) and fmi2FreeInstance; the library stays loaded."""
        try:
            self.slave.terminate()
        except Exception:       # noqa: BLE001 -- a failed instance may refuse; free it anyway
            pass
        # fmi2FreeInstance only: fmpy's freeInstance would also dlclose the library, and
        # unloading and reloading pythonfmu's native layer has aborted hosts (docs/fmi-notes.md)
        self.slave.fmi2FreeInstance(self.slave.component)


