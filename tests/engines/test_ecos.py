"""harness/engines/ecos.py: the ecos engine.  The paper's loop run by ecos (the native program
of ecospy: C++, no Python in the host) through `harness/cosim.py --engine ecos`, against our
two masters, its failures, Ctrl-C and its one-step delay through a feedthrough FMU; and the
pieces that read what ecos writes (its CSV and its log) and write what it reads.

ecos needs Debian's libtbb12 (.ci/run installs it): without it these tests fail, never skip.
ecos runs the FMUs in its own process; cosim.py runs in this one (conftest.cosim_in_process)
but for Ctrl-C, which needs its own.
"""
import csv
import json
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, cosim_in_process, csv_rows, fake_fmu, interrupt_through_fifo
from harness.core import ssp
from harness.core.errors import CosimError
from harness.core.system import System
from harness.engines import ecos as ecos_engine


# ---- the paper's loop: ecos against our masters ------------------------------------------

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
def paper_runs(dist, tmp_path_factory, paper_cosim):
    """cosim.py, 20 s at 1 ms, on the session's FMUs: ecos, and our two masters (the
    session's runs)."""
    folder = tmp_path_factory.mktemp("paper")
    out = folder / "ecos"
    r = cosim_in_process("--engine", "ecos", "--config", paper_config(dist, folder), "--out",
                         out, "--no-plots", "--no-progress", fmus=dist)
    assert r.returncode == 0, f"ecos:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    runs = {"ecos": read_results(out)}
    for master in ("jacobi", "gauss-seidel"):
        runs[master] = read_results(paper_cosim(master))
    return runs


@pytest.mark.slow
@pytest.mark.ecos
def test_ecos_run_is_complete_in_our_layout(paper_runs):
    data, columns, metrics = paper_runs["ecos"]
    _, fmpy_columns, _ = paper_runs["jacobi"]
    assert columns == fmpy_columns
    assert len(data) == 20001 and data["time"][-1] == pytest.approx(20.0)
    assert metrics["engine"] == "ecos" and metrics["master"] == "jacobi"
    assert metrics["ended"] == "completed" and metrics["steps"] == 20000
    assert 0 < metrics["wall_s"] <= metrics["ecos_process_s"]


@pytest.mark.slow
@pytest.mark.ecos
def test_ecos_couples_as_our_jacobi_master(paper_runs):
    """ecos's fixed-step algorithm is Jacobi: the same trajectories as our Jacobi master, to
    the resolution of ecos's CSV."""
    ecos, jacobi = paper_runs["ecos"][0], paper_runs["jacobi"][0]
    for name in ecos.dtype.names[1:]:
        gap = np.abs(ecos[name] - jacobi[name])
        assert gap.max() <= CSV_RESOLUTION + 1e-12 * np.abs(jacobi[name]).max(), name


@pytest.mark.slow
@pytest.mark.ecos
def test_ecos_is_within_the_coupling_gap_of_gauss_seidel(paper_runs):
    ecos, gs = paper_runs["ecos"][0], paper_runs["gauss-seidel"][0]
    for name in STATES:
        column = name.replace(".", "")
        assert np.abs(ecos[column] - gs[column]).max() < COUPLING_TOLERANCE, name


@pytest.mark.parametrize("master", ["jacobi", "gauss-seidel"])
@pytest.mark.slow
@pytest.mark.ecos
def test_ecos_rmse_within_2_percent_of_our_masters(paper_runs, master):
    ecos, theirs = paper_runs["ecos"][2]["rmse"], paper_runs[master][2]["rmse"]
    for key in ("x1e", "x2e", "x3e"):
        assert ecos[key] == pytest.approx(theirs[key], rel=0.02), key


@pytest.mark.slow
@pytest.mark.ecos
def test_ecos_tracks_after_10_s(paper_runs):
    data = paper_runs["ecos"][0]
    late = data["time"] >= 10.0
    for i in (1, 2, 3):
        assert np.abs(data[f"controllere{i}"][late]).max() < 0.1


