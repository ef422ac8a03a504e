"""Build every FMU of the project into dist/ (or --out DIR) and validate each.

    python build_fmu.py [--out DIR] [--force] [--standalone] [--model NAME ...]
    t3nwr build [--out DIR] [--force] [--standalone] [--model NAME ...]    (installed)

dist/ is the checkout's in a checkout, else that of the current folder (default_out).

--standalone builds FMUs that carry their own Python runtime in resources/python/ (the
build's libpython, its standard library and the packages the FMU imports:
fmu_src/native/standalone.py), into dist/standalone/ by default; a host with no Python runs
them.  --model builds only the FMUs named.

Each FMU is built by pythonfmu from its script in fmu_src/, with the two packages the script
imports, the mathematics (t3nwr) and the slaves' shared code (t3nwr_fmu), bundled whole in its
resources beside it, where the script imports them as it does from an installed t3nwr.  Then
the model description gets what pythonfmu leaves out: unit definitions and units on every
Real, and ModelStructure/InitialUnknowns.  `fmpy validate` must then report no problem.  An
FMU whose bundled sources match fmu_src/ (a hash kept in its resources) is not rebuilt.
"""
import argparse
import hashlib
import importlib
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmu_src
import t3nwr
import t3nwr_fmu
from fmu_src.native import loader as native_loader
from fmu_src.native import standalone as standalone_runtime

ROOT = Path(__file__).resolve().parent
# the sources, wherever this t3nwr is: a checkout (t3nwr/ and t3nwr_fmu/ inside fmu_src/) or
# an installed wheel (fmu_src/, t3nwr/ and t3nwr_fmu/ side by side in site-packages)
SRC = Path(fmu_src.__file__).resolve().parent
# the packages every FMU carries whole in its resources, by name
BUNDLED = {"t3nwr": Path(t3nwr.__file__).resolve().parent,
           "t3nwr_fmu": Path(t3nwr_fmu.__file__).resolve().parent}
# a source checkout: pyproject.toml beside this file (an installed wheel has none)
CHECKOUT = (ROOT / "pyproject.toml").is_file()


def default_out():
    """Where the FMUs are built and looked up when no folder is named: dist/ of the checkout
    in a checkout, as always; an installed t3nwr, whose own folder is site-packages and never
    written, uses dist/ of the current folder.

    The current folder, not a user cache: the FMUs are what a user hands to other tools, so
    they go where the user sees them, as the results do (--out); and each records the Python
    that built it (native/loader.py), so one cache shared by every environment would have them
    rebuild each other's FMUs.  A run from another folder builds its own once; --out (and
    cosim's --fmus, or T3NWR_FMU_FOLDER) name one folder for all.
    """
    return ROOT / "dist" if CHECKOUT else Path.cwd() / "dist"


DIST = default_out()
STANDALONE_DIST = DIST / "standalone"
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
HASH_ENTRY = "resources/source_hash.txt"
# the SI base-unit exponents of the units our FMUs use
UNITS = {"1": {}, "s": {"s": "1"}, "1/s": {"s": "-1"}, "1/s2": {"s": "-2"}, "s2": {"s": "2"},
         "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"},
         "rad/s2": {"rad": "1", "s": "-2"}, "rad/s3": {"rad": "1", "s": "-3"},
         "m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}, "m/s2": {"m": "1", "s": "-2"},
         "1/m": {"m": "-1"}, "1/m2": {"m": "-2"}}


def bundled_files():
    """{path in an FMU's resources: file} of the packages every FMU carries (BUNDLED), their
    modules only."""
    return {f"{name}/{path.relative_to(root).as_posix()}": path
            for name, root in BUNDLED.items() for path in sorted(root.rglob("*.py"))}


def hashed_files():
    """[(name, file)] of every file that goes into the FMUs, and of this build script, each
    named by its place in a checkout (fmu_src/t3nwr/...), so that a checkout and an installed
    wheel, whose t3nwr/ is beside fmu_src/, hash alike."""
    files = [(f"fmu_src/{name}", SRC / name) for name in FMUS]
    files.append(("build_fmu.py", Path(__file__).resolve()))
    files += [(f"fmu_src/{name}", path) for name, path in bundled_files().items()]
    files += [(f"fmu_src/native/{path.name}", path)
              for path in sorted((SRC / "native").glob("*.[chp]*"))]
    return files


def source_hash():
    """Hash of every file that goes into the FMUs (and of this build script), and of the
    Python that builds them."""
    digest = hashlib.sha256()
    for name, path in hashed_files():
        digest.update(name.encode())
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
    module = importlib.import_module(f"fmu_src.{Path(script).stem}")
    slave = getattr(module, FMUS[script])(instance_name="build")
    return slave.units, slave.depends


def stage_sources(script, folder):
    """Lay out in `folder` the FMU's own files as its resources hold them: the script and the
    packages it carries (only their .py files, as hashed, wherever this t3nwr is installed);
    returns `folder`."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(SRC / script, folder / script)
    for name, path in bundled_files().items():
        target = folder / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    return folder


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
        staged = stage_sources(script, Path(tmp) / "sources")
        raw = FmuBuilder.build_FMU(SRC / script, dest=Path(tmp) / "raw",
                                   project_files=[staged / name for name in BUNDLED],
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
            files.update(standalone_runtime.runtime_files(staged / script, staged))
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
