"""One FMU instance on fmpy's FMI 2.0 co-simulation API (fmpy.fmi2.FMU2Slave).

`FmuInstance` is the thin FMI layer of the harness: it loads and instantiates an FMU, finds
its variables by name, and makes the calls of the stepping loop through ctypes with value
reference and value arrays prepared once (fmpy's wrappers convert lists on every call).  A
non-OK status becomes a `CosimError` that names the FMU, the call, the simulated time and the
last error the FMU logged.

Variables of every FMI 2.0 type are taken: Real, Integer, Boolean, String and Enumeration
(which FMI 2.0 reads and writes with fmi2GetInteger / fmi2SetInteger).  The outputs a row
records are the numeric ones (`recorded_outputs`), Integer, Enumeration and Boolean as the
numbers they hold; String outputs are not recorded (`unrecorded_outputs`).

An instance makes only the calls the FMI 2.0 co-simulation state machine allows: it keeps the
state it is in (`FmuState`), so that `free` terminates only an instance that was initialised
and has not failed, frees one that returned fmi2Error without any other call, and makes no
call at all into an FMU one of whose instances returned fmi2Fatal.
"""
from ctypes import CDLL, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass
import enum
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
DISCARD, ERROR, FATAL = 2, 3, 4
RECORDED_TYPES = ("Real", "Integer", "Enumeration", "Boolean")   # numbers in a row
_EXTRACTED = {}     # FMU file -> its folder, one per process: the library is then loaded once
_FATAL = set()      # the folders of FMUs one of whose instances returned fmi2Fatal


class FmuState(enum.Enum):
    """Where an instance is in the FMI 2.0 co-simulation state machine (as far as the calls
    this harness makes can take it)."""
    INSTANTIATED = "instantiated"
    INITIALISATION = "initialisation mode"
    STEPPING = "initialised"            # slaveInitialized: stepComplete
    STEP_FAILED = "step failed"         # fmi2DoStep returned fmi2Discard
    ERROR = "error"                     # a call returned fmi2Error: fmi2FreeInstance only
    FATAL = "fatal"                     # a call returned fmi2Fatal: no call at all
    FREED = "freed"


def access_type(variable_type):
    """The FMI 2.0 type whose fmi2Get* / fmi2Set* functions reach a variable of this type:
    an Enumeration is an fmi2Integer."""
    return "Integer" if variable_type == "Enumeration" else variable_type


def recorded_outputs(md):
    """The outputs of a model description that a row records: the numeric ones, in
    model-description order."""
    return [v for v in md.modelVariables
            if v.causality == "output" and v.type in RECORDED_TYPES]


def unrecorded_outputs(md):
    """The outputs a row cannot hold (String), in model-description order."""
    return [v for v in md.modelVariables
            if v.causality == "output" and v.type not in RECORDED_TYPES]


def enumeration_items(variable):
    """{item name: value} of an Enumeration variable's declared type ({} when it has none)."""
    declared = variable.declaredType
    items = getattr(declared, "items", None) or []
    return {item.name: int(item.value) for item in items}


