"""Build every FMU of the project into dist/ (or --out DIR) and validate each.

    python build_fmu.py [--out DIR] [--force] [--standalone] [--model NAME ...]

--standalone builds FMUs that carry their own Python runtime in resources/python/ (the
build's libpython, its standard library and the packages the FMU imports:
fmu_src/native/standalone.py), into dist/standalone/ by default; a host with no Python runs
them.  --model builds only the FMUs named.

Each FMU is built by pythonfmu from its script in fmu_src/ with the algorithm package t3nwr
and the shared wrapper base bundled in its resources.  Then the model description gets what
pythonfmu leaves out: unit definitions and units on every Real, and
ModelStructure/InitialUnknowns.  `fmpy validate` must then report no problem.  An FMU whose
bundled sources match fmu_src/ (a hash kept in its resources) is not rebuilt.
"""
import argparse
import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"


def _load_native(name):
    """fmu_src/native/<name>.py, by path (fmu_src is not a package on sys.path)."""
    spec = importlib.util.spec_from_file_location(f"t3nwr_native_{name}",
                                                  SRC / "native" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


native_loader = _load_native("loader")
standalone_runtime = _load_native("standalone")
STANDALONE_DIST = ROOT / "dist" / "standalone"
DIST = ROOT / "dist"
# script in fmu_src -> model name (the class pythonfmu finds in it)
FMUS = {"t3_controller_fmu.py": "T3Controller", "nwr_plant_fmu.py": "NWRPlant",
        "sensor_fmu.py": "Sensor", "actuator_fmu.py": "Actuator",
        "smc_controller_fmu.py": "SMCController", "mpc_controller_fmu.py": "MPCController",
        "t3flc_controller_fmu.py": "T3FLCController",
        "t3_unicycle_controller_fmu.py": "T3UnicycleController",
        "kanayama_controller_fmu.py": "KanayamaController",
        "diffdrive_plant_fmu.py": "DiffDrivePlant", "trajectory_fmu.py": "Trajectory"}
# the FMUs of the robot's loop (pose and twist), apart from the chained-form loop's
ROBOT_MODELS = ("T3UnicycleController", "KanayamaController", "DiffDrivePlant", "Trajectory")
SHARED = ("t3nwr", "nwr_fmu_base.py", "sampled_controller_base.py", "value_cache.py",
          "t3_parameters.py", "robot_fmu_base.py")
HASH_ENTRY = "resources/source_hash.txt"
# the SI base-unit exponents of the units our FMUs use
UNITS = {"1": {}, "s": {"s": "1"}, "1/s": {"s": "-1"}, "1/s2": {"s": "-2"}, "s2": {"s": "2"},
         "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"},
         "rad/s2": {"rad": "1", "s": "-2"}, "rad/s3": {"rad": "1", "s": "-3"},
         "m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}, "m/s2": {"m": "1", "s": "-2"},
         "1/m": {"m": "-1"}, "1/m2": {"m": "-2"}}


def source_hash():
    """Hash of every file that goes into the FMUs (and of this build script)."""
    digest = hashlib.sha256()
    files = [SRC / name for name in FMUS] + [Path(__file__).resolve()]
    files += sorted((SRC / "t3nwr").rglob("*.py")) + [SRC / name for name in SHARED[1:]]
    files += sorted((SRC / "native").glob("*.[chp]*"))
    for path in files:
        digest.update(path.relative_to(ROOT).as_posix().encode())
        digest.update(path.read_bytes())
    # the loader records the Python that builds: another interpreter means another build
    digest.update(repr(sorted(native_loader.python_runtime().items())).encode())
    return digest.hexdigest()


def is_current(fmu_path, digest):
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            return zf.read(HASH_ENTRY).decode() == digest
    except (OSError, KeyError, zipfile.BadZipFile):
        return False


def slave_info(script):
    """The slave of a script as its add_real calls describe it: ({variable: unit},
    {output: [inputs it depends on directly]})."""
    sys.path.insert(0, str(SRC))
    try:
        module = importlib.import_module(Path(script).stem)
        slave = getattr(module, FMUS[script])(instance_name="build")
        return slave.units, slave.depends
    finally:
        sys.path.remove(str(SRC))


