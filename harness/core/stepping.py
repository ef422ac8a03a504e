"""The master's stepping loop in C (harness/core/native/stepping.c), for the iterations that
repeat.

With fixed wiring every iteration of Master.run makes the same FMI calls: the same functions
on the same instances with the same value-reference arrays and value buffers, only the time of
each fmi2DoStep advancing.  The master records the calls of two iterations (`Recording`); when
they are the same, `NativeLoop` repeats them in C, a chunk of iterations at a time, and the
master passes each chunk's rows on as its own loop would.  A loop that does more than FMI
calls is not repeated: a connection whose source outputs are not side by side in the row
copies them in Python (Wire.transfer), and keeps the master in its Python loop.  What the C
loop leaves out is the Python loop's cost around each call (harness/bench.py measures it);
the results are the same to the bit (tests/core/test_stepping.py).

The library is compiled with cc on first use into the folder T3NWR_NATIVE_FOLDER names, else
native/ of the folder T3NWR_FMU_FOLDER names, where the project's FMUs are, else native/ of
harness.core.config.build_cache (dist/ of a checkout; for an installed t3nwr, the user's
cache); without a compiler, or with T3NWR_NATIVE_LOOP=0 in the environment, the master runs
its Python loop.
"""
import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
from ctypes import addressof, c_double, c_int, c_long, c_size_t, c_void_p
from pathlib import Path

import numpy as np

from harness.core.config import build_cache

SOURCE = Path(__file__).resolve().with_name("native") / "stepping.c"
NATIVE_FOLDER_VARIABLE = "T3NWR_NATIVE_FOLDER"     # where the library is built, if set
GET, SET, STEP = 0, 1, 2          # a call's kind, as stepping.c's CALL_*
CHUNK = 128                       # iterations per run_iterations (rows passed on in between)


class Call(ctypes.Structure):
    """One FMI call of a recorded iteration, as stepping.c's struct call."""
    _fields_ = [("kind", c_int), ("function", c_void_p), ("component", c_void_p),
                ("vr", c_void_p), ("n", c_size_t), ("values", c_void_p), ("seconds", c_double)]


@functools.cache
def library():
    """The loop's library, once per process: built into build_folder() under the hash of its
    source and compile flags when no build of them is there; None without cc."""
    if os.environ.get("T3NWR_NATIVE_LOOP", "1") == "0":
        return None
    flags = ["-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror"]
    digest = hashlib.sha256(b"\0".join([SOURCE.read_bytes(), *map(str.encode, flags)]))
    digest = digest.hexdigest()[:16]          # the source and the flags: either rebuilds it
    build = build_folder()
    path = build / f"stepping-{digest}.so"
    if not path.exists():
        cc = shutil.which("cc")
        if cc is None:
            return None
        build.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        result = subprocess.run([cc, *flags, "-o", str(partial), str(SOURCE)],
                                capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"compiling {SOURCE} failed:\n{result.stderr}")
        partial.replace(path)           # atomic: parallel test workers may build it too
    lib = ctypes.CDLL(str(path))
    lib.run_iterations.restype = c_int
    lib.run_iterations.argtypes = [ctypes.POINTER(Call), c_int, c_int, c_long, c_long,
                                   c_double, c_void_p, c_size_t, c_void_p,
                                   ctypes.POINTER(c_int), ctypes.POINTER(c_int)]
    return lib


def build_folder():
    """Where the loop's library is built: the folder T3NWR_NATIVE_FOLDER names, else native/
    beside the project's FMUs in the folder T3NWR_FMU_FOLDER names (as
    harness.studies.catalog.fmu_folder reads it), else native/ of build_cache() (dist/ of a
    checkout, the user's cache for an installed t3nwr)."""
    named = os.environ.get(NATIVE_FOLDER_VARIABLE)
    if named:
        return Path(named)
    folder = os.environ.get("T3NWR_FMU_FOLDER")
    return (Path(folder) if folder else build_cache()) / "native"


class Recording:
    """The FMI calls of the master's loop while it is on: each FmuInstance's _get, _set and
    _do_step wrapped, the calls noted as (fmu, kind, function, arguments)."""

    def __init__(self, fmus):
        self.fmus, self.calls = list(fmus), []
        self.reads = 0          # how many of the calls read the outputs (the master says)

    def __enter__(self):
        for fmu in self.fmus:
            fmu._get, fmu._set, fmu._do_step = (self._noting(fmu, GET, fmu._get),
                                                self._noting(fmu, SET, fmu._set),
                                                self._noting(fmu, STEP, fmu._do_step))
        return self

    def __exit__(self, *exc):
        for fmu in self.fmus:
            fmu._get, fmu._set, fmu._do_step = (fmu._get.function, fmu._set.function,
                                                fmu._do_step.function)

    def _noting(self, fmu, kind, function):
        def call(component, *args):
            if kind == STEP:
                key = ()
            else:
                vr, n, values = args
                key = (addressof(vr), n.value, addressof(values))
            self.calls.append((fmu, kind, ctypes.cast(function, c_void_p).value,
                               component.value, key))
            return function(component, *args)
        call.function = function
        return call


class NativeLoop:
    """The calls of one recorded iteration, to be repeated in C."""

    def __init__(self, lib, calls, n_reads, row):
        self.lib, self.n_reads, self.row = lib, n_reads, row
        self.fmus = [fmu for fmu, *_ in calls]
        self.kinds = [kind for _, kind, *_ in calls]
        self.calls = (Call * len(calls))()
        for call, (_, kind, function, component, key) in zip(self.calls, calls):
            call.kind, call.function, call.component = kind, function, component
            if key:
                call.vr, call.n, call.values = key
        self.rows = np.empty((CHUNK, len(row)))
        self._failed, self._status = c_int(-1), c_int(0)

    def run(self, first, last, step):
        """Iterations first .. last - 1 (at most CHUNK): (rows, the failed call's (FMU, FMI
        function, status, {FMU: its time}) or None).  The FMUs' counts of steps and wall
        times follow."""
        before = [call.seconds for call in self.calls]
        done = self.lib.run_iterations(self.calls, len(self.calls), self.n_reads, first, last,
                                       step, self.row.ctypes.data, len(self.row),
                                       self.rows.ctypes.data, ctypes.byref(self._failed),
                                       ctypes.byref(self._status))
        failed = self._failed.value
        iterations = done - (failed >= self.n_reads)
        for i, (call, fmu, kind) in enumerate(zip(self.calls, self.fmus, self.kinds)):
            seconds = call.seconds - before[i]
            if kind == STEP:
                fmu.step_s += seconds
                fmu.steps += iterations + (0 <= i <= failed)   # a failed step counts
            else:
                fmu.io_s += seconds
        if failed < 0:
            return self.rows[:done], None
        k = first + done - (failed >= self.n_reads)
        what = {GET: "fmi2GetReal", SET: "fmi2SetReal", STEP: "fmi2DoStep"}[self.kinds[failed]]
        return self.rows[:done], (self.fmus[failed], what, self._status.value,
                                  self._times_at(k, failed, step))

    def _times_at(self, k, failed, step):
        """Each FMU's time as the Python loop leaves it when call `failed` of iteration k
        fails: t + h after the last step, else t for those that have stepped (or failed to)
        and the time the last iteration left for the others."""
        t = k * step
        if failed > max(i for i, kind in enumerate(self.kinds) if kind == STEP):
            return {fmu: t + step for fmu in self.fmus}
        stepped = {self.fmus[i] for i in range(failed + 1) if self.kinds[i] == STEP}
        return {fmu: t if fmu in stepped else (k - 1) * step + step for fmu in self.fmus}