def typed_value(variable, value, role):
    """A parameter or start value as what the fmi2Set* call of the variable's type takes.

    Parameters
    ----------
    variable : fmpy.model_description.ScalarVariable
    value : float, int, bool or str
        A number for Real, Integer, Boolean (0 or 1) and Enumeration (an item's value, or its
        name as a string); a string for String.
    role : str
        What the error names.

    Raises
    ------
    CosimError
        For a value the variable's type cannot take.
    """
    kind = variable.type
    if kind == "String":
        if not isinstance(value, str):
            raise CosimError(f"{role}: {value!r} is not a String (give it as text)")
        return value
    if kind == "Enumeration" and isinstance(value, str):
        items = enumeration_items(variable)
        if value not in items:
            raise CosimError(f"{role}: {value!r} is not an item of "
                             f"{variable.declaredType.name}: " + ", ".join(items))
        return items[value]
    if isinstance(value, str):
        raise CosimError(f"{role}: {value!r} is not a valid {kind}")
    if kind == "Real":
        return float(value)
    if float(value) != int(value):
        raise CosimError(f"{role}: {value} is not a valid {kind}")
    if kind == "Boolean":
        if int(value) not in (0, 1):
            raise CosimError(f"{role}: {value} is not a valid Boolean (0 or 1)")
        return bool(int(value))
    number = int(value)
    items = enumeration_items(variable) if kind == "Enumeration" else {}
    if items and number not in items.values():
        raise CosimError(f"{role}: {number} is not the value of an item of "
                         f"{variable.declaredType.name}: "
                         + ", ".join(f"{n} = {v}" for n, v in items.items()))
    return number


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
    """One FMU instantiated through fmpy, its variables by name, FMI calls that name it.

    ``outputs`` are the outputs a row records (`recorded_outputs`); ``record_into`` gives
    each its place in the master's row, where `read_outputs` reads them: Reals straight from
    fmi2GetReal, Integers, Enumerations and Booleans through a buffer of their type.
    """

    def __init__(self, name, path, log, echo=sys.stderr):
        self.name, self.path, self.log = name, path, log
        self.step_s, self.steps = 0.0, 0      # wall time in fmi2DoStep, and its count
        self.md = read_description(name, path)
        if self.md.coSimulation is None:
            raise CosimError(f"FMU {name} ({path}): not a co-simulation FMU")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.outputs = recorded_outputs(self.md)
        self.unrecorded = unrecorded_outputs(self.md)
        self.output_vrs = [v.valueReference for v in self.outputs]
        # where each recorded output is in this FMU's part of the row, by name (value
        # references are unique per type only)
        self.position = {v.name: i for i, v in enumerate(self.outputs)}
        self.all_real = all(v.type == "Real" for v in self.outputs)
        # outputs that depend on an input without delay make the outputs stale when an
        # input is set; without any, only a step does
        self.feedthrough = any(self.direct_inputs(v.name)
                               for v in self.outputs + self.unrecorded)
        # bumped by each step / by each step and, when outputs depend on inputs, each input set
        self.version = self.changes = 0
        self.io_s = 0.0                             # wall time in fmi2Get/Set* of the loop
        self._read_at = None
        self.state = None
        self.unzipdir = extract_once(path)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self._echo = echo
        self._callbacks = self._make_callbacks()
        self.time = 0.0
        self.call("fmi2Instantiate", self.slave.instantiate, callbacks=self._callbacks,
                  loggingOn=True)
        self.state = FmuState.INSTANTIATED
        # the loop's functions without argument types: ctypes then passes the ctypes objects
        # it is given as they are, where converting each argument to its declared type costs
        # more than the call (fmpy's own function objects keep theirs)
        dll = CDLL(self.slave.dll._name, handle=self.slave.dll._handle)
        self._do_step, self._get, self._set = dll.fmi2DoStep, dll.fmi2GetReal, dll.fmi2SetReal
        self._getters = {"Real": dll.fmi2GetReal, "Integer": dll.fmi2GetInteger,
                         "Boolean": dll.fmi2GetBoolean, "String": dll.fmi2GetString}
        self._setters = {"Real": dll.fmi2SetReal, "Integer": dll.fmi2SetInteger,
                         "Boolean": dll.fmi2SetBoolean, "String": dll.fmi2SetString}
        self._component, self._true = c_void_p(self.slave.component), c_int(1)
        self._outputs_refs = value_refs(self.output_vrs)
        # its outputs in the master's row, as ctypes doubles (record_into); until a row is
        # given, into an array of its own, so that a read never writes through NULL
        self.recorded = (c_double * len(self.outputs))()
        self._reads = self._typed_reads()

    def _typed_reads(self):
        """[(FMI type, value references, buffer, positions in the row)] of the outputs that
        are not Real (None when all are: they are read straight into the row)."""
        if self.all_real:
            return None
        reads = []
        for kind in ("Real", "Integer", "Boolean"):
            group = [v for v in self.outputs if access_type(v.type) == kind]
            if group:
                buffer = (c_double if kind == "Real" else c_int) * len(group)
                reads.append((kind, value_refs([v.valueReference for v in group]), buffer(),
                              [self.position[v.name] for v in group]))
        return reads

    # --- the stepping loop's calls: prepared arrays, status checked here -----------------
    def record_into(self, row, offset):
        """Outputs are read into row[offset:offset + len(outputs)] (a numpy array)."""
        self.recorded = (c_double * len(self.outputs)).from_address(row.ctypes.data + 8 * offset)

    def outputs_read(self):
        """Whether the recorded row holds this FMU's outputs as they are now."""
        return self._read_at == self.changes

    def read_outputs(self):
        """Read every recorded output into the row, unless it holds them already."""
        if self.outputs_read():
            return
        if self._reads is None:
            start = time.perf_counter()
            status = self._get(self._component, *self._outputs_refs, self.recorded)
            self.io_s += time.perf_counter() - start
            if status > 1:
                self.failed("fmi2GetReal", status)
        else:
            for kind, refs, buffer, positions in self._reads:
                self.get_values(kind, refs, buffer)
                for value, k in zip(buffer, positions):
                    self.recorded[k] = value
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

    def get_values(self, kind, refs, values):
        """fmi2Get<kind> of refs (from value_refs) into values, a ctypes array of the type
        (c_double for Real, c_int for Integer and Boolean, c_char_p for String)."""
        start = time.perf_counter()
        status = self._getters[kind](self._component, *refs, values)
        self.io_s += time.perf_counter() - start
        if status > 1:
            self.failed(f"fmi2Get{kind}", status)

    def set_values(self, kind, refs, values):
        """fmi2Set<kind> of refs (from value_refs) from values (as get_values takes them)."""
        start = time.perf_counter()
        status = self._setters[kind](self._component, *refs, values)
        self.io_s += time.perf_counter() - start
        if status > 1:
            self.failed(f"fmi2Set{kind}", status)
        if self.feedthrough:
            self.changes += 1

    def failed(self, what, status):
        """Note the state a non-OK status leaves the instance in, and raise its CosimError
        (what call() raises for fmpy's calls)."""
        if status == FATAL:
            self.state = FmuState.FATAL
            _FATAL.add(self.unzipdir)
        elif status == ERROR:
            self.state = FmuState.ERROR
        elif status == DISCARD and what == "fmi2DoStep":
            self.state = FmuState.STEP_FAILED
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

    # --- initialisation: the calls from instantiated to stepping ---------------------------
    def setup_experiment(self, start, stop):
        """fmi2SetupExperiment (instantiated only)."""
        self._expect(FmuState.INSTANTIATED, "fmi2SetupExperiment")
        self.call("fmi2SetupExperiment", self.slave.setupExperiment, startTime=start,
                  stopTime=stop)

    def enter_initialisation(self):
        """fmi2EnterInitializationMode: from instantiated to initialisation mode."""
        self._expect(FmuState.INSTANTIATED, "fmi2EnterInitializationMode")
        self.call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        self.state = FmuState.INITIALISATION

    def exit_initialisation(self):
        """fmi2ExitInitializationMode: from initialisation mode to stepping."""
        self._expect(FmuState.INITIALISATION, "fmi2ExitInitializationMode")
        self.call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)
        self.state = FmuState.STEPPING

    def _expect(self, state, what):
        """CosimError unless the instance is in `state` (a harness error, never an FMU's)."""
        if self.state != state:
            raise CosimError(f"FMU {self.name}: {what} is not allowed in state "
                             f"{self.state.value if self.state else 'none'}")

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
        """Set a parameter or input by name with the fmi2Set* call of its type (value as
        `typed_value` takes it)."""
        role = f"setting {self.name}.{var}"
        v = self.variable(var, ("parameter", "input"), role)
        if v.variability == "constant":
            raise CosimError(f"{role}: it is a constant")
        typed = typed_value(v, value, role)
        setter = {"Real": self.slave.setReal, "Integer": self.slave.setInteger,
                  "Boolean": self.slave.setBoolean,
                  "String": self.slave.setString}[access_type(v.type)]
        self.call(f"fmi2Set{access_type(v.type)}({var})", setter, [v.valueReference], [typed])

    def fatal(self):
        """Whether this instance, or another instance of its FMU, returned fmi2Fatal: FMI 2.0
        then allows no further call into the FMU's instances, not even fmi2FreeInstance."""
        return self.state == FmuState.FATAL or self.unzipdir in _FATAL

    def free(self):
        """End the instance with the calls its state allows: fmi2Terminate when it was
        initialised and has not failed (or only discarded a step), then fmi2FreeInstance;
        after fmi2Error fmi2FreeInstance only; after fmi2Fatal nothing.  The library stays
        loaded."""
        if self.state in (None, FmuState.FREED):
            return
        if self.state in (FmuState.STEPPING, FmuState.STEP_FAILED) and not self.fatal():
            try:
                self.call("fmi2Terminate", self.slave.terminate)
            except CosimError:      # its state says what is allowed next
                pass
        if not self.fatal():
            # fmi2FreeInstance only: fmpy's freeInstance would also dlclose the library, and
            # unloading and reloading pythonfmu's native layer has aborted hosts
            # (docs/fmi-notes.md)
            self.slave.fmi2FreeInstance(self.slave.component)
        self.state = FmuState.FREED
