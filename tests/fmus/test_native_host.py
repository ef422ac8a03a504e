"""Our FMUs in a native host and beside stock pythonfmu FMUs: the FMUs' loader
(fmu_src/native/).  A stock pythonfmu FMU does not load in a process without Python, ours does,
with the build's Python and site-packages; a missing libpython is a clear error, not a crash;
in a Python host ours runs beside a stock one, in either order.  (The paper's loop under ecos,
the harness's ecos engine: tests/engines/test_ecos.py.)

The native host is ecos (the co-simulation program that ecospy ships: C++, no Python in the
process); it needs Debian's libtbb12 (.ci/run installs it): without it these tests fail, never
skip.  Everything that loads an FMU runs in a child process (ecos, tests/fmus/fmu_child.py).
"""
import csv
import os
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

import build_fmu
from conftest import run_child
from harness.engines import ecos as ecos_engine

# A tiny stock pythonfmu FMU: which Python runs it, and a counter.
PROBE = textwrap.dedent('''
    import sys
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String


    class Probe(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            import numpy
            self.prefix, self.numpy_file, self.y = sys.prefix, numpy.__file__, 1.0
            for name in ("prefix", "numpy_file"):
                self.register_variable(String(name, causality=Fmi2Causality.output,
                                              variability=Fmi2Variability.discrete))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            self.y += step_size
            return True
''')

# A process that looks like a Python 3.9 host to the loader: a library with the two symbols
# it reads first, loaded RTLD_GLOBAL, then the FMU's binary and fmi2Instantiate.
OLD_PYTHON = textwrap.dedent('''
    int Py_IsInitialized(void) { return 1; }
    const char *Py_GetVersion(void) { return "3.9.18 (main) [GCC 12.2.0]"; }
''')
OLD_PYTHON_HOST = textwrap.dedent('''
    #include <dlfcn.h>
    #include <stdio.h>
    typedef void *(*instantiate_fn)(const char *, int, const char *, const char *, const void *,
                                    int, int);
    int main(int argc, char **argv) {
        (void)argc;
        if (!dlopen(argv[1], RTLD_NOW | RTLD_GLOBAL)) return 2;
        void *fmu = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
        instantiate_fn instantiate = fmu ? (instantiate_fn)dlsym(fmu, "fmi2Instantiate") : NULL;
        if (!instantiate) return 3;
        void *callbacks[5] = {0};
        void *instance = instantiate("old", 1, "", argv[3], callbacks, 0, 0);
        printf("%s\\n", instance ? "instantiated" : "refused");
        return 0;
    }
''')

# A slave that fails: its step raises, and so does every construction after the first.
FRAGILE = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real


    class Fragile(Fmi2Slave):
        made = 0

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            Fragile.made += 1
            if Fragile.made > 1:
                raise RuntimeError("the second one breaks")
            self.y = 1.0
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            return 1 / 0
''')

# A non-Python host in a few lines: dlopen a library and say what happened.
DLOPEN = textwrap.dedent('''
    #include <dlfcn.h>
    #include <stdio.h>
    int main(int argc, char **argv) {
        void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
        printf("%s\\n", h ? "loaded" : dlerror());
        return h ? 0 : 1;
    }
