"""Connections between FMU instances: checked, grouped by source and destination, ordered so
that values pass through direct feedthrough within one communication step.

`connect(fmus, connections)` checks every connection (names, causality, type, one driver per
input) and returns a `Wiring`: the same `Wire` objects once in propagation order (a
connection whose source output depends directly on an input comes after the connection that
drives that input) and once by destination (what Gauss-Seidel sets before an FMU steps).

An output drives inputs of its own type (`check_types`): Real, Integer, Boolean, String, and
an Enumeration one of the same enumeration type; Integer and Enumeration drive each other,
since FMI 2.0 reads and writes both with fmi2GetInteger / fmi2SetInteger.  A `Wire` carries
one FMI type: Real wires set inputs straight from the recorded row (the loop that the master
may repeat in C), `TypedWire` the other types through buffers of theirs.
"""
from ctypes import addressof, c_char_p, c_double, c_int
from dataclasses import dataclass, field

from harness.core.errors import CosimError
from harness.core.fmu import FmuInstance, access_type, enumeration_items, value_refs


@dataclass
class Wire:
    """The Real connections from one source FMU to one destination FMU, as value references
    (and the source outputs' names: a value reference is unique per type only)."""
    src: FmuInstance
    src_vrs: list = field(default_factory=list)
    dst_vrs: list = field(default_factory=list)
    src_names: list = field(default_factory=list)
    kind: str = "Real"          # the FMI type of its fmi2Get* / fmi2Set* calls

    def prepare(self, dst):
        """Arrays for the loop, and whether the outputs wired depend on a source input."""
        n = len(self.src_vrs)
        self.dst = dst
        # in the order of the source's outputs, so that outputs side by side in its row are
        # set straight from it whatever order the connections were listed in
        position = self.src.position.__getitem__
        triples = sorted(zip(self.src_names, self.src_vrs, self.dst_vrs),
                         key=lambda triple: position(triple[0]))
        self.src_names = [name for name, _, _ in triples]
        self.src_vrs, self.dst_vrs = [s for _, s, _ in triples], [d for _, _, d in triples]
        self.src_refs, self.dst_refs = value_refs(self.src_vrs), value_refs(self.dst_vrs)
        self.values = (c_double * n)()
        self.row_index = [position(name) for name in self.src_names]
        first = self.row_index[0]
        # outputs side by side in the row are set straight from it, not copied first
        side_by_side = self.row_index == list(range(first, first + n))
        self.row_values = ((c_double * n).from_address(addressof(self.src.recorded) + 8 * first)
                           if side_by_side else None)
        self.feedthrough = any(self.src.direct_inputs(name) for name in self.src_names)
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
        self.send()
        self.sent = state

    def send(self):
        """Set the destination's inputs from the source's outputs now."""
        src = self.src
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


class TypedWire(Wire):
    """The Integer (and Enumeration), Boolean or String connections from one source FMU to
    one destination FMU: numbers through a buffer of C ints from the recorded row (or the
    source, when the row does not hold its outputs as they are), strings from the source
    each time (a row holds no strings), copied before they are set."""

    def prepare(self, dst):
        """Buffers for the loop, and whether the outputs wired depend on a source input."""
        n = len(self.src_vrs)
        self.dst = dst
        self.src_refs, self.dst_refs = value_refs(self.src_vrs), value_refs(self.dst_vrs)
        self.values = ((c_char_p if self.kind == "String" else c_int) * n)()
        self.row_index = (None if self.kind == "String"
                          else [self.src.position[name] for name in self.src_names])
        self.row_values = None
        self.feedthrough = any(self.src.direct_inputs(name) for name in self.src_names)
        self.sent = None

    def send(self):
        """Set the destination's inputs from the source's outputs now."""
        src, values = self.src, self.values
        if self.kind == "String":
            src.get_values("String", self.src_refs, values)
            # the FMU's strings may go with its next call: set copies of them
            values = (c_char_p * len(values))(*values)
        else:
            if not src.feedthrough:
                src.read_outputs()
            if src.outputs_read():
                for i, k in enumerate(self.row_index):
                    values[i] = int(src.recorded[k])
            else:
                src.get_values(self.kind, self.src_refs, values)
        self.dst.set_values(self.kind, self.dst_refs, values)


