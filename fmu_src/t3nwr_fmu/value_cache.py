"""The FMU side of the loader's value cache (fmu_src/native/fmu_loader.c, "The value cache").

Under our loader a master's fmi2SetReal of inputs and fmi2GetReal of current outputs are
answered in C from arrays that this class owns, without entering Python.  The slave keeps them
true: it reads the inputs the loader stored before it uses its inputs, and writes its inputs
back after a set that reached Python.  Only the outputs that depend on no input have slots:
they change only in a step, after which the class writes them.  A get of any other output,
or of one whose slot is stale (after a set FMU state, until the next step), goes to Python.

Without our loader (stock pythonfmu binaries, the class driven directly in Python), or with
T3NWR_VALUE_CACHE=0 in the environment, there is no cache and every call is Python's.
"""
import ctypes
import os
import sys
from pathlib import Path

INPUT, OUTPUT = 1, 2      # a slot's kind, as the loader's CACHED_*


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
        """slots: [(value reference, name, kind)]; the inputs' slots come first, then the
        outputs' in the order given."""
        self.library, self.handle = loader
        slots = sorted(slots, key=lambda slot: slot[2])
        n_refs = max(vr for vr, _, _ in slots) + 1
        self.slot = (ctypes.c_int * n_refs)(*([-1] * n_refs))
        for i, (vr, _, _) in enumerate(slots):
            self.slot[vr] = i
        self.kind = (ctypes.c_ubyte * len(slots))(*(kind for _, _, kind in slots))
        self.value = (ctypes.c_double * len(slots))()
        self.current = (ctypes.c_ubyte * len(slots))()
        self.inputs_set = (ctypes.c_int * 1)()
        self.inputs = [(i, name) for i, (_, name, kind) in enumerate(slots) if kind == INPUT]
        self.n_refs = n_refs
        self.stepped_vrs = [vr for vr, _, kind in slots if kind == OUTPUT]
        self._outputs = slice(len(self.inputs), len(slots))
        self._stale = True              # the outputs' slots are not current (until stepped())

    def attach(self):
        """Only the live instance attaches (at its initialisation): an instance that pythonfmu
        has dropped may outlive the loader's, through reference cycles."""
        self.library.t3nwr_attach_value_cache(
            ctypes.c_void_p(self.handle), ctypes.c_uint(self.n_refs), self.slot, self.kind,
            self.value, self.current, self.inputs_set)

    def read_inputs(self, slave):
        """Give the slave the inputs the loader stored since the last read."""
        if self.inputs_set[0]:
            value = self.value
            for i, name in self.inputs:
                setattr(slave, name, value[i])
            self.inputs_set[0] = 0

    def write_inputs(self, slave):
        """After inputs were set in Python: their slots."""
        for i, name in self.inputs:
            self.value[i] = getattr(slave, name)

    def all_stale(self):
        """Every output's slot stale (after the slave's state was set)."""
        self.current[self._outputs] = bytes(len(self.stepped_vrs))
        self._stale = True

    def stepped(self, values):
        """After a step (or initialisation): the outputs' slots hold `values` (in slot order),
        current."""
        self.value[self._outputs] = values
        if self._stale:
            self.current[self._outputs] = bytes([1] * len(self.stepped_vrs))
            self._stale = False
