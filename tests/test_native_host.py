"""Our FMUs in a native host and beside stock pythonfmu FMUs.

* ecos (the co-simulation program that ecospy ships: C++, no Python in the process) runs the
  paper's loop through `harness/cosim.py --engine ecos`, against our two masters.
* The FMUs' loader (fmu_src/native/): a stock pythonfmu FMU does not load in a process without
  Python, ours does, with the build's Python and site-packages; a missing libpython is a clear
  error, not a crash; in a Python host ours runs beside a stock one, in either order.

ecos needs Debian's libtbb12 (.ci/run installs it): without it these tests fail, never skip.
Everything that loads an FMU runs in a child process (ecos, cosim.py, tests/fmu_child.py).
"""
import csv
import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

import build_fmu
from conftest import ROOT, run_child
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


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    """(stock Probe.fmu from `pythonfmu build`, the same FMU with our loader as build_fmu.py
    puts it in)."""
    folder = tmp_path_factory.mktemp("probe")
    (folder / "probe.py").write_text(PROBE)
    r = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", "probe.py", "-d", "."],
                       cwd=folder, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    stock = folder / "Probe.fmu"
    ours = build_fmu.native_loader.replace_linux_binary(fmu_files(stock), "Probe")
    return stock, write_fmu(folder / "ProbeLoader.fmu", ours)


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


def test_build_finds_pythonfmus_interpreter_state(probes):
    """The exit containment needs the offset of pythonfmu's global interpreter state: a
    pythonfmu library without that symbol would silently lose it."""
    real = fmu_files(probes[1])["binaries/linux64/Probe_pythonfmu.so"]
    loader = build_fmu.native_loader
    assert loader.symbol_offset(real, loader.PYSTATE_SYMBOL) > 0


def test_stock_pythonfmu_fmu_fails_in_ecos(ecos, probes, tmp_path):
    r, rows = run_ecos(ecos, probes[0], tmp_path)
    assert r.returncode != 0 and not rows


def test_our_fmu_runs_in_ecos_with_the_build_python(ecos, probes, tmp_path):
    """In a fresh non-Python process the loader starts the Python that built the FMU (the
    venv's, when built from one), with that interpreter's site-packages; ecos exits cleanly."""
    r, rows = run_ecos(ecos, probes[1], tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert len(rows) == 10 and float(rows[-1]["instance::y[REAL]"]) == pytest.approx(1.009)
    assert rows[-1]["instance::prefix[STR]"] == sys.prefix
    assert rows[-1]["instance::numpy_file[STR]"].startswith(sys.prefix)


def test_missing_libpython_is_a_clear_error_not_a_crash(ecos, probes, tmp_path):
    r, _ = run_ecos(ecos, probes[1], tmp_path, env={"T3NWR_LIBPYTHON": "/nonexistent/libpython3.so"})
    assert r.returncode >= 0, f"ecos died of signal {-r.returncode}"
    assert "cannot load the Python runtime named by T3NWR_LIBPYTHON" in r.stderr, r.stderr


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
    files["binaries/linux64/Probe.so"] = build_fmu.native_loader.compile_loader(
        "Probe", files["binaries/linux64/Probe_pythonfmu.so"], runtime)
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


# ---- the paper's loop: ecos against our masters ----

# ecos's CSV has six decimals: values agree with our Jacobi master to its rounding
CSV_RESOLUTION = 1e-6
# Jacobi against Gauss-Seidel: the plant sees u one step later (h = 1 ms).  That shifts x by
# about h max|u| = 6.3e-3 (|u2| <= 6.3); measured 6.9e-3 in x3 and e3.  Three times that:
COUPLING_TOLERANCE = 0.02
STATES = [f"plant.x{i}" for i in (1, 2, 3)] + [f"controller.e{i}" for i in (1, 2, 3)]


def read_results(folder):
    data = np.genfromtxt(folder / "results.csv", delimiter=",", names=True)
    with open(folder / "results.csv") as f:
        columns = next(csv.reader(f))[1:]
    return data, columns, json.loads((folder / "metrics.json").read_text())


def paper_config(dist, folder):
    """The paper's system file, on the session's FMUs."""
    text = (ROOT / "harness" / "configs" / "paper.toml").read_text()
    for model in ("NWRPlant", "T3Controller"):
        text = text.replace(f'"{model}.fmu"', f'"{dist / model}.fmu"')
    (folder / "paper.toml").write_text(text)
    return folder / "paper.toml"


@pytest.fixture(scope="module")
def paper_runs(dist, tmp_path_factory):
    """cosim.py, 20 s at 1 ms, on the session's FMUs: ecos, and our two masters."""
    folder = tmp_path_factory.mktemp("paper")
    config = paper_config(dist, folder)
    runs = {}
    for name, engine in (("ecos", ["--engine", "ecos"]),
                         ("jacobi", ["--engine", "fmpy", "--master", "jacobi"]),
                         ("gauss-seidel", ["--engine", "fmpy", "--master", "gauss-seidel"])):
        out = folder / name
        r = subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), *engine,
                            "--config", str(config), "--out", str(out), "--no-plots",
                            "--no-progress"], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, f"{name}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        runs[name] = read_results(out)
    return runs


