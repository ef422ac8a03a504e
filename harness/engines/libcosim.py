"""The libcosim engine: the same system co-simulated by the Open Simulation Platform's
libcosim (through libcosimpy), with its fixed-step algorithm, behind the engine interface
(harness/engines/__init__.py).

    engine = LibcosimEngine(system, stop, step)
    engine.initialise(settings); engine.run(on_row, progress, should_stop); engine.free()

Whatever the system was read from (a TOML config or an .ssp), libcosim gets it as an SSP
package written by harness/core/ssp.py, loaded by libcosim's own SSP loader: that is also the
package `--export-ssp` writes, so every libcosim run opens our SSP format without help.
libcosim applies the package's parameter values itself; they and the settings (--set) are
then given to it as initial values too, so a setting overrides the package as under our
masters.

Coupling (libcosim's fixed_step_algorithm): at every communication point every FMU steps
from t with the inputs that hold the outputs of t (on a thread pool; one worker thread, see
harness/core/ssp.py), then every connection is transferred once.  That is a Jacobi scheme with no
further delay: the plant steps with u(t), the controller with x(t), as under our
`--master jacobi`, whose trajectories it repeats to rounding (it passes doStep a time made
from integer nanoseconds).  Before the first step it transfers every connection in
initialisation mode and after it, so the controller starts from the plant's x(0).

It reads an FMU's outputs only after its doStep, in no feedthrough order: an FMU whose output
follows its input at once (Sensor.fmu, Actuator.fmu) passes the value on one step late, a
delay our masters do not add (they propagate through such FMUs within the step).  The paper's
loop has none (the controller's u does not feed through from x); with the sensor and actuator
of harness/configs/sensor_actuator.toml the loop gets 2 ms of delay and stops tracking (late
|x3e| up to 6.4 between 10 and 12 s), as the robustness table predicts for a delayed
measurement.

What it records differs too: its observer samples an FMU's outputs when the FMU's step ends,
before the transfer.  An output with direct feedthrough from an input (the controller's
e_i = x_i - x_id, s, psi) is therefore recorded with the input of the previous point, x(t - h),
where our masters set x(t) first.  results.csv holds what libcosim recorded.  The true
tracking error (harness/core/tracking.py) pairs states, which it observes at the same
instant; the measured e_i it recorded are reported beside it in metrics.json.

Rows come from a time-series observer of every Real, Integer and Enumeration output, read
after each batch of steps; the row of t = 0 is its sample at initialisation.  libcosim's
time-series observer keeps no Boolean: a system with Boolean outputs steps one step per call
and reads them from a last-value observer after each step, and its row of t = 0, which no
observer of libcosim's gives, holds NaN for them.  String outputs are not recorded, as under
every engine.  libcosim ignores FMI 2.0 Enumeration variables: it gets copies of such FMUs
that declare them Integer (harness/core/ssp.py), so they are connected, set and recorded as
the Integers FMI 2.0 reads and writes them as.

libcosim runs in a child process of its own (a fresh Python, `serve`), driven batch by batch
through a multiprocessing connection on a socket pair: an abort inside libcosim (its SSP
reader, or an assertion, ends its process with SIGABRT) or a crash of an FMU under it ends
that child, and this process reports it as a CosimError naming what was going on, with the
last lines libcosim wrote on stderr (which the child writes to a file that is copied to ours
as it grows).  The child is started as `python -c`, not by multiprocessing's spawn, so that
it never imports the caller's main module (a script without a `__main__` guard would start
itself again).  The child also destroys its
execution at its end, so the FMUs' libraries are never unloaded in a process that goes on.
wall_s covers the calls that step the execution and read the samples, in the child, not the
passing of rows between the processes or their writing.
"""
import contextlib
import ctypes
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from harness.core.errors import CosimError
from harness.core.experiment import steps_for
from harness.core.extras import requires
from harness.core.fmu import access_type, read_description, recorded_outputs, typed_value, \
    unrecorded_outputs