def complete_model_description(xml_bytes, units, depends, standalone=False):
    """Add UnitDefinitions, a unit on each Real, the direct dependencies of each output
    (ModelStructure/Outputs) and ModelStructure/InitialUnknowns; a standalone FMU needs no
    execution tool (it carries its Python)."""
    root = ET.fromstring(xml_bytes)
    if standalone:
        root.find("CoSimulation").set("needsExecutionTool", "false")
    unit_defs = ET.Element("UnitDefinitions")
    for name in sorted(set(units.values())):
        unit = ET.SubElement(unit_defs, "Unit", name=name)
        if UNITS[name]:
            ET.SubElement(unit, "BaseUnit", UNITS[name])
    root.insert(list(root).index(root.find("CoSimulation")) + 1, unit_defs)
    outputs, index_of = [], {}
    for index, var in enumerate(root.find("ModelVariables"), start=1):
        index_of[var.get("name")] = index
        real = var.find("Real")
        if real is not None:
            real.set("unit", units[var.get("name")])
        if var.get("causality") == "output":
            outputs.append(index)
    structure = root.find("ModelStructure")
    names = {i: n for n, i in index_of.items()}
    for unknown in structure.find("Outputs"):
        inputs = depends[names[int(unknown.get("index"))]]
        unknown.set("dependencies", " ".join(str(index_of[n]) for n in inputs))
        unknown.set("dependenciesKind", " ".join("dependent" for _ in inputs))
    initial = ET.SubElement(structure, "InitialUnknowns")
    for index in outputs:       # outputs are calculated at initialisation from the parameters
        ET.SubElement(initial, "Unknown", index=str(index))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_one(script, out_dir, digest, standalone=False):
    from pythonfmu import FmuBuilder

    with tempfile.TemporaryDirectory(prefix="t3nwr_build_") as tmp:
        raw = FmuBuilder.build_FMU(SRC / script, dest=tmp,
                                   project_files=[SRC / name for name in SHARED],
                                   canGetAndSetFMUstate=True,
                                   # the loader serialises a state by the slave's
                                   # _fmu_state_to_bytes (JSON): docs/fmi-notes.md
                                   canSerializeFMUstate=True)
        target = Path(out_dir) / raw.name
        # written beside the target and moved into place: a process that reads the FMU, or
        # builds it at the same time, never sees a half-written file
        partial = target.with_name(f".{target.name}.{os.getpid()}.partial")
        units, depends = slave_info(script)
        with zipfile.ZipFile(raw) as src:
            files = {item.filename: src.read(item.filename) for item in src.infolist()}
        files["modelDescription.xml"] = complete_model_description(
            files["modelDescription.xml"], units, depends, standalone)
        # the Linux binary becomes a loader that finds the Python runtime itself
        files = native_loader.replace_linux_binary(files, FMUS[script], standalone=standalone)
        if standalone:
            files.update(standalone_runtime.runtime_files(SRC / script, SRC))
        files[HASH_ENTRY] = digest.encode()
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
            for name, data in files.items():
                dst.writestr(name, data)
        os.replace(partial, target)
    return target


def validate(fmu_path):
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(fmu_path))
    if problems:
        raise RuntimeError(f"{fmu_path.name} fails validation:\n  " + "\n  ".join(problems))


def build_all(out_dir=DIST, force=False, report_current=True, standalone=False, models=None):
    """Build (when missing, stale or forced) and validate every FMU (or those of `models`);
    return their paths.  Prints what it built and, with report_current, what was up to date.
    standalone: FMUs that carry their Python runtime."""
    unknown = set(models or ()) - set(FMUS.values())
    if unknown:
        raise ValueError(f"--model {', '.join(sorted(unknown))}: not one of "
                         f"{', '.join(FMUS.values())}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    digest, paths = source_hash() + ("-standalone" if standalone else ""), []
    for script, model in FMUS.items():
        if models and model not in models:
            continue
        path = out_dir / f"{model}.fmu"
        if force or not is_current(path, digest):
            path = build_one(script, out_dir, digest, standalone)
            validate(path)
            print(f"built {path} ({path.stat().st_size // 1024} KiB), fmpy validate: no problems")
        elif report_current:
            print(f"up to date: {path}")
        paths.append(path)
    return paths


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="output folder (default dist/, or dist/standalone/)")
    ap.add_argument("--force", action="store_true", help="rebuild even when up to date")
    ap.add_argument("--standalone", action="store_true",
                    help="FMUs that carry their Python runtime (default out: dist/standalone/)")
    ap.add_argument("--model", action="append", metavar="NAME",
                    help="build only this FMU (repeatable)")
    args = ap.parse_args(argv)
    out = args.out or (STANDALONE_DIST if args.standalone else DIST)
    try:
        build_all(out, force=args.force, standalone=args.standalone, models=args.model)
    except (RuntimeError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
