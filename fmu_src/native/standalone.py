"""The Python runtime that a standalone FMU carries (build_fmu.py --standalone).

It goes into the FMU as resources/python/, laid out as a Python installation:

    resources/python/lib/libpython3.X.so.1.0             the build's shared libpython
    resources/python/lib/python3.X/                       its standard library, trimmed
    resources/python/lib/python3.X/site-packages/         what the FMU's code imports

The loader (python_runtime.c, BUNDLED_RUNTIME) loads that libpython in a host with no Python and
starts it with its home there.  The standard library goes without what an FMU never imports
(tests, IDLE, Tk, turtle, ensurepip, lib2to3, the pydoc data, the build's config folder).
The packages are those that importing the FMU's script loads, found by importing it in a child
interpreter of the build's Python: numpy and pythonfmu for every FMU, scipy and osqp (with
theirs) for MPCController.  Each comes whole, with its compiled libraries (numpy.libs, ...)
and its dist-info (importlib.metadata reads it).  libpython needs nothing but the C library.
"""
import json
import subprocess
import sys
import sysconfig
from pathlib import Path

RUNTIME = "resources/python"
STDLIB_LEFT_OUT = {"site-packages", "test", "idlelib", "tkinter", "turtledemo", "ensurepip",
                   "lib2to3", "pydoc_data", "__phello__"}
FILES_LEFT_OUT = {"tests", "test"}      # a package's own tests, at any depth


def libpython():
    """The build's shared libpython (path), or raise RuntimeError for a static build."""
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    path = Path(sysconfig.get_config_var("LIBDIR") or "", soname)
    if not (sysconfig.get_config_var("Py_ENABLE_SHARED") and ".so" in soname and path.is_file()):
        raise RuntimeError("a standalone FMU needs a Python built with a shared libpython "
                           "(Py_ENABLE_SHARED); this one is static")
    return path


def site_entries(script, src):
    """The top-level entries of site-packages (folders or files) that importing the FMU's
    script from `src` loads, with the compiled-library folders and dist-info beside them."""
    site = Path(sysconfig.get_paths()["purelib"])
    code = ("import importlib, json, sys; sys.path.insert(0, sys.argv[1]); "
            "importlib.import_module(sys.argv[2]); "
            "print(json.dumps(sorted({getattr(m, '__file__', None) or '' "
            "for m in list(sys.modules.values())})))")
    result = subprocess.run([sys.executable, "-c", code, str(src), Path(script).stem],
                            capture_output=True, text=True, check=True)
    names = set()
    for file in json.loads(result.stdout.splitlines()[-1]):
        try:
            names.add(Path(file).resolve().relative_to(site.resolve()).parts[0])
        except ValueError:
            continue            # the standard library, or the FMU's own sources
    found = set(names)
    owners = {n.split(".")[0].lower().replace("_", "") for n in names}
    for entry in site.iterdir():
        stem = entry.name.split("-")[0].lower().replace("_", "")
        if entry.name.endswith(".libs") and entry.name[:-5] in names:
            found.add(entry.name)
        elif entry.name.endswith(".dist-info") and stem in owners:
            found.add(entry.name)
    return [site / name for name in sorted(found)]


def tree_files(root, prefix, left_out=frozenset()):
    """{zip entry: bytes} of every file below root, as prefix/..., without the names in
    left_out at root and FILES_LEFT_OUT anywhere below."""
    out = {}
    if root.is_file():
        return {f"{prefix}/{root.name}": root.read_bytes()}
    for path in sorted(root.rglob("*")):
        parts = path.relative_to(root).parts
        if parts[0] in left_out or FILES_LEFT_OUT & set(parts[:-1]) or not path.is_file():
            continue
        out[f"{prefix}/{'/'.join(parts)}"] = path.read_bytes()
    return out


def runtime_files(script, src):
    """{zip entry: bytes} of the runtime of the FMU built from `script` (module docstring)."""
    version = sysconfig.get_python_version()
    lib = f"{RUNTIME}/lib"
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    files = {f"{lib}/{libpython().name}": libpython().read_bytes()}
    left_out = STDLIB_LEFT_OUT | {p.name for p in stdlib.glob("config-*")}
    files.update(tree_files(stdlib, f"{lib}/python{version}", left_out))
    for entry in site_entries(script, src):
        target = f"{lib}/python{version}/site-packages"
        files.update(tree_files(entry, target if entry.is_file() else f"{target}/{entry.name}"))
    return files