from harness.core.ssp import export_ssp

ALGORITHM = "libcosim-fixed-step"
BATCH = 100             # steps per execution.step() call: rows and Ctrl-C come between them
STDERR_NAME = "libcosim-stderr.log"
READY_TIMEOUT_S = 600   # loading a system: extracting and instantiating every FMU
HARNESS_ROOT = Path(__file__).resolve().parents[2]      # the folder that holds harness/
CHILD = "import sys; from harness.engines.libcosim import serve; serve(int(sys.argv[1]))"


def samples_function(kind):
    """libcosimc's cosim_observer_slave_get_<kind>_samples (kind "real" or "integer"), as a
    ctypes function of our own."""
    with requires("engines", "the libcosim engine"):
        from libcosimpy._internal import libcosimc

    function = libcosimc()[f"cosim_observer_slave_get_{kind}_samples"]
    value = ctypes.c_double if kind == "real" else ctypes.c_int
    function.restype = ctypes.c_int64
    function.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
                         ctypes.c_size_t, ctypes.POINTER(value),
                         ctypes.POINTER(ctypes.c_int64), ctypes.POINTER(ctypes.c_int64)]
    return function


def libcosim():
    """libcosimpy's modules, imported on first use (of the extra [engines])."""
    with requires("engines", "the libcosim engine"):
        from libcosimpy import CosimEnums, CosimLogging
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy._internal import get_last_error_message

    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)
    return CosimExecution, CosimObserver, CosimEnums, get_last_error_message


@contextlib.contextmanager
def private_tmpdir(folder):
    """libcosim extracts every FMU into a folder of the temporary directory and removes it
    only when the execution is destroyed: point TMPDIR at a folder of our own for as long as
    it extracts, so that free() can remove what it left."""
    before = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = str(folder)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = before


@dataclass(frozen=True)
class Column:
    """One recorded output as libcosim observes it: its FMU, value reference and the
    observer that samples it ("real", "integer" series, or "boolean" last values)."""
    fmu: str
    reference: int
    kind: str


def observed_as(variable):
    """How libcosim observes a recorded output of this model variable."""
    return {"Real": "real", "Integer": "integer", "Boolean": "boolean"}[access_type(variable.type)]