''')


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    """The ecos program, runnable.  Fails with the install hint where libtbb12 is missing."""
    return ecos_engine.runnable_copy(ecos_engine.ecos_program(), tmp_path_factory.mktemp("ecos"))


def fmu_files(path):
    with zipfile.ZipFile(path) as fmu:
        return {name: fmu.read(name) for name in fmu.namelist()}


def write_fmu(path, files):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as fmu:
        for name, data in files.items():
            fmu.writestr(name, data)
    return path


def with_our_binary(script, model, folder):
    """The FMU `pythonfmu build` makes of script (in folder), with our loader in place of its
    Linux binary, as build_fmu.py puts it in: (stock FMU, ours)."""
    (folder / f"{model.lower()}.py").write_text(script)
    r = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", f"{model.lower()}.py",
                        "-d", "."], cwd=folder, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    stock = folder / f"{model}.fmu"
    return stock, build_fmu.native_loader.with_loader(stock, folder / "ours" / f"{model}.fmu")


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    """(stock Probe.fmu from `pythonfmu build`, the same FMU with our loader as build_fmu.py
    puts it in)."""
    return with_our_binary(PROBE, "Probe", tmp_path_factory.mktemp("probe"))


def run_ecos(ecos, fmu, folder, stop=0.01, env=None):
    """ecos simulate on one FMU in folder: (the process, the rows of its CSV as dicts)."""
    folder.mkdir(parents=True, exist_ok=True)
    r = subprocess.run([str(ecos), "simulate", "--path", str(fmu), "--stopTime", str(stop),
                        "--stepSize", "0.001", "-l", "warn"], cwd=folder,
                       env={**os.environ, "TMPDIR": str(folder), **(env or {})},
                       capture_output=True, text=True, timeout=300)
    rows = []
    for path in folder.glob("*.csv"):
        with open(path) as f:
            rows = list(csv.DictReader(f, skipinitialspace=True))
    return r, rows


def test_stock_pythonfmu_binary_does_not_load_without_python(probes, tmp_path):
    """The problem, shown by a C host: pythonfmu's library leaves libpython's symbols to the
    process; our loader has none of them undefined."""
    stock, ours = probes
    (tmp_path / "dlopen.c").write_text(DLOPEN)
    host = tmp_path / "dlopen"
    subprocess.run(["cc", "-o", str(host), str(tmp_path / "dlopen.c"), "-ldl"], check=True)
    for fmu, folder in ((stock, "stock"), (ours, "ours")):
        with zipfile.ZipFile(fmu) as z:
            z.extractall(tmp_path / folder)
    r = subprocess.run([str(host), str(tmp_path / "stock/binaries/linux64/Probe.so")],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "undefined symbol: _Py" in r.stdout, r.stdout
    r = subprocess.run([str(host), str(tmp_path / "ours/binaries/linux64/Probe.so")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "loaded", r.stdout


def test_our_binary_replaces_pythonfmus(probes):
    """Our FMUs carry one Linux binary, the loader, and its Python half in the resources:
    nothing of pythonfmu's export library."""
    files = fmu_files(probes[1])
    assert [n for n in files if n.startswith("binaries/linux64/")] == ["binaries/linux64/Probe.so"]
    assert files["resources/fmi_bridge.py"] == build_fmu.native_loader.BRIDGE.read_bytes()
    assert b"pythonfmu::" not in files["binaries/linux64/Probe.so"]


@pytest.mark.ecos
def test_stock_pythonfmu_fmu_fails_in_ecos(ecos, probes, tmp_path):
    r, rows = run_ecos(ecos, probes[0], tmp_path)
    assert r.returncode != 0 and not rows


@pytest.mark.ecos
def test_our_fmu_runs_in_ecos_with_the_build_python(ecos, probes, tmp_path):
    """In a fresh non-Python process the loader starts the Python that built the FMU (the
    venv's, when built from one), with that interpreter's site-packages; ecos exits cleanly."""
    r, rows = run_ecos(ecos, probes[1], tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert len(rows) == 10 and float(rows[-1]["instance::y[REAL]"]) == pytest.approx(1.009)
    assert rows[-1]["instance::prefix[STR]"] == sys.prefix
    assert rows[-1]["instance::numpy_file[STR]"].startswith(sys.prefix)


@pytest.mark.ecos
def test_missing_libpython_is_a_clear_error_not_a_crash(ecos, probes, tmp_path):
    r, _ = run_ecos(ecos, probes[1], tmp_path, env={"T3NWR_LIBPYTHON": "/nonexistent/libpython3.so"})
    assert r.returncode >= 0, f"ecos died of signal {-r.returncode}"
    assert "cannot load the Python runtime named by T3NWR_LIBPYTHON" in r.stderr, r.stderr


@pytest.mark.ecos
def test_static_python_build_is_a_clear_error(ecos, probes, tmp_path, monkeypatch):
    """A build by a Python without libpython (Py_ENABLE_SHARED=0) records none; in a host
    without Python the loader says so and how to go on."""
    real = build_fmu.native_loader.sysconfig.get_config_var
    monkeypatch.setattr(build_fmu.native_loader.sysconfig, "get_config_var",
                        lambda name: 0 if name == "Py_ENABLE_SHARED" else real(name))
    runtime = build_fmu.native_loader.python_runtime()
    monkeypatch.undo()
    assert runtime["libpython"] == "" and runtime["soname"] == ""
    files = fmu_files(probes[1])
    files["binaries/linux64/Probe.so"] = build_fmu.native_loader.compile_loader("Probe", runtime)
    fmu = write_fmu(tmp_path / "ProbeStatic.fmu", files)
    r, _ = run_ecos(ecos, fmu, tmp_path / "run")
    assert r.returncode >= 0, f"ecos died of signal {-r.returncode}"
    assert "without a shared libpython" in r.stderr and "T3NWR_LIBPYTHON" in r.stderr, r.stderr


@pytest.mark.parametrize("order", ["ours-first", "stock-first"])
def test_our_fmu_beside_a_stock_one_in_a_python_host(dist, probes, order):
    """In a Python process the loader uses that process's interpreter, beside a stock FMU."""
    out = run_child("beside_stock", dist, probes[0], order)
    assert all(s == [0, 0] for s in out["statuses"]), out["statuses"]
    assert out["y"] == pytest.approx(1.02) and all(np.isfinite(out["u"]))
    assert out["prefix"] == out["host_prefix"]


@pytest.mark.slow
def test_an_exception_in_the_slave_is_an_error_status_with_its_message(dist, tmp_path):
    """An exception escaping the slave ends its call with fmi2Error and a message that says
    what and where; a reset whose construction fails leaves an instance that refuses calls
    with a message, until it is reset again or freed, and the host goes on."""
    _, fragile = with_our_binary(FRAGILE, "Fragile", tmp_path)
    out = run_child("failing_slave", dist, fragile)
    assert out["statuses"] == {"step": 3, "reset": 3, "step after": 3, "get after": 3,
                               "reset again": 3}
    text = "\n".join(out["messages"])
    assert "ZeroDivisionError: division by zero" in text and "fragile.py" in text, text
    assert "RuntimeError: the second one breaks" in text, text
    assert "has no model (its last fmi2Reset failed)" in text, text


def test_a_python_older_than_3_10_in_the_process_is_refused_with_its_version(probes, tmp_path):
    """The loader reads the version of the Python it finds before it calls anything else."""
    (tmp_path / "python39.c").write_text(OLD_PYTHON)
    (tmp_path / "host.c").write_text(OLD_PYTHON_HOST)
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(tmp_path / "libpython39.so"),
                    str(tmp_path / "python39.c")], check=True)
    subprocess.run(["cc", "-o", str(tmp_path / "host"), str(tmp_path / "host.c"), "-ldl"],
                   check=True)
    with zipfile.ZipFile(probes[1]) as fmu:
        fmu.extractall(tmp_path / "probe")
    r = subprocess.run([str(tmp_path / "host"), str(tmp_path / "libpython39.so"),
                        str(tmp_path / "probe/binaries/linux64/Probe.so"),
                        (tmp_path / "probe/resources").as_uri()],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "refused", (r.returncode, r.stdout)
    assert "the Python in this process is 3.9; this FMU needs Python 3.10 or newer" in r.stderr