def test_ecos_run_is_complete_in_our_layout(paper_runs):
    data, columns, metrics = paper_runs["ecos"]
    _, fmpy_columns, _ = paper_runs["jacobi"]
    assert columns == fmpy_columns
    assert len(data) == 20001 and data["time"][-1] == pytest.approx(20.0)
    assert metrics["engine"] == "ecos" and metrics["master"] == "jacobi"
    assert metrics["ended"] == "completed" and metrics["steps"] == 20000
    assert 0 < metrics["wall_s"] <= metrics["ecos_process_s"]


def test_ecos_couples_as_our_jacobi_master(paper_runs):
    """ecos's fixed-step algorithm is Jacobi: the same trajectories as our Jacobi master, to
    the resolution of ecos's CSV."""
    ecos, jacobi = paper_runs["ecos"][0], paper_runs["jacobi"][0]
    for name in ecos.dtype.names[1:]:
        gap = np.abs(ecos[name] - jacobi[name])
        assert gap.max() <= CSV_RESOLUTION + 1e-12 * np.abs(jacobi[name]).max(), name


def test_ecos_is_within_the_coupling_gap_of_gauss_seidel(paper_runs):
    ecos, gs = paper_runs["ecos"][0], paper_runs["gauss-seidel"][0]
    for name in STATES:
        column = name.replace(".", "")
        assert np.abs(ecos[column] - gs[column]).max() < COUPLING_TOLERANCE, name


@pytest.mark.parametrize("master", ["jacobi", "gauss-seidel"])
def test_ecos_rmse_within_2_percent_of_our_masters(paper_runs, master):
    ecos, theirs = paper_runs["ecos"][2]["rmse"], paper_runs[master][2]["rmse"]
    for key in ("x1e", "x2e", "x3e"):
        assert ecos[key] == pytest.approx(theirs[key], rel=0.02), key


def test_ecos_tracks_after_10_s(paper_runs):
    data = paper_runs["ecos"][0]
    late = data["time"] >= 10.0
    for i in (1, 2, 3):
        assert np.abs(data[f"controllere{i}"][late]).max() < 0.1


def test_ecos_failure_names_the_fmu_and_time_and_keeps_rows(dist, tmp_path):
    config = paper_config(dist, tmp_path)
    r = subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), "--engine", "ecos",
                        "--config", str(config), "--stop", "0.2", "--set", "controller.k=-1",
                        "--out", str(tmp_path / "out"), "--no-plots"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    # the plant fails in the same step (the controller's u is NaN): ecos steps both at once
    assert "controller: fmi2DoStep(t = 0 s) returned fmi2Discard" in metrics["ended"]
    assert "parameter k" in metrics["ended"]
    assert metrics["rows"] == 1 and metrics["last_time"] == 0.0


def test_ecos_rows_stream_and_ctrl_c_keeps_them(dist, tmp_path):
    """Rows reach results.csv while ecos runs; Ctrl-C stops ecos and finishes both files."""
    import signal
    import time

    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, str(ROOT / "harness" / "cosim.py"), "--engine",
                                "ecos", "--config", str(paper_config(dist, tmp_path)),
                                "--out", str(out), "--no-plots", "--no-progress"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        rows, deadline = 0, time.monotonic() + 120
        while rows < 200 and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.2)
            if (out / "results.csv").exists():
                rows = len((out / "results.csv").read_text().splitlines()) - 1
        assert rows >= 200, "no rows streamed while ecos ran"
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, stdout + stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ended"].startswith("interrupted (Ctrl-C) at t = ")
    kept = np.genfromtxt(out / "results.csv", delimiter=",", names=True)
    assert len(kept) == metrics["rows"] >= rows and kept["time"][-1] == metrics["last_time"]


def test_ecos_passes_a_feedthrough_fmus_value_on_one_step_late(dist, tmp_path):
    """ecos transfers the connections once per step: the Sensor's output (which follows its
    input directly) reaches the controller one step later, so the controller sees x(t - h)
    where our Jacobi master, which sets inputs in feedthrough order, gives it x(t)."""
    text = (ROOT / "harness" / "configs" / "sensor_actuator.toml").read_text()
    for model in ("NWRPlant", "T3Controller", "Sensor", "Actuator"):
        text = text.replace(f'"{model}.fmu"', f'"{dist / model}.fmu"')
    (tmp_path / "sa.toml").write_text(text)
    seen = {}
    for name, engine in (("ecos", ["--engine", "ecos"]), ("jacobi", ["--master", "jacobi"])):
        r = subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), *engine,
                            "--config", str(tmp_path / "sa.toml"), "--stop", "0.2",
                            "--out", str(tmp_path / name), "--no-plots", "--no-progress"],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        data = read_results(tmp_path / name)[0]
        seen[name] = (data["controllere1"] + data["controllerx1d"], data["plantx1"])
    measured, x1 = seen["ecos"]
    assert np.abs(measured[1:] - x1[:-1]).max() <= 2 * CSV_RESOLUTION
    assert np.abs(measured - x1).max() > 1e-3
    measured, x1 = seen["jacobi"]
    assert np.abs(measured - x1).max() < 1e-12