@pytest.mark.ecos
def test_ecos_failure_names_the_fmu_and_time_and_keeps_rows(dist, tmp_path):
    config = paper_config(dist, tmp_path)
    r = cosim_in_process("--engine", "ecos", "--config", config, "--stop", "0.2", "--set",
                         "controller.k=-1", "--out", tmp_path / "out", "--no-plots")
    assert r.returncode == 1, r.stdout + r.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    # the plant fails in the same step (the controller's u is NaN): ecos steps both at once
    assert "controller: fmi2DoStep(t = 0 s) returned fmi2Discard" in metrics["ended"]
    assert "parameter k" in metrics["ended"]
    assert metrics["rows"] == 1 and metrics["last_time"] == 0.0


@pytest.mark.slow
@pytest.mark.ecos
def test_ecos_rows_stream_and_ctrl_c_keeps_them(dist, tmp_path):
    """Rows reach results.csv while ecos runs; Ctrl-C stops ecos and finishes both files.
    ecos runs in its own process, which a full results.csv (a FIFO here) does not hold back:
    so the run is 1e5 s long (1e8 steps), and still going when the signal lands."""
    out = tmp_path / "out"
    stop = 100000.0
    code, before, data, said = interrupt_through_fifo(
        [sys.executable, str(ROOT / "harness" / "cosim.py"), "--engine", "ecos", "--config",
         str(paper_config(dist, tmp_path)), "--stop", str(stop), "--out", str(out),
         "--no-plots", "--no-progress"], out, min_rows=200)
    rows = len(csv_rows(before)) - 1
    assert rows >= 200, "no rows streamed while ecos ran"
    assert code == 1, said
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ended"].startswith("interrupted (Ctrl-C) at t = ")
    assert 0 < metrics["last_time"] < stop
    kept = csv_rows(data)[1:]
    assert len(kept) == metrics["rows"] >= rows and float(kept[-1][0]) == metrics["last_time"]
    assert data.endswith(b"\r\n") and all(len(r) == len(kept[0]) for r in kept)


@pytest.mark.slow
@pytest.mark.ecos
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
        r = cosim_in_process(*engine, "--config", tmp_path / "sa.toml", "--stop", "0.2",
                             "--out", tmp_path / name, "--no-plots", "--no-progress")
        assert r.returncode == 0, r.stdout + r.stderr
        data = read_results(tmp_path / name)[0]
        seen[name] = (data["controllere1"] + data["controllerx1d"], data["plantx1"])
    measured, x1 = seen["ecos"]
    assert np.abs(measured[1:] - x1[:-1]).max() <= 2 * CSV_RESOLUTION
    assert np.abs(measured - x1).max() > 1e-3
    measured, x1 = seen["jacobi"]
    assert np.abs(measured - x1).max() < 1e-12


# ---- what the engine reads and writes, without running ecos --------------------------------

@pytest.mark.ecos
def test_the_ecos_program_is_found_and_runs(tmp_path):
    program = ecos_engine.ecos_program()
    assert program.name == "ecos" and program.is_file()
    copy = ecos_engine.runnable_copy(program, tmp_path)
    assert copy.parent == tmp_path and copy.stat().st_mode & 0o111


def test_csv_tail_passes_whole_lines_only(tmp_path):
    tail = ecos_engine.CsvTail(tmp_path)
    assert tail.rows() == []                            # no CSV yet
    path = tmp_path / "run.csv"
    path.write_text("iterations, time, plant::x1[REAL], controller::u1[REAL]\n"
                    "0, 0, 2.500000, 2.900000\n1, 0.001, 2.50")
    assert tail.rows() == [(0, {"iterations": "0", "time": "0", "plant.x1": "2.500000",
                                "controller.u1": "2.900000"})]
    with open(path, "a") as fh:
        fh.write("2900, 2.900000\n2, 0.002\n3, 0.003, 2.505800, 2.9\n")
    assert [(k, row["plant.x1"]) for k, row in tail.rows()] == [(1, "2.502900"), (3, "2.505800")]
    assert tail.rows() == []
    tail.close()


