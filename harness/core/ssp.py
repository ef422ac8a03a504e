"""SSP 1.0 packages (System Structure and Parameterization) of our co-simulation systems.

    export_ssp(system, parameters, path, stop, step)  writes FILE.ssp
    load_ssp(path) -> System                            reads one back (or one from another tool)
    default_experiment(path) -> (stop, step)            its DefaultExperiment

An .ssp is a zip archive: `SystemStructure.ssd` at its root and the FMUs under `resources/`.
What we write, and what libcosim's and ecos's SSP readers need of it (both match element names
by their prefix, so the prefixes `ssd:`, `ssc:`, `ssv:` and `osp:` are part of the format here):

* one `ssd:Component` per FMU instance, `source="resources/<file>.fmu"`, with an
  `ssd:Connector` for each input, output and parameter (kind = FMI causality, an `ssc:Real` /
  `ssc:Integer` / `ssc:Boolean` / `ssc:String` type with the FMU's unit, defined in `ssd:Units`,
  or an `ssc:Enumeration` named after the FMU's enumeration type, defined in
  `ssd:Enumerations`);
* the parameter values and start values as one inline `ssv:ParameterSet` named `default` in
  an `ssd:ParameterBinding` of each component (libcosim applies the first set of each component
  by itself; ecos applies a set named on its command line: `--parameterSet default`);
* an `ssd:Connection` per connection;
* `ssd:DefaultExperiment startTime="0" stopTime=...` with the communication step in the Open
  Simulation Platform's annotation (`osp:FixedStepAlgorithm baseStepSize`, and
  `numWorkerThreads="1"`), which libcosim reads.

libcosim and ecos ignore FMI 2.0 Enumeration variables (their model-description readers drop
them, and libcosim's SSP reader aborts its process on an `ssc:Enumeration` connector).  The
packages written for them (`export_ssp(..., integer_enumerations=True)`) hold copies of the
FMUs whose model description declares each Enumeration variable an Integer, with Integer
connectors and parameter values: FMI 2.0 reads and writes an Enumeration with fmi2GetInteger
and fmi2SetInteger, so the FMU answers the calls the same (`integer_enumerations`).  Only the
model description of an FMU that has Enumeration variables is rewritten; the others go in as
they are.

The Gauss-Seidel order of our master is the order of the `ssd:Component` elements in the
`ssd:Elements` of the system: we write them in `system.order`, and read them back in document
order (a tool that reorders the elements reorders the Gauss-Seidel steps; Jacobi and libcosim
do not depend on it).  Not supported when reading (a clear error, not a silent change of the
system): nested systems, connections to the system's own connectors, connection
transformations, parameter bindings on the system, components that are not FMUs.
"""
from datetime import datetime, timezone
import hashlib
import io
import os
import stat
import tempfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlparse
import xml.etree.ElementTree as ET
import zipfile

from harness.core.errors import CosimError
from harness.core.fmu import access_type, enumeration_items, read_description, typed_value
from harness.core.system import RobotView, System, check_robot, check_tracking
from harness.core.wiring import check_types
from harness.core.tracking import Tracked

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "t3": "urn:t3nwr:tracking"}
SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
OSP_ANNOTATION = "com.opensimulationplatform"
TRACKING_ANNOTATION = "org.t3nwr.tracking"      # the system's tracked variables
ROBOT_ANNOTATION = "org.t3nwr.robot"            # a wheeled robot's pose, reference, command
PARAMETER_SET = "default"
CONNECTOR_KINDS = ("input", "output", "parameter")
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
READ_VERSIONS = ("1.0", "2.0")      # SSP 2.0 keeps every element we read as it was in 1.0

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def q(name):
    """'ssd:System' -> '{http://...}System', the name ElementTree uses."""
    prefix, _, local = name.partition(":")
    return f"{{{NS[prefix]}}}{local}"


def number(value):
    """A float as the shortest text that reads back to the same float."""
    return repr(float(value))


# ---------------------------------------------------------------- export