class Execution:
    """libcosim's execution of an SSP package and its observers: what the child process runs.

    Parameters
    ----------
    ssp : str
        The package (written by export_ssp(..., integer_enumerations=True)).
    columns : list of Column
        The outputs a row records, in its order.
    fmus : list of str
        The system's FMU instance names, to say whose step failed.
    """

    def __init__(self, ssp, columns, fmus):
        execution_cls, observer_cls, enums, last_error = libcosim()
        self.last_error, self.columns, self.fmus = last_error, columns, fmus
        try:
            self.execution = execution_cls.from_ssp_file(ssp)
        except AssertionError:
            raise CosimError(f"libcosim could not load the system: {last_error()}") from None
        self.index = {name: self.execution.slave_index_from_instance_name(name)
                      for name in fmus}
        self.read = {kind: samples_function(kind) for kind in ("real", "integer")}
        # a bounded buffer: it holds the batches not read yet, and reading stays cheap
        self.observer = observer_cls.create_time_series(buffer_size=10 * BATCH)
        self.execution.add_observer(self.observer)
        types = {"real": enums.CosimVariableType.REAL, "integer": enums.CosimVariableType.INTEGER}
        self.booleans = [c for c in columns if c.kind == "boolean"]
        for c in columns:
            if c.kind in types:
                self.observer.start_time_series(self.index[c.fmu], c.reference, types[c.kind])
        self.last_values = None
        if self.booleans:
            self.last_values = observer_cls.create_last_value()
            self.execution.add_observer(self.last_values)
        self.batch = 1 if self.booleans else BATCH
        self.done = 0           # steps completed
        self.next_row = 0       # the step number of the first row not passed on yet
        self.wall_s = 0.0

    def initial_values(self, settings):
        """settings [(fmu, value reference, FMI type, value)] as libcosim initial values."""
        setters = {"Real": self.execution.real_initial_value,
                   "Integer": self.execution.integer_initial_value,
                   "Boolean": self.execution.boolean_initial_value,
                   "String": self.execution.string_initial_value}
        for fmu, reference, kind, value in settings:
            if not setters[kind](self.index[fmu], reference, value):
                raise CosimError(f"setting {fmu} value reference {reference}: libcosim "
                                 f"refused it: {self.last_error()}")

    def step(self, n):
        """Up to `n` steps (in batches of self.batch): (rows [(step number, values)], the
        CosimError message of a failed step or None)."""
        start = time.perf_counter()
        rows, failure = [], None
        try:
            while n > 0 and failure is None:
                batch = min(self.batch, n)
                ok = self.execution.step(batch)
                # after a failed step the observer holds the steps completed before it
                rows += self._samples(self.next_row, self.done + batch)
                self.next_row = rows[-1][0] + 1 if rows else self.next_row
                if ok:
                    self.done += batch
                    n -= batch
                else:
                    failure = self._step_error()
        finally:
            self.wall_s += time.perf_counter() - start
        return rows, failure

    def _samples(self, first, last):
        """[(step number, [every column's value]), ...] for the steps first..last that the
        observer holds, matched by the step numbers it returns."""
        if last < first:
            return []
        series, steps = [], None
        for c in self.columns:
            if c.kind == "boolean":
                series.append(None)
                continue
            numbers, values = self.read_samples(c, first, last - first + 1)
            series.append(dict(zip(numbers, values)))
            steps = set(numbers) if steps is None else steps & set(numbers)
        if steps is None:       # Booleans only: the steps done
            steps = set(range(first, last + 1))
        booleans = self._booleans()
        ordered = sorted(k for k in steps if k >= first)
        # only a gapless run of steps from `first`: a later read fills what is missing
        rows = []
        for k in ordered:
            if k != first + len(rows):
                break
            rows.append((k, [column[k] if column is not None else
                             booleans.get((c.fmu, c.reference), math.nan) if k == last else
                             math.nan for c, column in zip(self.columns, series)]))
        return rows

    def _booleans(self):
        """{(fmu, value reference): 1.0 or 0.0} of the Boolean outputs as the last step left
        them ({} without any)."""
        out = {}
        for fmu in {c.fmu for c in self.booleans}:
            refs = [c.reference for c in self.booleans if c.fmu == fmu]
            values = self.last_values.last_boolean_values(self.index[fmu], refs)
            out.update({(fmu, r): float(bool(v)) for r, v in zip(refs, values)})
        return out

    def read_samples(self, column, first, count):
        """(step numbers, values) of one Real or Integer variable from step `first` on, at
        most `count`, from libcosimc directly: libcosimpy 0.0.6 counts the samples it got by
        the step numbers that are not 0, so it drops the sample of step 0."""
        values = ((ctypes.c_double if column.kind == "real" else ctypes.c_int) * count)()
        numbers = (ctypes.c_int64 * count)()
        times = (ctypes.c_int64 * count)()
        got = self.read[column.kind](self.observer.ptr(), self.index[column.fmu],
                                     column.reference, first, count, values, numbers, times)
        if got < 0:
            raise CosimError(f"libcosim's observer gave no samples: {self.last_error()}")
        return numbers[:got], [float(v) for v in values[:got]]

    def _step_error(self):
        """The message of a CosimError naming the FMU whose step failed (libcosim says 'name:
        reason') and the time the step started from."""
        message = " ".join(self.last_error().split())
        t = self.execution.status().current_time * 1e-9
        failed = [name for name in self.fmus if f"{name}: " in message]
        who = (f"FMU {' and '.join(sorted(failed, key=message.index))}" if failed
               else "libcosim")
        return (f"{who}: fmi2DoStep did not complete at t = {t:.6g} s (libcosim: {message}; "
                "what the FMU logged, if anything, is in libcosim's log above)")