def test_log_watch_finds_the_first_failed_step_and_the_stepping_time(tmp_path):
    log = tmp_path / "ecos.log"
    components = {"T3Controller.fmu": "controller", "NWRPlant.fmu": "plant"}
    lines = [
        "[2026-01-01 10:00:00.250] [info] Simulation commencing",
        "t3nwr-fmu /tmp/w/T3Controller.fmu [fmi2Error] /tmp/w/T3Controller.fmu: parameter k "
        "must be positive",
        "t3nwr-fmu /tmp/w/T3Controller.fmu fmi2DoStep(t = 0.5, h = 0.001) returned fmi2Discard",
        "t3nwr-fmu /tmp/w/NWRPlant.fmu fmi2DoStep(t = 0.5, h = 0.001) returned fmi2Error",
        "t3nwr-fmu /tmp/w/NWRPlant.fmu fmi2DoStep(t = 0.501, h = 0.001) returned fmi2Error",
        "[2026-01-01 10:00:01.000] [error] something of ecos's own",
    ]
    log.write_text("\n".join(lines) + "\n[2026-01-01 10:00:03.0")     # a line being written
    watch = ecos_engine.LogWatch(log, components)
    watch.read()
    assert watch.failures == [("controller", 0.5, "fmi2Discard",
                               "controller: parameter k must be positive"),
                              ("plant", 0.5, "fmi2Error", None)]
    assert watch.errors == ["[error] something of ecos's own"]
    assert watch.wall_s() == pytest.approx(0.75)         # to the last stamp so far
    with open(log, "a") as fh:
        fh.write("00] [info] Wrote CSV data\n")
    watch.read()
    assert watch.wall_s() == pytest.approx(2.75)
    assert ecos_engine.failure_text(*watch.failures[0]) == (
        "controller: fmi2DoStep(t = 0.5 s) returned fmi2Discard: controller: parameter k must "
        "be positive")
    assert ecos_engine.failure_text("plant", 0.0, "no instance", "no libpython") == \
        "plant: the FMU did not load: no libpython"


def test_write_csv_config_names_each_column_once(tmp_path):
    ecos_engine.write_csv_config(tmp_path / "c.xml", ["plant.x1", "plant.x2", "controller.u1"])
    root = ET.parse(tmp_path / "c.xml").getroot()
    ns = {"ecos": "urn:ecos:csv-config"}
    assert {c.get("name"): [v.get("name") for v in c.iterfind("ecos:variable", ns)]
            for c in root.iterfind("ecos:components/ecos:component", ns)} == {
        "plant": ["x1", "x2"], "controller": ["u1"]}


@pytest.fixture
def fake_system(tmp_path):
    a = fake_fmu(tmp_path / "A.fmu", [("u", "input", "Real"), ("k", "parameter", "Real"),
                                      ("y", "output", "Real", []), ("z", "output", "Real", [])])
    b = fake_fmu(tmp_path / "B.fmu", [("v", "input", "Real"), ("w", "output", "Real", ["v"])])
    return System({"b": b, "a": a}, [(("a", "y"), ("b", "v")), (("b", "w"), ("a", "u"))],
                  ["b", "a"])


def test_columns_and_ssp_facts_of_a_system(fake_system, tmp_path):
    assert ecos_engine.output_columns(fake_system) == ["b.w", "a.y", "a.z"]
    path = ssp.export_ssp(fake_system, {("a", "k"): 2.0}, tmp_path / "s.ssp", 1.0, 0.5)
    assert ecos_engine.ssp_facts(path) == (["default"], {"B.fmu": "b", "A.fmu": "a"})
    with zipfile.ZipFile(path) as zf:
        assert "resources/A.fmu" in zf.namelist()


def test_the_engine_says_what_it_is_before_it_runs(fake_system):
    engine = ecos_engine.EcosEngine(fake_system, 1.0, 0.5)
    assert (engine.name, engine.algorithm, engine.n) == ("ecos", "jacobi", 2)
    assert engine.columns == ["b.w", "a.y", "a.z"]
    assert engine.info == {"coupling": "jacobi", "ecospy": ecos_engine.ecospy_version()}
    engine.initialise({("a", "k"): 3.0})      # the SSP ecos runs, written before any row
    written = ssp.load_ssp(Path(engine.work) / "system.ssp", cache=Path(engine.work) / "fmus")
    assert written.parameters == {("a", "k"): 3.0}
    assert "--parameterSet" in engine.command
    engine.free()
    assert engine.work is None
    with pytest.raises(CosimError, match="whole number of steps"):
        ecos_engine.EcosEngine(fake_system, 1.0, 0.3)
