"""Build the native loader (fmu_loader.c, python_runtime.c): each FMU's Linux binary.

The loader, compiled with `cc` for this model, takes the place of pythonfmu's export library
as binaries/linux64/<model>.so: it is our FMI layer over the slave class, and finds or loads
the Python runtime (python_runtime.c).  Used by build_fmu.py.
"""
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "fmu_loader.c"
# the Python runtime it finds or starts (python_runtime.h declares it)
RUNTIME_SOURCE = SOURCE.with_name("python_runtime.c")
# the loader's Python half, which goes into the FMU's resources beside the slave's script
BRIDGE = Path(__file__).resolve().parent / "fmi_bridge.py"


def python_runtime():
    """What the loader records of the Python that runs this build: its interpreter (not
    resolved: a venv's bin/python is what makes its pyvenv.cfg count), its shared libpython
    ('' for a static build), that library's soname, the version and the standard library's
    folder."""
    version = sysconfig.get_python_version()
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    shared = bool(sysconfig.get_config_var("Py_ENABLE_SHARED")) and ".so" in soname
    libpython = str(Path(libdir) / soname) if shared and Path(libdir, soname).is_file() else ""
    return {"executable": sys.executable, "libpython": libpython,
            "soname": soname if shared else "", "version": version,
            "stdlib": sysconfig.get_paths()["stdlib"]}


def c_string(text):
    """A C string literal for any text (paths may hold anything but NUL)."""
    out = []
    for byte in text.encode():
        char = chr(byte)
        out.append(char if 32 <= byte < 127 and char not in '"\\?' else f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


# warnings are errors: the loader is small, and a warning in it is a bug until shown otherwise
# -z nodelete: Python objects point into the loader (fmu_loader.c), so it is never unloaded
CFLAGS = ("-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden",
          "-Wl,-z,nodelete")


# where a standalone FMU's runtime is, from the loader's folder binaries/linux64/
BUNDLED_RUNTIME = "../../resources/python"


def compile_loader(model, runtime=None, extra_flags=(), standalone=False):
    """The loader's shared library for `model` (bytes), built with cc.  extra_flags go after
    CFLAGS (tests/native/sanitizer_checks.py builds it with AddressSanitizer so); standalone:
    the FMU carries its runtime (fmu_src/native/standalone.py)."""
    cc = shutil.which("cc")
    if cc is None:
        raise RuntimeError("building the FMUs needs a C compiler on PATH as `cc` (for the "
                           "loader that lets non-Python hosts load them, fmu_src/native/): "
                           "install one, e.g. `apt-get install gcc`")
    runtime = runtime or python_runtime()
    config = {"LIBPYTHON": c_string(runtime["libpython"]),
              "LIBPYTHON_SONAME": c_string(runtime["soname"]),
              "PYTHON_EXECUTABLE": c_string(runtime["executable"]),
              "PYTHON_VERSION": c_string(runtime["version"]),
              "PYTHON_STDLIB": c_string(runtime.get("stdlib", "")),
              "BUNDLED_RUNTIME": c_string(BUNDLED_RUNTIME if standalone else "")}
    with tempfile.TemporaryDirectory(prefix="t3nwr_loader_") as tmp:
        header = Path(tmp) / "loader_config.h"
        header.write_text("".join(f"#define {k} {v}\n" for k, v in config.items()))
        out = Path(tmp) / f"{model}.so"
        cmd = [cc, *CFLAGS, *extra_flags, "-include", str(header), "-o", str(out), str(SOURCE),
               str(RUNTIME_SOURCE), "-ldl", "-lpthread"]
        result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"compiling the FMU loader failed ({' '.join(cmd)}):\n"
                               f"{result.stderr}")
        return out.read_bytes()


def replace_linux_binary(files, model, runtime=None, standalone=False):
    """In {zip entry: bytes} of a pythonfmu FMU, put the loader in place of pythonfmu's Linux
    binary, and its Python half into the resources.  Does nothing off Linux or without a Linux
    binary."""
    binary = f"binaries/linux64/{model}.so"
    if not sys.platform.startswith("linux") or binary not in files:
        return files
    files = dict(files)
    files[binary] = compile_loader(model, runtime, standalone=standalone)
    files[f"resources/{BRIDGE.name}"] = BRIDGE.read_bytes()
    return files


def with_loader(fmu, out):
    """Write to `out` a copy of the pythonfmu FMU file `fmu` with the loader in place of its
    Linux binary (replace_linux_binary); returns out."""
    with zipfile.ZipFile(fmu) as src:
        files = {name: src.read(name) for name in src.namelist()}
    files = replace_linux_binary(files, Path(fmu).stem)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, data in files.items():
            dst.writestr(name, data)
    return Path(out)
