"""Connections between FMU instances: checked, grouped by source and destination, ordered so
that values pass through direct feedthrough within one communication step.

`connect(fmus, connections)` checks every connection (names, causality, type, one driver per
input) and returns a `Wiring`: the same `Wire` objects once in propagation order (a
connection whose source output depends directly on an input comes after the connection that
drives that input) and once by destination (what Gauss-Seidel sets before an FMU steps).
"""
from ctypes import addressof, c_double
from dataclasses import dataclass, field

from harness.core.errors import CosimError
from harness.core.fmu import FmuInstance, value_refs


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
        if src.type != dst.type:
            raise CosimError(f"{role}: type mismatch, {src.type} -> {dst.type}")
        if src.type != "Real":
            raise CosimError(f"{role}: only Real connections are supported, not {src.type}")
        if (df, dv) in driven:
            raise CosimError(f"{role}: {df}.{dv} is already driven by {driven[(df, dv)]}")
        driven[(df, dv)] = f"{sf}.{sv}"
        links.append(Link(sf, sv, df, dv, src.valueReference, dst.valueReference))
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
        wire_ = batches.setdefault((depth(link), link.dst, link.src), Wire(fmus[link.src]))
        wire_.src_vrs.append(link.src_vr)
        wire_.dst_vrs.append(link.dst_vr)
    return [(dst, w) for (_, dst, _), w in sorted(batches.items(), key=lambda item: item[0][0])]