def check_types(src, dst, role):
    """Raise CosimError unless output `src` can drive input `dst` (model variables): the
    same type, an Enumeration of the same items, or Integer and Enumeration either way."""
    kinds = {src.type, dst.type}
    if src.type == dst.type == "Enumeration":
        if enumeration_items(src) != enumeration_items(dst):
            raise CosimError(f"{role}: type mismatch, enumeration {src.declaredType.name} -> "
                             f"enumeration {dst.declaredType.name}: their items differ")
    elif src.type != dst.type and kinds != {"Integer", "Enumeration"}:
        raise CosimError(f"{role}: type mismatch, {src.type} -> {dst.type} (an output drives "
                         "inputs of its own type; Integer and Enumeration drive each other)")


@dataclass
class Link:
    """One checked connection: source FMU and output, destination FMU and input, by name and
    value reference."""
    src: str
    output: str
    dst: str
    input: str
    src_vr: int
    dst_vr: int
    kind: str = "Real"      # the FMI type of its fmi2Get* / fmi2Set* calls


@dataclass
class Wiring:
    """The wires of a system: in propagation order, as (destination, Wire), and by
    destination name (the same objects: each remembers what it last sent)."""
    propagation: list
    by_destination: dict

    def prepare(self, fmus):
        """Arrays for the loop; call once every FMU records into its row."""
        for name, wire in self.propagation:
            wire.prepare(fmus[name])


def connect(fmus, connections):
    """Check and group `connections` ([((src, output), (dst, input)), ...]) between `fmus`
    ({name: FmuInstance}); returns a Wiring.  Raises CosimError naming a bad connection."""
    driven, links = {}, []
    for (sf, sv), (df, dv) in connections:
        role = f"connection {sf}.{sv} -> {df}.{dv}"
        for fmu in (sf, df):
            if fmu not in fmus:
                raise CosimError(f"{role}: no FMU {fmu!r}; the system has {', '.join(fmus)}")
        src = fmus[sf].variable(sv, ("output",), role)
        dst = fmus[df].variable(dv, ("input",), role)
        check_types(src, dst, role)
        if (df, dv) in driven:
            raise CosimError(f"{role}: {df}.{dv} is already driven by {driven[(df, dv)]}")
        driven[(df, dv)] = f"{sf}.{sv}"
        links.append(Link(sf, sv, df, dv, src.valueReference, dst.valueReference,
                          access_type(src.type)))
    propagation = feedthrough_levels(fmus, links)
    return Wiring(propagation, {name: [w for dst, w in propagation if dst == name]
                                for name in fmus})


def feedthrough_levels(fmus, links):
    """[(destination, Wire), ...] level by level: a link whose source output depends directly
    on an input comes after the link that drives that input.  Raises CosimError on an
    algebraic loop."""
    level = {}

    def depth(link, seen=()):
        key = id(link)
        if key in level:
            return level[key]
        if link in seen:
            raise CosimError("algebraic loop through " + " -> ".join(
                f"{lk.src}.{lk.output}" for lk in seen + (link,)))
        feeds = fmus[link.src].direct_inputs(link.output)
        parents = [lk for lk in links if lk.dst == link.src and lk.input in feeds]
        level[key] = 1 + max((depth(p, seen + (link,)) for p in parents), default=-1)
        return level[key]

    batches = {}
    for link in links:
        kind = Wire if link.kind == "Real" else TypedWire
        wire_ = batches.setdefault((depth(link), link.dst, link.src, link.kind),
                                   kind(fmus[link.src], kind=link.kind))
        wire_.src_vrs.append(link.src_vr)
        wire_.dst_vrs.append(link.dst_vr)
        wire_.src_names.append(link.output)
    return [(dst, w) for (_, dst, _, _), w in sorted(batches.items(), key=lambda item: item[0][0])]