def die_with_parent():
    """End this (child) process when its parent dies."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)      # PR_SET_PDEATHSIG


def serve(fd):
    """The child process, on the connection of file descriptor `fd`: take (folder, ssp,
    columns, fmus), load the execution, then answer the parent's requests (("initialise",
    settings), ("step", n), ("close",)) with ("ok", result) or ("error", message), until it
    closes the connection or says close."""
    die_with_parent()
    connection = Connection(fd)
    folder, ssp, columns, fmus = connection.recv()
    os.environ["TMPDIR"] = str(folder)  # libcosim extracts the FMUs there
    try:
        execution = Execution(ssp, columns, fmus)
    except CosimError as exc:
        connection.send(("error", str(exc)))
        return
    connection.send(("ok", None))
    while True:
        try:
            kind, *args = connection.recv()
        except EOFError:
            return
        if kind == "close":
            connection.send(("ok", None))
            # libcosim destroys the execution, and with it the FMUs, when the process ends
            return
        try:
            if kind == "initialise":
                result = execution.initial_values(*args)
            else:
                rows, failure = execution.step(*args)
                result = (rows, failure, execution.wall_s)
        except CosimError as exc:
            connection.send(("error", str(exc)))
        else:
            connection.send(("ok", result))


class LibcosimEngine:
    """libcosim's fixed-step execution of a system, in a child process (the interface of
    harness/engines/__init__.py)."""
    name = "libcosim"
    algorithm = ALGORITHM

    def __init__(self, system, stop, step):
        steps_for(stop, step)
        self.system, self.stop, self.step_size = system, stop, step
        self.wall_s, self.interrupted = 0.0, False
        self.info = {}
        self.variables, self.outputs, self.not_recorded = {}, [], []
        for name, path in system.fmus.items():
            md = read_description(name, path)
            self.variables[name] = {v.name: v for v in md.modelVariables}
            self.outputs += [(name, v) for v in recorded_outputs(md)]
            self.not_recorded += [f"{name}.{v.name}" for v in unrecorded_outputs(md)]
        self.columns = [f"{name}.{v.name}" for name, v in self.outputs]
        if self.not_recorded:
            self.info["not_recorded"] = self.not_recorded
        if abs(round(step * 1e9) - step * 1e9) > 1e-6 * step * 1e9:
            raise CosimError(f"step {step} s is not a whole number of nanoseconds (libcosim's "
                             "time unit)")
        self.tmp = Path(tempfile.mkdtemp(prefix="t3nwr-libcosim-"))
        self.process = self.connection = None
        self._stderr_at = 0
        try:
            ssp = export_ssp(system, {}, self.tmp / "system.ssp", stop, step,
                             integer_enumerations=True)
            self._start(ssp)
        except BaseException:
            self.free()
            raise

    def _start(self, ssp):
        """Start the child process on the package and wait until it has loaded it."""
        ours, theirs = socket.socketpair()
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [str(HARNESS_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
        with open(self.tmp / STDERR_NAME, "wb") as stderr, theirs:
            # its own session: Ctrl-C reaches this process, which then stops stepping
            self.process = subprocess.Popen(
                [sys.executable, "-c", CHILD, str(theirs.fileno())], pass_fds=[theirs.fileno()],
                stdin=subprocess.DEVNULL, stdout=stderr, stderr=stderr, env=env,
                start_new_session=True)
        self.connection = Connection(ours.detach())
        columns = [Column(name, v.valueReference, observed_as(v)) for name, v in self.outputs]
        self._ask((str(self.tmp), str(ssp), columns, list(self.system.fmus)),
                  "loading the system", timeout=READY_TIMEOUT_S)

    def _ask(self, request, doing, timeout=None):
        """Send a request to the child (None: only wait for its answer) and return its
        result; CosimError when it answers with one or ends its process."""
        try:
            if request is not None:
                self.connection.send(request)
            if timeout is not None and not self.connection.poll(timeout):
                raise CosimError(f"libcosim did not answer within {timeout} s while {doing}")
            status, result = self.connection.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError):
            raise self._ended(doing) from None
        finally:
            self._copy_stderr()
        if status == "error":
            raise CosimError(result)
        return result

    def _ended(self, doing):
        """The CosimError of a child process that ended while `doing`."""
        try:
            code = self.process.wait(5)
        except subprocess.TimeoutExpired:
            code = None
        how = (f"signal {signal.Signals(-code).name}" if code is not None and code < 0
               else f"exit code {code}")
        said = self._stderr_lines()[-3:]
        return CosimError(f"libcosim ended its process ({how}) while {doing}"
                          + (": " + " | ".join(said) if said else ""))

    def _stderr_lines(self):
        """The lines libcosim's process wrote on its stderr."""
        path = self.tmp / STDERR_NAME
        if not path.exists():
            return []
        return [line for line in path.read_text(errors="replace").splitlines() if line.strip()]

    def _copy_stderr(self):
        """Copy what libcosim's process wrote on stderr since the last call to ours."""
        path = self.tmp / STDERR_NAME
        if not path.exists():
            return
        with open(path, "rb") as f:
            f.seek(self._stderr_at)
            data = f.read()
        self._stderr_at += len(data)
        if data:
            sys.stderr.write(data.decode(errors="replace"))
            sys.stderr.flush()

    def variable(self, fmu, var, causalities, role):
        """The model variable fmu.var, checked to have one of `causalities`."""
        if fmu not in self.variables:
            raise CosimError(f"{role}: no FMU {fmu!r}; the system has "
                             f"{', '.join(self.variables)}")
        v = self.variables[fmu].get(var)
        if v is None or v.causality not in causalities:
            usable = sorted(n for n, x in self.variables[fmu].items()
                            if x.causality in causalities)
            raise CosimError(f"{role}: FMU {fmu} has no {' or '.join(causalities)} {var!r}; "
                             f"its {' and '.join(c + 's' for c in causalities)} are "
                             + ", ".join(usable))
        return v

    def initialise(self, settings):
        """The system's parameters and `settings` ({(fmu, var): value}) as libcosim initial
        values, which it sets before initialisation mode (an Enumeration as its Integer)."""
        settings = {**self.system.parameters, **settings}
        values = []
        for (fmu, var), value in settings.items():
            role = f"setting {fmu}.{var}"
            v = self.variable(fmu, var, ("parameter", "input"), role)
            values.append((fmu, v.valueReference, access_type(v.type),
                           typed_value(v, value, role)))
        self._ask(("initialise", values), "setting the initial values")

    def run(self, on_row, progress=None, should_stop=None):
        """Step from 0 to stop in batches; on_row(t, values) gets every communication point.
        A failed step raises CosimError after the rows up to the last completed step."""
        step = self.step_size
        n = steps_for(self.stop, step)
        done = 0
        while done < n:
            if should_stop is not None and should_stop():
                self.interrupted = True
                break
            batch = min(BATCH, n - done)
            rows, failure, self.wall_s = self._ask(
                ("step", batch), f"stepping from t = {done * step:.6g} s")
            for k, values in rows:
                on_row(k * step, values)
            if failure is not None:
                raise CosimError(failure)
            done += batch
            if progress is not None:
                progress(done, n)
        return self.wall_s

    def free(self):
        """End the child process (libcosim destroys the execution and the FMUs with it) and
        remove the FMUs it extracted."""
        if self.process is not None and self.process.poll() is None:
            try:
                self._ask(("close",), "closing", timeout=30)
                self.process.wait(30)
            except (CosimError, subprocess.TimeoutExpired):
                self.process.kill()
                self.process.wait()
        if self.connection is not None:
            self.connection.close()
        self.process = self.connection = None
        shutil.rmtree(self.tmp, ignore_errors=True)
