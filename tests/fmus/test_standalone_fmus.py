"""Standalone FMUs (build_fmu.py --standalone) the way a toolchain uses them: a native FMI
host written in C (tests/native/fmi_host.c, no Python in it) runs NWRPlant and T3Controller in
the paper's loop in a mount namespace where every Python installation of the machine is hidden
under an empty tmpfs, with an empty environment (`unshare -m`, `env -i`).  The same host runs
the ordinary FMUs beside, with Python there: the trajectories must be the same to the bit."""
import importlib.util
import glob
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT

NATIVE = ROOT / "tests" / "native"
PAPER_HOST = ROOT / "harness" / "benchmark" / "native" / "paper_host.c"     # the bench's too
STEPS = 2000


def native_helpers():
    """tests/native/sanitizer_checks.py's helpers (the host's arguments, extraction)."""
    spec = importlib.util.spec_from_file_location("sanitizer_checks",
                                                  NATIVE / "sanitizer_checks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


helpers = native_helpers()


def python_installations():
    """The folders and files of every Python on this machine: the running interpreter's
    prefixes (a venv's and its base), pyenv's versions, the system's."""
    folders = {sys.prefix, sys.base_prefix, sys.exec_prefix, str(Path.home() / ".pyenv")}
    folders |= set(glob.glob("/usr/lib/python3*")) | set(glob.glob("/usr/local/lib/python3*"))
    files = set(glob.glob("/usr/lib/*/libpython3*")) | set(glob.glob("/usr/bin/python3*"))
    files |= set(glob.glob("/usr/local/bin/python3*")) | set(glob.glob("/usr/local/lib/libpython3*"))
    folders = sorted(f for f in folders if Path(f).is_dir())
    outer = [f for f in folders if not any(f != o and f.startswith(o + "/") for o in folders)]
    return outer, sorted(f for f in files if Path(f).is_file())


def hidden(cmd):
    """cmd run in a new mount namespace with every Python hidden and no environment."""
    folders, files = python_installations()
    # files first: some are links into the folders, which dangle once those are hidden
    script = "".join(f"mount --bind /dev/null '{f}' && " for f in files)
    script += "".join(f"mount -t tmpfs tmpfs '{f}' && " for f in folders)
    script += "exec env -i " + " ".join(f"'{c}'" for c in cmd)
    assert shutil.which("unshare"), "unshare is needed (util-linux)"
    return ["unshare", "-m", "sh", "-c", script]


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    out = tmp_path_factory.mktemp("host")
    return helpers.compile_c(out / "fmi_host", NATIVE / "fmi_host.c", "-ldl", "-lpthread",
                             "-lm")


def run_host(host, folders, wrap=lambda cmd: cmd):
    cmd = [str(c) for c in [host, STEPS, *helpers.host_arguments(folders)]]
    r = subprocess.run(wrap(cmd), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"exit {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    return helpers.assert_host_ran(r, STEPS), r


@pytest.mark.slow
def test_the_standalone_fmus_carry_their_python_and_say_so(standalone):
    with zipfile.ZipFile(standalone / "T3Controller.fmu") as fmu:
        names = set(fmu.namelist())
        description = fmu.read("modelDescription.xml").decode()
    assert any(n.startswith("resources/python/lib/libpython3") for n in names)
    assert any(n.startswith("resources/python/lib/python3.") and n.endswith("/os.py")
               for n in names)
    assert any("/site-packages/numpy/" in n for n in names)
    assert any("/site-packages/pythonfmu/" in n for n in names)
    assert not any("/site-packages/scipy/" in n for n in names)     # only what it imports
    assert not any("/idlelib/" in n or "/tkinter/" in n for n in names)
    assert 'needsExecutionTool="false"' in description


@pytest.mark.slow
@pytest.mark.unshare
def test_a_native_host_runs_them_where_no_python_is_as_the_ordinary_ones(standalone, dist,
                                                                        host, tmp_path):
    """Hidden: no interpreter, no libpython, no standard library; the loader starts the FMU's
    own runtime.  The trajectory equals the ordinary FMUs' (with Python there) to the bit."""
    probe = subprocess.run(hidden(["/bin/sh", "-c", "ls /usr/bin/python3* 2>/dev/null | "
                                   "xargs -r cat 2>/dev/null | wc -c; python3 -c 1 2>&1; "
                                   "echo done"]), capture_output=True, text=True, timeout=60)
    assert probe.stdout.split()[0] == "0" and "done" in probe.stdout, probe.stdout + probe.stderr
    mine, r = run_host(host, helpers.extract(standalone, tmp_path / "standalone fmus"), hidden)
    theirs, _ = run_host(host, helpers.extract(dist, tmp_path / "ordinary fmus"))
    assert mine == theirs
    assert "not found" not in r.stderr      # no warning about a missing interpreter


@pytest.mark.unshare
def test_the_ordinary_fmus_do_not_run_where_no_python_is(dist, host, tmp_path):
    """What the standalone build is for: the ordinary FMU needs the build's Python."""
    folders = helpers.extract(dist, tmp_path / "ordinary fmus")
    cmd = [str(c) for c in [host, 10, *helpers.host_arguments(folders)]]
    r = subprocess.run(hidden(cmd), capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    assert "fmi_host: ok" not in r.stdout
    print(json.dumps({"stdout": r.stdout[-500:], "stderr": r.stderr[-500:]}))


def paper_host_run(host, folder, cycles, wrap=lambda cmd: cmd, model="T3Controller"):
    """The JSON line of each cycle of the paper_host (PAPER_HOST) on a controller FMU."""
    guid, found = helpers.variables(folder)
    vr = {name: ref for pairs in found.values() for name, ref in pairs}
    cmd = [str(host), str(folder), model, guid, str(cycles), "20",
           ",".join(vr[n] for n in ("x1", "x2", "x3")), ",".join(vr[n] for n in ("u1", "u2")),
           ",".join(vr[n] for n in ("x1d", "x2d", "x3d"))]
    r = subprocess.run(wrap(cmd), capture_output=True, text=True, timeout=900)
    lines = r.stdout.splitlines()
    assert r.returncode == 0 and lines[-1] == "paper_host: ok", r.stdout + r.stderr[-4000:]
    return [json.loads(line) for line in lines[:-1]]


@pytest.mark.slow
@pytest.mark.unshare
def test_a_toolchain_host_loads_runs_and_unloads_it_three_times_where_no_python_is(
        standalone, dist, tmp_path):
    """The paper's loop with a plant in C, the FMU dlopened, run 20 s, freed and dlclosed
    three times in one process, as Simulink does on each run: every run tracks as the README
    says (RMSE 0.1111, 0.0376, 0.0437) and equals the others and the ordinary FMU's."""
    host = helpers.compile_c(tmp_path / "paper_host", PAPER_HOST, "-ldl", "-lm")
    folder = tmp_path / "standalone fmus"
    with zipfile.ZipFile(standalone / "T3Controller.fmu") as fmu:
        fmu.extractall(folder)
    runs = paper_host_run(host, folder, 3, hidden)
    assert len(runs) == 3
    assert runs[0]["rmse"] == pytest.approx([0.1111, 0.0376, 0.0437], abs=5e-5)
    assert runs[0]["late_max"] < 0.005
    timeless = [{k: v for k, v in run.items() if not k.endswith("_s") and k != "cycle"}
                for run in runs]
    assert all(run == timeless[0] for run in timeless)
    ordinary = tmp_path / "ordinary fmus"
    with zipfile.ZipFile(dist / "T3Controller.fmu") as fmu:
        fmu.extractall(ordinary)
    again = paper_host_run(host, ordinary, 1)[0]
    assert {k: v for k, v in again.items() if not k.endswith("_s") and k != "cycle"} == \
        timeless[0]


@pytest.mark.slow
@pytest.mark.unshare
def test_the_standalone_mpc_brings_scipy_and_osqp_where_no_python_is(standalone, tmp_path):
    """MPCController imports scipy and osqp: the build finds them by importing its script and
    bundles them, and it tracks as the README's MPC row says."""
    with zipfile.ZipFile(standalone / "MPCController.fmu") as fmu:
        names = fmu.namelist()
        fmu.extractall(tmp_path / "mpc fmu")
    assert any("/site-packages/scipy/" in n for n in names)
    assert any("/site-packages/osqp/" in n for n in names)
    host = helpers.compile_c(tmp_path / "paper_host", PAPER_HOST, "-ldl", "-lm")
    run, = paper_host_run(host, tmp_path / "mpc fmu", 1, hidden, model="MPCController")
    assert run["rmse"] == pytest.approx([0.0558, 0.0879, 0.0527], abs=5e-5)


@pytest.mark.slow
@pytest.mark.unshare
@pytest.mark.ecos
def test_ecos_runs_the_paper_s_ssp_of_standalone_fmus_where_no_python_is(standalone, tmp_path):
    """ecos (a native program, copied out of the ecospy package before Python is hidden)
    runs the SSP of the standalone NWRPlant and T3Controller: it tracks as the README's ecos
    row says."""
    from harness.core.config import PAPER_CONFIG, load_config
    from harness.core.tracking import true_errors
    from harness.engines import make_engine

    system = load_config(PAPER_CONFIG, standalone)
    engine = make_engine("ecos", system, 20.0, 1e-3, log_path=tmp_path / "ecos.log")
    engine.initialise({})
    engine.command = hidden(engine.command)
    rows = []
    engine.run(lambda t, values: rows.append(values))
    engine.free()
    columns = {name: [row[i] for row in rows] for i, name in enumerate(engine.columns)}
    errors = true_errors(columns, system.tracking)
    rmse = [float((errors[:, i] ** 2).mean() ** 0.5) for i in range(3)]
    assert len(rows) == 20001
    assert rmse == pytest.approx([0.1115, 0.0376, 0.0432], abs=2e-4), rmse


@pytest.mark.parametrize("engine", ["fmpy", "libcosim"])
@pytest.mark.slow
def test_in_a_python_host_the_standalone_fmus_run_as_the_ordinary_ones(engine, standalone,
                                                                      dist, tmp_path):
    """Our masters (in cosim.py's interpreter) and libcosim (libcosimpy, in the Python child
    process it runs in): the host's Python serves; same rows, to the bit."""
    paper = (ROOT / "harness" / "configs" / "paper.toml").read_text()
    results = {}
    for name, folder in (("standalone", standalone), ("ordinary", dist)):
        config = tmp_path / f"{name}.toml"
        config.write_text(paper.replace('"NWRPlant.fmu"', f'"{folder / "NWRPlant.fmu"}"')
                          .replace('"T3Controller.fmu"', f'"{folder / "T3Controller.fmu"}"'))
        r = subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), "--config",
                            str(config), "--engine", engine, "--stop", "0.5", "--no-plots",
                            "--out", str(tmp_path / name)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        results[name] = (tmp_path / name / "results.csv").read_bytes()
    assert results["standalone"] == results["ordinary"]
