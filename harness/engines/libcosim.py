"""The libcosim engine: the same system co-simulated by the Open Simulation Platform's
libcosim (through libcosimpy), with its fixed-step algorithm, behind the engine interface
(harness/engines/__init__.py).

    engine = LibcosimEngine(system, stop, step)
    engine.initialise(settings); engine.run(on_row, progress, should_stop)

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

Rows come from a time-series observer of every output, read after each batch of steps; the
row of t = 0 is its sample at initialisation.  wall_s covers the calls that step the
execution and read the samples, not the writing of the rows.
"""
import contextlib
import ctypes
import os
import shutil
import tempfile
import time
from pathlib import Path

from harness.core.errors import CosimError
from harness.core.experiment import steps_for
from harness.core.extras import requires
from harness.core.fmu import read_description
from harness.core.ssp import export_ssp

ALGORITHM = "libcosim-fixed-step"
BATCH = 100             # steps per execution.step() call: rows and Ctrl-C come between them
_KEPT = []              # executions are never destroyed, see free()


def samples_function():
    """libcosimc's cosim_observer_slave_get_real_samples, as a ctypes function of our own."""
    with requires("engines", "the libcosim engine"):
        from libcosimpy._internal import libcosimc

    function = libcosimc()["cosim_observer_slave_get_real_samples"]
    function.restype = ctypes.c_int64
    function.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
                         ctypes.c_size_t, ctypes.POINTER(ctypes.c_double),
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
    only when the execution is destroyed, which ours never is: point TMPDIR at a folder of
    our own for as long as it extracts, so that free() can remove what it left."""
    before = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = str(folder)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = before


class LibcosimEngine:
    """libcosim's fixed-step execution of a system (the interface of
    harness/engines/__init__.py)."""
    name = "libcosim"
    algorithm = ALGORITHM

    def __init__(self, system, stop, step):
        steps_for(stop, step)
        execution_cls, observer_cls, enums, last_error = libcosim()
        self.last_error = last_error
        self.system, self.stop, self.step_size = system, stop, step
        self.wall_s, self.interrupted = 0.0, False
        self.info = {}
        self.variables = {}
        for name, path in system.fmus.items():
            md = read_description(name, path)
            self.variables[name] = {v.name: v for v in md.modelVariables}
        self.outputs = [(name, v) for name, vs in self.variables.items()
                        for v in vs.values() if v.causality == "output"]
        self.columns = [f"{name}.{v.name}" for name, v in self.outputs]
        if abs(round(step * 1e9) - step * 1e9) > 1e-6 * step * 1e9:
            raise CosimError(f"step {step} s is not a whole number of nanoseconds (libcosim's "
                             "time unit)")
        self.tmp = Path(tempfile.mkdtemp(prefix="t3nwr-libcosim-"))
        try:
            ssp = export_ssp(system, {}, self.tmp / "system.ssp", stop, step)
            with private_tmpdir(self.tmp):
                self.execution = execution_cls.from_ssp_file(str(ssp))
        except AssertionError:
            self.free()
            raise CosimError(f"libcosim could not load the system: {last_error()}") from None
        except Exception:
            self.free()
            raise
        _KEPT.append(self.execution)
        self.index = {name: self.execution.slave_index_from_instance_name(name)
                      for name in system.fmus}
        self._get_real_samples = samples_function()
        # a bounded buffer: it holds the batches not read yet, and reading stays cheap
        self.observer = observer_cls.create_time_series(buffer_size=10 * BATCH)
        self.execution.add_observer(self.observer)
        for name, v in self.outputs:
            self.observer.start_time_series(self.index[name], v.valueReference,
                                            enums.CosimVariableType.REAL)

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
        values, which it sets before initialisation mode."""
        settings = {**self.system.parameters, **settings}
        setters = {"Real": (self.execution.real_initial_value, float),
                   "Integer": (self.execution.integer_initial_value, int),
                   "Boolean": (self.execution.boolean_initial_value, bool)}
        for (fmu, var), value in settings.items():
            v = self.variable(fmu, var, ("parameter", "input"), f"setting {fmu}.{var}")
            if v.type not in setters:
                raise CosimError(f"setting {fmu}.{var}: type {v.type} is not supported")
            setter, kind = setters[v.type]
            if kind is not float and float(value) != int(value):
                raise CosimError(f"setting {fmu}.{var}: {value} is not a valid {v.type}")
            if not setter(self.index[fmu], v.valueReference, kind(value)):
                raise CosimError(f"setting {fmu}.{var}: libcosim refused it: "
                                 f"{self.last_error()}")

    def run(self, on_row, progress=None, should_stop=None):
        """Step from 0 to stop in batches; on_row(t, values) gets every communication point.
        A failed step raises CosimError after the rows up to the last completed step."""
        step = self.step_size
        n = steps_for(self.stop, step)
        io_s, start = 0.0, time.perf_counter()
        next_row = 0            # the step number of the first row not passed on yet
        try:
            done = 0
            while done < n:
                if should_stop is not None and should_stop():
                    self.interrupted = True
                    break
                batch = min(BATCH, n - done)
                ok = self.execution.step(batch)
                # after a failed step the observer holds the steps completed before it
                rows = self._samples(next_row, done + batch)
                if ok:
                    done += batch
                t_io = time.perf_counter()
                for k, values in rows:
                    on_row(k * step, values)
                next_row += len(rows)
                if progress is not None:
                    progress(done, n)
                io_s += time.perf_counter() - t_io
                if not ok:
                    raise self._step_error()
        finally:
            self.wall_s = time.perf_counter() - start - io_s
        return self.wall_s

    def _samples(self, first, last):
        """[(step number, [every output's value]), ...] for the steps first..last that the
        observer holds, matched by the step numbers it returns."""
        if last < first:
            return []
        columns, steps = [], None
        for name, v in self.outputs:
            numbers, values = self.read_samples(self.index[name], v.valueReference, first,
                                                last - first + 1)
            columns.append(dict(zip(numbers, values)))
            steps = set(numbers) if steps is None else steps & set(numbers)
        ordered = sorted(k for k in steps or () if k >= first)
        # only a gapless run of steps from `first`: a later read fills what is missing
        rows = []
        for k in ordered:
            if k != first + len(rows):
                break
            rows.append((k, [column[k] for column in columns]))
        return rows

    def read_samples(self, slave, reference, first, count):
        """(step numbers, values) of one Real variable from step `first` on, at most `count`,
        from libcosimc directly: libcosimpy 0.0.6 counts the samples it got by the step
        numbers that are not 0, so it drops the sample of step 0."""
        values = (ctypes.c_double * count)()
        numbers = (ctypes.c_int64 * count)()
        times = (ctypes.c_int64 * count)()
        got = self._get_real_samples(self.observer.ptr(), slave, reference, first, count,
                                     values, numbers, times)
        if got < 0:
            raise CosimError(f"libcosim's observer gave no samples: {self.last_error()}")
        return numbers[:got], values[:got]

    def _step_error(self):
        """A CosimError naming the FMU whose step failed (libcosim says 'name: reason') and
        the time the step started from."""
        message = " ".join(self.last_error().split())
        t = self.execution.status().current_time * 1e-9
        failed = [name for name in self.system.fmus if f"{name}: " in message]
        who = (f"FMU {' and '.join(sorted(failed, key=message.index))}" if failed
               else "libcosim")
        return CosimError(f"{who}: fmi2DoStep did not complete at t = {t:.6g} s (libcosim: "
                          f"{message}; what the FMU logged, if anything, is in libcosim's log "
                          "above)")

    def free(self):
        """Remove the FMUs libcosim extracted.  The execution itself is kept until the
        process ends: destroying it unloads the FMUs' libraries, and pythonfmu 0.7's native
        layer does not survive being unloaded in a running host (docs/fmi-notes.md)."""
        shutil.rmtree(self.tmp, ignore_errors=True)
