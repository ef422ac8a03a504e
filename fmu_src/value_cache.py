"""The FMU side of the loader's value cache (fmu_src/native/fmu_loader.c, "The value cache").

Under our loader a master's fmi2SetReal of inputs and fmi2GetReal of current outputs are
answered in C from arrays that this class owns, without entering Python.  The slave keeps them
true: it reads the inputs the loader stored before it uses its inputs, and writes its inputs
back after a set that reached Python.  The outputs that depend on no input change only in a
step: after each the class writes them, marked current, and marks the others stale, as the
loader does when it stores an input.  A get of a stale output goes to Python.

Without our loader (stock pythonfmu binaries, the class driven directly in Python), or with
T3NWR_VALUE_CACHE=0 in the environment, there is no cache and every call is Python's.
"""
import ctypes
import os
import sys
from pathlib import Path

INPUT, OUTPUT, FEEDTHROUGH = 1, 2, 3      # a slot's kind, as the loader's CACHED_*


def loader_of(resources, model):
    """Our loader's library for an instance being made from `resources`, or None."""
    if (not resources or not sys.platform.startswith("linux")
            or os.environ.get("T3NWR_VALUE_CACHE", "1") == "0"):
        return None
    path = Path(resources).parent / "binaries" / "linux64" / f"{model}.so"
    try:
        library = ctypes.CDLL(str(path))    # loaded already: dlopen finds it
        made = library.t3nwr_instance_being_made
    except (OSError, AttributeError):       # pythonfmu's own binary: no cache
        return None
    made.restype = ctypes.c_void_p
    handle = made()
    return (library, handle) if handle else None


class ValueCache:
    """Slots for the Real inputs and outputs of a slave, shared with the loader."""

    def __init__(self, loader, slots):
        """slots: [(value reference, name, kind)]."""
        self.library, self.handle = loader
        n_refs = max(vr for vr, _, _ in slots) + 1
        self.slot = (ctypes.c_int * n_refs)(*([-1] * n_refs))
        for i, (vr, _, _) in enumerate(slots):
            self.slot[vr] = i
        kinds = [kind for _, _, kind in slots]
        self.kind = (ctypes.c_ubyte * len(slots))(*kinds)
        self.value = (ctypes.c_double * len(slots))()
        self.current = (ctypes.c_ubyte * len(slots))()
        self.inputs_set = (ctypes.c_int * 1)()
        self.inputs = [(i, name) for i, (_, name, kind) in enumerate(slots) if kind == INPUT]
        self.n_refs = n_refs
        self._ones, self._zeros = bytes([1] * len(slots)), bytes(len(slots))
        self._output_runs = self._runs([i for i, kind in enumerate(kinds) if kind != INPUT])
        self._feedthrough_runs = self._runs([i for i, kind in enumerate(kinds)
                                             if kind == FEEDTHROUGH])
        stepped = [i for i, kind in enumerate(kinds) if kind == OUTPUT]
        self.stepped_vrs = [slots[i][0] for i in stepped]
        self._stepped_runs = [(run, stepped.index(run.start)) for run in self._runs(stepped)]

    def attach(self):
        """Only the live instance attaches (at its initialisation): an instance that pythonfmu
        has dropped may outlive the loader's, through reference cycles."""
        self.library.t3nwr_attach_value_cache(
            ctypes.c_void_p(self.handle), ctypes.c_uint(self.n_refs),
            ctypes.c_uint(len(self.kind)), self.slot, self.kind, self.value, self.current,
            self.inputs_set)

    def read_inputs(self, slave):
        """Give the slave the inputs the loader stored since the last read."""
        if self.inputs_set[0]:
            value = self.value
            for i, name in self.inputs:
                setattr(slave, name, value[i])
            self.inputs_set[0] = 0

    def write_inputs(self, slave):
        """After inputs were set in Python: their slots, and outputs that depend on them stale."""
        for i, name in self.inputs:
            self.value[i] = getattr(slave, name)
        self._mark_stale(self._feedthrough_runs)

    def all_stale(self):
        """Every output stale (after the slave's state was set)."""
        self._mark_stale(self._output_runs)

    def _mark_stale(self, runs):
        for run in runs:
            self.current[run] = self._zeros[:run.stop - run.start]

    def stepped(self, values):
        """After a step (or initialisation): the outputs that depend on inputs stale, the
        others current with `values` (in slot order)."""
        self._mark_stale(self._feedthrough_runs)
        for run, first in self._stepped_runs:
            self.value[run] = values[first:first + run.stop - run.start]
            self.current[run] = self._ones[:run.stop - run.start]

    @staticmethod
    def _runs(slots):
        """Ascending slots as slices of consecutive ones."""
        runs = []
        for i in sorted(slots):
            if runs and runs[-1].stop == i:
                runs[-1] = slice(runs[-1].start, i + 1)
            else:
                runs.append(slice(i, i + 1))
        return runs