def export_ssp(system, parameters, path, stop=20.0, step=1e-3, integer_enumerations=False):
    """Write `system` (a harness.core.system.System) as an SSP 1.0 package at `path`, with
    system.parameters updated by `parameters` ({(fmu, var): value}) as the parameter values.

    With `integer_enumerations`, the package is one for libcosim or ecos: each FMU with
    Enumeration variables goes in as a copy that declares them Integer (the module's
    docstring says why), and so do their connectors and values.

    Returns the path.  Raises CosimError for a setting that names no parameter or input, or
    that its variable's type cannot take, and for a connection of unlike types."""
    path = Path(path)
    descriptions = {name: read_description(name, fmu) for name, fmu in system.fmus.items()}
    values = {**system.parameters, **parameters}
    by_fmu = {name: {} for name in system.fmus}
    for (fmu, var), value in values.items():
        if fmu not in system.fmus:
            raise CosimError(f"setting {fmu}.{var}: no FMU {fmu!r}; the system has "
                             f"{', '.join(system.fmus)}")
        variable = {v.name: v for v in descriptions[fmu].modelVariables}.get(var)
        if variable is None or variable.causality not in ("parameter", "input"):
            raise CosimError(f"setting {fmu}.{var}: FMU {fmu} has no parameter or input "
                             f"named {var!r}")
        typed = typed_value(variable, value, f"setting {fmu}.{var}")
        by_fmu[fmu][var] = (variable, typed)
    check_connections(system, descriptions)
    sources = resource_names(system.fmus)
    root = ET.Element(q("ssd:SystemStructureDescription"), {
        "version": "1.0", "name": "t3nwr",
        "generationTool": "t3nwr harness/core/ssp.py",
        "generationDateAndTime": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")})
    ssd_system = ET.SubElement(root, q("ssd:System"), {"name": "t3nwr"})
    elements = ET.SubElement(ssd_system, q("ssd:Elements"))
    units, enumerations = {}, {}
    for name in system.order:
        md = descriptions[name]
        component = ET.SubElement(elements, q("ssd:Component"), {
            "name": name, "type": FMU_TYPE, "source": sources[name],
            "implementation": "CoSimulation"})
        connectors = ET.SubElement(component, q("ssd:Connectors"))
        for v in md.modelVariables:
            if v.causality in CONNECTOR_KINDS:
                add_connector(connectors, v, integer_enumerations)
                if v.type == "Real" and v.unit:
                    units.setdefault(v.unit, unit_exponents(md, v.unit))
                if v.type == "Enumeration" and not integer_enumerations:
                    enumerations.setdefault(v.declaredType.name, enumeration_items(v))
        if by_fmu[name]:
            add_parameter_set(component, by_fmu[name], integer_enumerations)
    if system.connections:
        connections = ET.SubElement(ssd_system, q("ssd:Connections"))
        for (sf, sv), (df, dv) in system.connections:
            ET.SubElement(connections, q("ssd:Connection"), {
                "startElement": sf, "startConnector": sv,
                "endElement": df, "endConnector": dv})
    if system.tracking:
        add_tracking(ssd_system, system.tracking)
    if system.robot:
        add_robot(ssd_system, system.robot)
    if enumerations:
        add_enumerations(root, enumerations)
    if units:
        ssd_units = ET.SubElement(root, q("ssd:Units"))
        for unit, exponents in units.items():
            ssc_unit = ET.SubElement(ssd_units, q("ssc:Unit"), {"name": unit})
            ET.SubElement(ssc_unit, q("ssc:BaseUnit"), exponents)
    experiment = ET.SubElement(root, q("ssd:DefaultExperiment"),
                               {"startTime": "0.0", "stopTime": number(stop)})
    annotation = ET.SubElement(ET.SubElement(experiment, q("ssd:Annotations")),
                               q("ssc:Annotation"), {"type": OSP_ANNOTATION})
    # one worker thread: our FMUs run Python, whose lock lets one FMU step at a time, so
    # more threads only contend for it (docs/performance.md)
    ET.SubElement(ET.SubElement(annotation, q("osp:Algorithm")), q("osp:FixedStepAlgorithm"),
                  {"baseStepSize": number(step), "numWorkerThreads": "1"})
    ET.indent(root)
    ssd = ('<?xml version="1.0" encoding="UTF-8"?>\n'
           + ET.tostring(root, encoding="unicode")).encode()
    files = {}
    for name, fmu in system.fmus.items():
        if sources[name] not in files:
            files[sources[name]] = (integer_enumerations_of(fmu, descriptions[name])
                                    if integer_enumerations else fmu)
    write_package(path, ssd, files)
    return path


def integer_enumerations_of(fmu, md):
    """The FMU file as libcosim and ecos take it: its bytes with every Enumeration variable
    declared an Integer (same value reference, start, min, max), or its path when it has no
    Enumeration variable."""
    if not any(v.type == "Enumeration" for v in md.modelVariables):
        return fmu
    with zipfile.ZipFile(fmu) as source:
        entries = [(info, source.read(info)) for info in source.infolist()]
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as target:
        for info, data in entries:
            if info.filename == "modelDescription.xml":
                data = integer_enumerations(data)
            target.writestr(info, data)
    return out.getvalue()


def integer_enumerations(model_description):
    """A modelDescription.xml (bytes) with each ScalarVariable's Enumeration element an
    Integer one, without the declaredType (an Integer's declared type would have to be an
    Integer type); every other element and attribute as it was."""
    root = ET.fromstring(model_description)
    for variable in root.iter("ScalarVariable"):
        typed = variable.find("Enumeration")
        if typed is not None:
            typed.tag = "Integer"
            typed.attrib.pop("declaredType", None)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8",
                                                                     xml_declaration=False)


def add_enumerations(root, enumerations):
    """ssd:Enumerations: each enumeration type ({name: {item: value}}) an ssc:Enumeration."""
    node = ET.SubElement(root, q("ssd:Enumerations"))
    for name, items in enumerations.items():
        enumeration = ET.SubElement(node, q("ssc:Enumeration"), {"name": name})
        for item, value in items.items():
            ET.SubElement(enumeration, q("ssc:Item"), {"name": item, "value": str(value)})


def add_tracking(ssd_system, tracking):
    """The tracked variables as an annotation of the system (other tools keep or ignore it)."""
    annotation = ET.SubElement(ET.SubElement(ssd_system, q("ssd:Annotations")),
                               q("ssc:Annotation"), {"type": TRACKING_ANNOTATION})
    listing = ET.SubElement(annotation, q("t3:Tracking"))     # an annotation holds one element
    for t in tracking:
        attributes = {"error": t.error, "actual": t.actual, "reference": t.reference}
        if t.measured:
            attributes["measured"] = t.measured
        ET.SubElement(listing, q("t3:Tracked"), attributes)


def add_robot(ssd_system, robot):
    """The robot's columns as an annotation of the system (lists as space-separated names)."""
    annotations = ssd_system.find(q("ssd:Annotations"))
    if annotations is None:
        annotations = ET.SubElement(ssd_system, q("ssd:Annotations"))
    annotation = ET.SubElement(annotations, q("ssc:Annotation"), {"type": ROBOT_ANNOTATION})
    attributes = {key: " ".join(getattr(robot, key)) for key in
                  ("pose", "reference", "command", "wheel_speeds") if getattr(robot, key)}
    if robot.wheel_limit:
        attributes["wheel_limit"] = robot.wheel_limit
    ET.SubElement(annotation, q("t3:Robot"), attributes)


def read_robot(system_node, where):
    """The RobotView of the system's robot annotation (None without one)."""
    for annotation in system_node.iterfind("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") != ROBOT_ANNOTATION:
            continue
        node = annotation.find("t3:Robot", NS)
        if node is None or not all(node.get(k) for k in ("pose", "reference", "command")):
            raise CosimError(f"{where}: the robot annotation needs pose, reference and command")
        lists = {k: tuple(node.get(k).split()) for k in ("pose", "reference", "command",
                                                          "wheel_speeds") if node.get(k)}
        return RobotView(**lists, wheel_limit=node.get("wheel_limit"))
    return None


def read_tracking(system_node, where):
    """The Tracked of the system's tracking annotation ([] without one)."""
    out = []
    for annotation in system_node.iterfind("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") != TRACKING_ANNOTATION:
            continue
        for node in annotation.iterfind("t3:Tracking/t3:Tracked", NS):
            names = [node.get(key) for key in ("error", "actual", "reference")]
            if not all(names):
                raise CosimError(f"{where}: a tracked variable needs error, actual and "
                                 "reference")
            out.append(Tracked(*names, node.get("measured")))
    return out


def check_connections(system, descriptions):
    """Each connection from an output to an input of the same type, as SSP tools expect."""
    for (sf, sv), (df, dv) in system.connections:
        role = f"connection {sf}.{sv} -> {df}.{dv}"
        kinds = []
        for fmu, var, causality in ((sf, sv, "output"), (df, dv, "input")):
            if fmu not in descriptions:
                raise CosimError(f"{role}: no FMU {fmu!r}; the system has "
                                 f"{', '.join(descriptions)}")
            v = {x.name: x for x in descriptions[fmu].modelVariables}.get(var)
            if v is None or v.causality != causality:
                raise CosimError(f"{role}: FMU {fmu} has no {causality} {var!r}")
            kinds.append(v)
        check_types(*kinds, role)


def add_connector(parent, variable, integer_enumerations=False):
    """An ssd:Connector for an FMU variable, with its type and unit (an Enumeration's by the
    name of its enumeration type, or as an Integer)."""
    connector = ET.SubElement(parent, q("ssd:Connector"), {
        "name": variable.name, "kind": variable.causality})
    if variable.description:
        connector.set("description", variable.description)
    kind = access_type(variable.type) if integer_enumerations else variable.type
    type_attrs = {"unit": variable.unit} if kind == "Real" and variable.unit else {}
    if kind == "Enumeration":
        type_attrs = {"name": variable.declaredType.name}
    ET.SubElement(connector, q(f"ssc:{kind}"), type_attrs)


def add_parameter_set(component, values, integer_enumerations=False):
    """values: {var: (model variable, value as typed_value gives it)} as one inline
    ssv:ParameterSet."""
    binding = ET.SubElement(ET.SubElement(component, q("ssd:ParameterBindings")),
                            q("ssd:ParameterBinding"))
    parameter_set = ET.SubElement(ET.SubElement(binding, q("ssd:ParameterValues")),
                                  q("ssv:ParameterSet"),
                                  {"version": "1.0", "name": PARAMETER_SET})
    parameters = ET.SubElement(parameter_set, q("ssv:Parameters"))
    for var, (variable, value) in values.items():
        parameter = ET.SubElement(parameters, q("ssv:Parameter"), {"name": var})
        fmi_type = access_type(variable.type) if integer_enumerations else variable.type
        attributes = {}
        if fmi_type == "Boolean":
            text = "true" if value else "false"
        elif fmi_type == "Integer":
            text = str(int(value))
        elif fmi_type == "String":
            text = value
        elif fmi_type == "Enumeration":      # SSP gives an enumeration value by its item's name
            text = {v: n for n, v in enumeration_items(variable).items()}[value]
            attributes["name"] = variable.declaredType.name
        else:
            text = number(value)
        ET.SubElement(parameter, q(f"ssv:{fmi_type}"), {"value": text, **attributes})


def unit_exponents(md, unit):
    """The SI exponents of an FMU's unit as ssc:BaseUnit attributes ({} for '1')."""
    for definition in md.unitDefinitions:
        if definition.name == unit and definition.baseUnit is not None:
            base = definition.baseUnit
            exponents = {k: str(getattr(base, k)) for k in BASE_UNITS if getattr(base, k)}
            if base.factor != 1.0:
                exponents["factor"] = number(base.factor)
            if base.offset != 0.0:
                exponents["offset"] = number(base.offset)
            return exponents
    return {}


def resource_names(fmus):
    """{instance: 'resources/<file>'}; one entry for instances of the same file, and the
    instance name in front where two different files share a name."""
    names, taken = {}, {}
    for name, fmu in fmus.items():
        fmu = Path(fmu).resolve()
        entry = f"resources/{fmu.name}"
        if taken.get(entry, fmu) != fmu:
            entry = f"resources/{name}_{fmu.name}"
        taken[entry] = fmu
        names[name] = entry
    return names


def write_package(path, ssd, files):
    """The zip, written beside its place and moved there, so no half-written .ssp stays.
    files: {entry: FMU file, or the bytes of one}."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with zipfile.ZipFile(tmp, "w") as zf:
            zf.writestr(SSD_NAME, ssd, compress_type=zipfile.ZIP_DEFLATED)
            for entry, fmu in files.items():
                if entry in zf.namelist():
                    continue
                # an FMU is a zip already: stored, not compressed again
                if isinstance(fmu, bytes):      # an FMU rewritten for the package
                    zf.writestr(entry, fmu, compress_type=zipfile.ZIP_STORED)
                else:
                    zf.write(fmu, entry, compress_type=zipfile.ZIP_STORED)
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise CosimError(f"cannot write SSP file {path}: {exc.strerror or exc}") from None


# ---------------------------------------------------------------- import

def read_ssd(path):
    """(root element of SystemStructure.ssd, open ZipFile) of an .ssp; CosimError if it is
    not one."""
    path = Path(path)
    if not path.is_file():
        raise CosimError(f"SSP file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise CosimError(f"{path} is not an SSP package: not a zip archive")
    archive = zipfile.ZipFile(path)
    if SSD_NAME not in archive.namelist():
        archive.close()
        raise CosimError(f"{path} is not an SSP package: it has no {SSD_NAME} at its root")
    try:
        root = ET.fromstring(archive.read(SSD_NAME))
    except ET.ParseError as exc:
        archive.close()
        raise CosimError(f"{path}: {SSD_NAME} is not well-formed XML: {exc}") from None
    if root.tag != q("ssd:SystemStructureDescription"):
        archive.close()
        raise CosimError(f"{path}: {SSD_NAME} is not an SSP system structure description "
                         f"(root element {root.tag}, expected ssd:SystemStructureDescription "
                         f"in namespace {NS['ssd']})")
    if root.get("version") not in READ_VERSIONS:
        archive.close()
        raise CosimError(f"{path}: SSP version {root.get('version')!r} is not supported "
                         f"(expected one of {', '.join(READ_VERSIONS)})")
    return root, archive


def load_ssp(path, cache=None):
    """The System of an .ssp: its FMUs (extracted into `cache`, by default a folder in the
    temporary directory kept per FMU content), connections, parameter values, and the
    Gauss-Seidel order (document order of the components)."""
    path = Path(path)
    root, archive = read_ssd(path)
    with archive:
        system_node = root.find(q("ssd:System"))
        if system_node is None:
            raise CosimError(f"{path}: {SSD_NAME} has no ssd:System")
        where = f"SSP {path}"
        if system_node.find(q("ssd:ParameterBindings")) is not None:
            raise CosimError(f"{where}: parameter bindings on the system are not supported; "
                             "bind parameters to its components")
        elements = system_node.find(q("ssd:Elements"))
        components = [] if elements is None else list(elements)
        for node in components:
            if node.tag != q("ssd:Component"):
                raise CosimError(f"{where}: element {node.get('name')!r} is a "
                                 f"{local_name(node.tag)}; only FMU components are supported "
                                 "(no nested systems)")
        if not components:
            raise CosimError(f"{where}: the system has no components")
        folder = extract_folder(cache)
        fmus, connectors, parameters = {}, {}, {}
        for node in components:
            name = node.get("name")
            if not name or name in fmus:
                raise CosimError(f"{where}: component names must be given and unique: {name!r}")
            if node.get("type", FMU_TYPE) != FMU_TYPE:
                raise CosimError(f"{where}: component {name} is of type {node.get('type')!r}, "
                                 f"not an FMU ({FMU_TYPE})")
            fmus[name] = component_fmu(archive, node.get("source"), folder, f"{where}, "
                                       f"component {name}")
            connectors[name] = {c.get("name") for c in node.iterfind("ssd:Connectors/"
                                                                     "ssd:Connector", NS)}
            for var, value in component_parameters(archive, node, f"{where}, component {name}"):
                parameters[(name, var)] = value
        connections = [read_connection(c, connectors, where)
                       for c in system_node.iterfind("ssd:Connections/ssd:Connection", NS)]
        tracking = read_tracking(system_node, where)
        check_tracking(tracking, fmus, where)
        robot = read_robot(system_node, where)
        check_robot(robot, fmus, where)
    return System(fmus, connections, list(fmus), parameters, tracking, robot)


def local_name(tag):
    """'{namespace}Name' -> 'Name'."""
    return tag.rpartition("}")[2]


def extract_folder(cache):
    """Where the FMUs of packages are extracted: `cache`, or by default a folder of this user
    in the temporary directory, private to them (mode 0700), so that no other user of the
    machine can put a file there for us to run."""
    if cache:
        return Path(cache)
    uid = os.getuid() if hasattr(os, "getuid") else None
    folder = Path(tempfile.gettempdir()) / (f"t3nwr-ssp-{uid}" if uid is not None
                                            else "t3nwr-ssp")
    folder.mkdir(mode=0o700, exist_ok=True)
    if uid is not None:
        info = folder.lstat()
        if not stat.S_ISDIR(info.st_mode) or info.st_uid != uid or info.st_mode & 0o077:
            raise CosimError(f"the FMU cache {folder} is not a folder private to this user "
                             "(owner and mode 0700): remove it, or set TMPDIR to another "
                             "folder")
    return folder


def component_fmu(archive, source, folder, where):
    """The FMU file of a component: an archive entry (relative to the .ssd, which is at the
    root) extracted into `folder`, or a file: URI or absolute path outside the archive.

    An entry is extracted under its content's SHA-256, so every run and every package with the
    same FMU shares one file; a file found there is reused only when its content still has
    that hash, and written again otherwise."""
    if not source:
        raise CosimError(f"{where}: no source attribute")
    uri = urlparse(source)
    if uri.scheme == "file":
        return existing(Path(unquote(uri.path)), where)
    if uri.scheme and len(uri.scheme) > 1:      # one letter: a Windows drive, not a scheme
        raise CosimError(f"{where}: source {source!r}: only files in the package or file: "
                         "URIs are supported")
    if Path(source).is_absolute():
        return existing(Path(source), where)
    entry = os.path.normpath(unquote(source)).replace(os.sep, "/")
    if entry not in archive.namelist():
        raise CosimError(f"{where}: source {source!r} is not in the package")
    data = archive.read(entry)
    digest = hashlib.sha256(data).hexdigest()
    target = folder / digest / PurePosixPath(entry).name
    if not (target.is_file() and file_digest(target) == digest):
        # written under a temporary name and renamed: two runs may extract at once
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")
        tmp.write_bytes(data)
        tmp.replace(target)
    return target


def file_digest(path):
    """The SHA-256 of a file's content, in hex."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def existing(path, where):
    """`path`, or CosimError when it is not a file."""
    if not path.is_file():
        raise CosimError(f"{where}: FMU file not found: {path}")
    return path


def component_parameters(archive, node, where):
    """[(variable, value), ...] of a component's parameter bindings, in document order (a
    later binding overrides an earlier one, as SSP says)."""
    out = []
    for binding in node.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        kind = binding.get("type", "application/x-ssp-parameter-set")
        if kind != "application/x-ssp-parameter-set":
            raise CosimError(f"{where}: parameter binding of type {kind!r} is not supported")
        if binding.find(q("ssd:ParameterMapping")) is not None:
            raise CosimError(f"{where}: parameter mappings are not supported")
        parameter_set = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
        if parameter_set is None and binding.get("source"):
            parameter_set = external_parameter_set(archive, binding, where)
        if parameter_set is None:
            continue
        prefix = binding.get("prefix", "")
        for parameter in parameter_set.iterfind("ssv:Parameters/ssv:Parameter", NS):
            name = parameter.get("name", "")
            if prefix and name.startswith(prefix):
                name = name[len(prefix):]
            out.append((name, parameter_value(parameter, f"{where}, parameter {name}")))
    return out


def external_parameter_set(archive, binding, where):
    """The ssv:ParameterSet of a binding's .ssv file in the package."""
    source = binding.get("source")
    if binding.get("sourceBase", "SSD") != "SSD":
        raise CosimError(f"{where}: parameter source {source!r}: only sourceBase='SSD' is "
                         "supported")
    entry = os.path.normpath(unquote(source)).replace(os.sep, "/")
    if entry not in archive.namelist():
        raise CosimError(f"{where}: parameter file {source!r} is not in the package")
    try:
        root = ET.fromstring(archive.read(entry))
    except ET.ParseError as exc:
        raise CosimError(f"{where}: parameter file {source!r} is not well-formed XML: "
                         f"{exc}") from None
    if root.tag != q("ssv:ParameterSet"):
        raise CosimError(f"{where}: parameter file {source!r} is not an ssv:ParameterSet")
    return root


def parameter_value(parameter, where):
    """An ssv:Parameter's value as our masters set it: a float (1.0 / 0.0 for a Boolean), the
    text of a String, the item name of an Enumeration."""
    for kind in ("String", "Enumeration"):
        typed = parameter.find(q(f"ssv:{kind}"))
        if typed is not None:
            if typed.get("value") is None:
                raise CosimError(f"{where}: its {kind} has no value")
            return typed.get("value")
    for kind in ("Real", "Integer", "Boolean"):
        typed = parameter.find(q(f"ssv:{kind}"))
        if typed is None:
            continue
        text = (typed.get("value") or "").strip()
        try:
            if kind == "Boolean":
                if text not in ("true", "false", "1", "0"):
                    raise ValueError
                return 1.0 if text in ("true", "1") else 0.0
            return float(int(text)) if kind == "Integer" else float(text)
        except ValueError:
            raise CosimError(f"{where}: {text!r} is not a valid {kind}") from None
    kinds = [local_name(child.tag) for child in parameter]
    raise CosimError(f"{where}: only Real, Integer, Boolean, String and Enumeration values "
                     f"are supported, not {', '.join(kinds) or 'none'}")


def read_connection(node, connectors, where):
    """((start element, connector), (end element, connector)) of an ssd:Connection, checked."""
    start, end = node.get("startElement"), node.get("endElement")
    role = (f"{where}: connection {start}.{node.get('startConnector')} -> "
            f"{end}.{node.get('endConnector')}")
    if not start or not end:
        raise CosimError(f"{role}: connections to the system's own connectors are not "
                         "supported")
    for element, connector in ((start, node.get("startConnector")),
                               (end, node.get("endConnector"))):
        if element not in connectors:
            raise CosimError(f"{role}: no component {element!r}")
        if connectors[element] and connector not in connectors[element]:
            raise CosimError(f"{role}: component {element} declares no connector {connector!r}")
    if any(local_name(child.tag) not in ("ConnectionGeometry", "Annotations")
           for child in node):
        raise CosimError(f"{role}: connection transformations are not supported")
    return (start, node.get("startConnector")), (end, node.get("endConnector"))


def default_experiment(path):
    """(stop, step) of an .ssp's DefaultExperiment; either is None when it does not say
    (the step is read from the Open Simulation Platform's FixedStepAlgorithm annotation)."""
    root, archive = read_ssd(path)
    archive.close()
    experiment = root.find(q("ssd:DefaultExperiment"))
    if experiment is None:
        return None, None
    stop = experiment.get("stopTime")
    step = None
    for annotation in experiment.iterfind("ssd:Annotations/ssc:Annotation", NS):
        algorithm = annotation.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
        if annotation.get("type") == OSP_ANNOTATION and algorithm is not None:
            step = algorithm.get("baseStepSize")
    try:
        return (None if stop is None else float(stop)), (None if step is None else float(step))
    except ValueError:
        raise CosimError(f"SSP {path}: DefaultExperiment stopTime {stop!r} or baseStepSize "
                         f"{step!r} is not a number") from None
