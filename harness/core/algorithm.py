"""Jacobi and Gauss-Seidel masters with a fixed communication step, over any FMUs wired by a
System (harness/core/system.py).

At every communication point t_k the master sets every connected input from its source's
output, records every output, then steps:
  jacobi        every FMU steps from t_k with the inputs of t_k;
  gauss-seidel  the FMUs step one after another in `system.order`; each one's inputs are set
                from the outputs its predecessors have just computed at t_k + h.
So recorded rows hold the values of every FMU at the same instant.

Each FMU reads its outputs straight into the recorded row, and a connection is transferred
only when its source's outputs can have changed (the source stepped, or an input that the
outputs depend on directly was set).  Once two recorded iterations made the same FMI calls,
the iterations after them run in C (harness/core/stepping.py), when every recorded output and
every connection is Real (the C loop repeats fmi2GetReal, fmi2SetReal and fmi2DoStep only);
a system with Integer, Enumeration, Boolean or String variables runs in the Python loop.

The FMUs' calls follow the FMI 2.0 state machine (harness/core/fmu.py): a system refused
before initialisation frees its instances with fmi2FreeInstance alone.
"""
from contextlib import nullcontext
import sys
import time

import numpy as np

from harness.core.errors import CosimError
from harness.core.experiment import steps_for
from harness.core.fmu import FmuInstance
from harness.core.stepping import CHUNK, STEP, NativeLoop, Recording, library as stepping_library
from harness.core.wiring import connect

MASTERS = ("gauss-seidel", "jacobi")


class Master:
    """Instantiate the system's FMUs, initialise them, and step them with a fixed step.

    Parameters
    ----------
    system : harness.core.system.System
        The FMUs, connections and Gauss-Seidel order.
    algorithm : {"gauss-seidel", "jacobi"}
        The coupling.
    echo : file or None
        Where the FMUs' warning and error messages are printed as they come (None: nowhere;
        they are kept in ``self.log`` either way).
    native : bool
        Let the iterations that repeat run in C (when the library builds).
    """

    def __init__(self, system, algorithm="gauss-seidel", echo=sys.stderr, native=True):
        if algorithm not in MASTERS:
            raise CosimError(f"unknown master {algorithm!r}; choose from {', '.join(MASTERS)}")
        self.system, self.algorithm, self.log = system, algorithm, []
        # the repeating iterations in C, when its library can be built
        self.native = native and stepping_library() is not None
        self.native_iterations = 0      # of the last run, stepped in C
        self.wall_s, self.interrupted = 0.0, False
        self.fmus = {}
        try:
            for name, path in system.fmus.items():
                self.fmus[name] = FmuInstance(name, path, self.log, echo)
            self.wiring = connect(self.fmus, system.connections)
        except Exception:
            self.free()
            raise
        self.columns = [f"{name}.{v.name}" for name, fmu in self.fmus.items() for v in fmu.outputs]
        # the outputs a row cannot hold (String): not recorded
        self.not_recorded = [f"{name}.{v.name}" for name, fmu in self.fmus.items()
                             for v in fmu.unrecorded]
        self.row = np.empty(len(self.columns))     # each FMU reads its outputs into its part
        offset = 0
        for fmu in self.fmus.values():
            fmu.record_into(self.row, offset)
            offset += len(fmu.outputs)
        self.wiring.prepare(self.fmus)
        self.propagation = self.wiring.propagation
        # the C loop repeats Real calls only
        self.native = self.native and all(fmu.all_real for fmu in self.fmus.values()) and \
            all(wire.kind == "Real" for _, wire in self.propagation)
        order = system.order if algorithm == "gauss-seidel" else list(self.fmus)
        self.stepping = [self.fmus[name] for name in order]     # the order they step in
        # [(FMU, the connections set just before it steps)]: Gauss-Seidel sets each FMU's
        # inputs from the FMUs stepped before it; Jacobi steps all from the values at t
        gauss_seidel = algorithm == "gauss-seidel"
        self.plan = [(fmu, self.wiring.by_destination[fmu.name] if gauss_seidel and i else [])
                     for i, fmu in enumerate(self.stepping)]

    def initialise(self, stop, settings):
        """setupExperiment, parameters and start values ({(fmu, var): value}), init mode."""
        for (fmu, var) in settings:
            if fmu not in self.fmus:
                raise CosimError(f"setting {fmu}.{var}: no FMU {fmu!r}; the system has "
                                 f"{', '.join(self.fmus)}")
        for name, fmu in self.fmus.items():
            fmu.setup_experiment(0.0, stop)
            fmu.enter_initialisation()
            for (target, var), value in settings.items():
                if target == name:
                    fmu.set_value(var, value)
        for fmu in self.fmus.values():
            fmu.exit_initialisation()

    def inputs_from_ahead(self, name):
        """Whether the FMU `name` gets its inputs from FMUs that all step before it, so that
        at its doStep(t, h) they hold the values at t + h (Gauss-Seidel only)."""
        sources = self.wiring.by_destination[name]
        if self.algorithm != "gauss-seidel" or not sources:
            return False
        position = self.system.order.index
        return all(position(w.src.name) < position(name) for w in sources)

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
        KeyboardInterrupt raised inside an FMU's Python code would fail its call); when it
        says yes, run returns early with self.interrupted set.

        Iterations 1 and 2 are recorded; when they made the same FMI calls, the iterations
        after them, up to the last, run in C (harness/core/stepping.py), unless native is off."""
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
        """End every FMU instance with the calls its state allows (their libraries stay
        loaded)."""
        for fmu in self.fmus.values():
            fmu.free()
        self.fmus = {}


