"""`python harness/cosim.py` as a user runs it: the default master engine and the reference one,
the result files, bad systems and settings, Ctrl-C and a killed run; and its own helpers
(parse_set, the progress bar).  The libcosim and ecos engines: tests/engines/; SSP export and
import: tests/core/test_ssp.py.

The command runs in this process (its main(), conftest.cosim_in_process) but where the child
process is what is tested: the command as typed, Ctrl-C, a killed run."""
import csv
import json
import re
import signal
import subprocess
import sys
import time

import pytest

from conftest import (ROOT, cosim_in_process, csv_rows, interrupt_through_fifo, run_cosim,
                      slow_except)
from harness import cosim as cosim_command

cosim = cosim_in_process


def test_reference_engine_writes_contract_files(tmp_path):
    r = cosim("--engine", "reference", "--stop", "0.5", "--step", "1e-3", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "paper: proposed" in r.stdout and "this run" in r.stdout
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["steps"] == 500 and m["step"] == 1e-3 and m["stop"] == 0.5
    assert m["wall_s"] > 0 and set(m["rmse"]) == {"x1e", "x2e", "x3e"}
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "time" and "plant.x3" in header and "controller.e3" in header
    assert len(rows) == 502 and float(rows[-1][0]) == 0.5
    e1 = [float(row[header.index("controller.e1")]) for row in rows[1:]]
    assert abs((sum(v * v for v in e1) / len(e1)) ** 0.5 - m["rmse"]["x1e"]) < 1e-12
    assert (tmp_path / "fig6_errors.png").stat().st_size > 10_000


def test_set_changes_the_plant(tmp_path):
    a = cosim("--engine", "reference", "--stop", "0.3", "--out", str(tmp_path / "a"), "--no-plots")
    b = cosim("--engine", "reference", "--stop", "0.3", "--out", str(tmp_path / "b"), "--no-plots",
              "--set", "plant.x1_start=3.0")
    assert a.returncode == b.returncode == 0
    first = [json.loads((tmp_path / d / "metrics.json").read_text())["rmse"]["x1e"] for d in "ab"]
    assert first[1] > first[0]


def test_unknown_variable_is_named(tmp_path):
    r = cosim("--engine", "reference", "--out", str(tmp_path), "--set", "plant.x9_start=1")
    assert r.returncode != 0 and "plant.x9_start" in r.stderr


def test_bad_step_is_refused(tmp_path):
    r = cosim("--engine", "reference", "--out", str(tmp_path), "--step", "-1")
    assert r.returncode != 0 and "--step" in r.stderr


@pytest.mark.parametrize("engine", slow_except(["reference", "master", "libcosim"], "master"))
def test_ctrl_c_keeps_results_written_so_far(tmp_path, dist, engine):
    """Ctrl-C while results.csv (a FIFO here) holds the run back: the run cannot have ended
    before the signal, whatever its speed (conftest.interrupt_through_fifo)."""
    code, before, data, said = interrupt_through_fifo(
        [sys.executable, str(ROOT / "harness" / "cosim.py"), "--engine", engine, "--out",
         str(tmp_path / "out"), "--no-plots"], tmp_path / "out")
    assert code == 1, said
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["ended"].startswith("interrupted") and 0 < m["last_time"] < 20.0
    rows = csv_rows(data)
    assert len(rows) - 1 == m["rows"] and float(rows[-1][0]) == m["last_time"]
    # whole rows only, those read before the signal among them
    assert data.endswith(b"\r\n") and all(len(r) == len(rows[0]) for r in rows)
    assert before.count(b"\n") - 1 <= m["rows"]


def test_master_engine_is_the_default_and_writes_contract_files(tmp_path, dist):
    """The command as a user types it, in a child process."""
    r = run_cosim("--stop", "0.5", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "this run" in r.stdout and "master gauss-seidel" in r.stdout
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert (m["engine"], m["master"], m["steps"], m["step"], m["stop"]) == (
        "master", "gauss-seidel", 500, 1e-3, 0.5)
    assert m["wall_s"] > 0 and m["ended"] == "completed"
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    for name in ("plant.x1", "plant.x3", "controller.u2", "controller.x3d", "controller.e3",
                 "controller.psi3", "controller.f_hat", "controller.phi_hat"):
        assert name in header
    assert len(rows) == 502 and float(rows[-1][0]) == 0.5
    e3 = [float(row[header.index("controller.e3")]) for row in rows[1:]]
    assert abs((sum(v * v for v in e3) / len(e3)) ** 0.5 - m["rmse"]["x3e"]) < 1e-12
    for fig in ("fig5_trajectories", "fig6_errors", "fig7_controls", "fig8_surfaces"):
        assert (tmp_path / f"{fig}.png").stat().st_size > 10_000


def test_the_old_engine_name_runs_our_master_and_says_so(tmp_path, dist):
    r = cosim("--engine", "fmpy", "--stop", "0.05", "--out", str(tmp_path), "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "--engine fmpy is now --engine master" in r.stderr
    assert json.loads((tmp_path / "metrics.json").read_text())["engine"] == "master"


def test_jacobi_master_and_set_reach_the_fmus(tmp_path, dist):
    a = cosim("--master", "jacobi", "--stop", "0.2", "--out", str(tmp_path / "a"), "--no-plots")
    b = cosim("--master", "jacobi", "--stop", "0.2", "--out", str(tmp_path / "b"), "--no-plots",
              "--set", "plant.x1_start=3.0", "--set", "controller.use_fuzzy=0")
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    ma, mb = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in "ab")
    assert ma["master"] == "jacobi" and mb["settings"]["plant.x1_start"] == 3.0
    assert mb["rmse"]["x1e"] > ma["rmse"]["x1e"]


def write_config(tmp_path, dist, connections, fmus=None):
    fmus = fmus or {"plant": str(dist / "NWRPlant.fmu"),
                    "controller": str(dist / "T3Controller.fmu")}
    text = "[fmus]\n" + "".join(f'{k} = "{v}"\n' for k, v in fmus.items())
    text += "".join(f'[[connections]]\nfrom = "{a}"\nto = "{b}"\n' for a, b in connections)
    path = tmp_path / "system.toml"
    path.write_text(text)
    return path


GOOD = [("plant.x1", "controller.x1"), ("plant.x2", "controller.x2"),
        ("plant.x3", "controller.x3"), ("controller.u1", "plant.u1"), ("controller.u2", "plant.u2")]


@pytest.mark.parametrize("connections, fmus, expected", [
    (GOOD[:-1] + [("controller.u9", "plant.u2")], None, "controller has no variable 'u9'"),
    (GOOD[:-1] + [("controller.u2", "plant.x2")], None, "plant.x2 is an output, expected input"),
    (GOOD[:-1] + [("plant.u2", "controller.x1")], None, "plant.u2 is an input, expected output"),
    (GOOD + [("controller.u1", "plant.u2")], None, "plant.u2 is already driven"),
    (GOOD, {"plant": "missing/NWRPlant.fmu", "controller": "T3Controller.fmu"}, "FMU file not found"),
])
def test_bad_systems_are_refused_with_the_reason(tmp_path, dist, connections, fmus, expected):
    config = write_config(tmp_path, dist, connections, fmus)
    r = cosim("--config", str(config), "--stop", "0.1", "--out", str(tmp_path / "out"),
              "--no-plots")
    assert r.returncode != 0 and expected in r.stderr, r.stderr


def test_invalid_fmu_file_is_named(tmp_path, dist):
    fake = tmp_path / "Fake.fmu"
    fake.write_text("not a zip")
    path = write_config(tmp_path, dist, [], {"plant": str(fake)})
    r = cosim("--config", str(path), "--stop", "0.1", "--out", str(tmp_path / "o"), "--no-plots")
    assert r.returncode != 0 and "is not a valid FMU" in r.stderr and "Fake.fmu" in r.stderr


def test_unknown_fmu_variable_in_set_is_named(tmp_path, dist):
    r = cosim("--stop", "0.1", "--out", str(tmp_path), "--set", "controller.gain=1")
    assert r.returncode != 0 and "controller has no variable 'gain'" in r.stderr


@pytest.mark.slow
def test_fmu_failing_mid_run_is_named_and_results_kept(tmp_path, dist):
    """The printed surface of eq. 41 makes the controller diverge at about 7.5 s; its FMU
    discards the step and the harness stops there with everything recorded so far."""
    r = cosim("--stop", "10", "--out", str(tmp_path), "--no-plots",
              "--set", "controller.printed_surface=1")
    assert r.returncode == 1
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["ended"].startswith("error: FMU controller: fmi2DoStep returned discard at t = ")
    assert 5.0 < m["last_time"] < 10.0 and str(m["last_time"])[:3] in m["ended"]
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) - 1 == m["rows"] and float(rows[-1][0]) == m["last_time"]


def test_config_parameters_reach_the_fmus_and_set_overrides_them(tmp_path, dist):
    cfg = write_config(tmp_path, dist, GOOD)
    cfg.write_text(cfg.read_text() + '[parameters.plant]\nx1_start = 3.0\n')
    runs = {"config": (), "set": ("--set", "plant.x1_start=2.5")}
    x1_at_0 = {}
    for name, extra in runs.items():
        r = cosim("--config", str(cfg), "--stop", "0.2", "--out", str(tmp_path / name),
                  "--no-plots", *extra)
        assert r.returncode == 0, r.stderr
        with open(tmp_path / name / "results.csv") as fh:
            rows = list(csv.reader(fh))
        x1_at_0[name] = float(rows[1][rows[0].index("plant.x1")])
    assert x1_at_0 == {"config": 3.0, "set": 2.5}


@pytest.mark.slow
def test_killed_run_leaves_readable_partial_results(tmp_path, dist):
    """SIGKILL mid-run: a system of the plant alone for 1e5 s, 1e8 steps (hours), so the run
    is going on when the kill lands.  Its inputs u are held at 0, so its state stays finite."""
    config = tmp_path / "plant.toml"
    config.write_text(f'[fmus]\nplant = "{dist / "NWRPlant.fmu"}"\n'
                      '[parameters.plant]\nu1 = 0.0\nu2 = 0.0\n')
    proc = subprocess.Popen([sys.executable, str(ROOT / "harness" / "cosim.py"), "--config",
                             str(config), "--stop", "100000", "--out", str(tmp_path / "out"),
                             "--no-plots"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    csv_path = tmp_path / "out" / "results.csv"
    stop = 100000.0
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_path.exists() and csv_path.stat().st_size > 100_000:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()[1]
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert header == ["time", "plant.x1", "plant.x2", "plant.x3"]
    assert len(body) > 10 and all(len(r) == len(header) for r in body)
    times = [float(r[0]) for r in body]            # every row whole and numeric
    assert all(b > a for a, b in zip(times, times[1:])) and times[-1] < stop
    assert [float(v) for v in body[-1][1:3]] == [2.5, 0.5]            # x1' = u1, x2' = u2
    assert all(abs(float(v)) < 1e6 for r in body for v in r[1:])
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["ended"].startswith("unfinished") and m["engine"] == "master"
    assert m["stop"] == stop
    # metrics.json follows the rows it describes, so a kill between the two writes leaves it
    # one flush behind, never ahead
    assert m["rows"] <= len(body)
    assert m["rows"] == 0 or m["last_time"] == times[m["rows"] - 1]


def test_controller_is_swapped_in_by_name(tmp_path, dist):
    r = cosim("--controller", "SMCController", "--stop", "0.5", "--out", str(tmp_path),
              "--no-plots")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["fmus"]["controller"].endswith("SMCController.fmu")
    with open(tmp_path / "results.csv") as fh:
        header = next(csv.reader(fh))
    assert "controller.s2" in header and "controller.psi1" not in header
    bad = cosim("--controller", "PIDController", "--stop", "0.5", "--out", str(tmp_path / "b"))
    assert bad.returncode != 0 and "not one of T3Controller" in bad.stderr


# ---- the command's own helpers ----------------------------------------------------------------

def test_parse_set_reads_fmu_variable_value():
    assert cosim_command.parse_set(["plant.x1_start=3", "controller.k=1e1"]) == {
        ("plant", "x1_start"): 3.0, ("controller", "k"): 10.0}
    assert cosim_command.parse_set([]) == {}


@pytest.mark.parametrize("item, said", [
    ("plant.x1_start", "expected fmu.variable=value"), ("x1_start=3", "expected fmu.variable"),
    (".x1=3", "expected fmu.variable"), ("plant.=3", "expected fmu.variable"),
    ("plant.x1=three", "value 'three' is not a number"),
    ("plant.x1=inf", "value must be finite"), ("plant.x1=nan", "value must be finite"),
])
def test_parse_set_refuses_a_bad_item_by_name(item, said):
    with pytest.raises(SystemExit, match=said) as exc:
        cosim_command.parse_set([item])
    assert repr(item) in str(exc.value)


def test_read_set_file_takes_the_parameter_tables_of_a_toml_file(tmp_path):
    path = tmp_path / "gains.toml"
    path.write_text("# tuned\n[parameters.controller]\nlearning_rate = 4.5\nk = 2\n"
                    "[parameters.plant]\nx1_start = -1e-1\n")
    assert cosim_command.read_set_file(path) == {
        ("controller", "learning_rate"): 4.5, ("controller", "k"): 2.0,
        ("plant", "x1_start"): -0.1}


@pytest.mark.parametrize("text, said", [
    ("[parameters.controller\n", "Expected ']'"),
    ("[fmus]\nplant = 'NWRPlant.fmu'\n", "expected only [parameters.<fmu>] tables, found fmus"),
    ("parameters = 3\n", "expected only [parameters.<fmu>] tables"),
    ("# nothing\n", "expected only [parameters.<fmu>] tables, found no [parameters.<fmu>]"),
    ("[parameters]\ncontroller = 1\n", "parameters.controller is not a table"),
    ("[parameters.controller]\nk = 'two'\n", "controller.k = 'two' is not a number"),
    ("[parameters.controller]\nk = '2.5'\n", "controller.k = '2.5' is not a number"),
    ("[parameters.controller]\nuse_fuzzy = true\n", "controller.use_fuzzy = True is not a"),
    ("[parameters.controller]\nk = inf\n", "controller.k = inf: must be finite"),
])
def test_read_set_file_names_the_file_and_the_bad_entry(tmp_path, text, said):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SystemExit, match=re.escape(said)) as exc:
        cosim_command.read_set_file(path)
    assert str(exc.value).startswith(f"--set-file {path}: ")


def test_set_file_reaches_the_fmus_and_set_overrides_it(tmp_path, dist):
    gains = tmp_path / "start.toml"
    gains.write_text("[parameters.plant]\nx1_start = 3.0\nx2_start = 0.25\n")
    r = cosim("--stop", "0.2", "--out", str(tmp_path / "run"), "--no-plots", "--set-file",
              str(gains), "--set", "plant.x1_start=2.5")
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "run" / "results.csv") as fh:
        rows = list(csv.reader(fh))
    first = dict(zip(rows[0], map(float, rows[1])))
    assert (first["plant.x1"], first["plant.x2"]) == (2.5, 0.25)
    settings = json.loads((tmp_path / "run" / "metrics.json").read_text())["settings"]
    assert settings == {"plant.x1_start": 2.5, "plant.x2_start": 0.25}
    missing = cosim("--stop", "0.2", "--out", str(tmp_path / "no"), "--set-file",
                    str(tmp_path / "none.toml"))
    assert missing.returncode != 0 and "--set-file" in missing.stderr
    assert "No such file" in missing.stderr and not (tmp_path / "no").exists()


@pytest.mark.parametrize("engine", ["master", "libcosim", "ecos", "reference"])
def test_a_refused_setting_leaves_the_results_of_an_earlier_run(tmp_path, dist, engine):
    """Every engine refuses a bad setting before it opens the result files."""
    earlier = "time,plant.x1\r\n0.0,2.5\r\n"
    (tmp_path / "results.csv").write_bytes(earlier.encode())
    r = cosim("--engine", engine, "--stop", "0.1", "--out", str(tmp_path), "--no-plots",
              "--set", "plant.nope=1")
    assert r.returncode != 0 and "plant.nope" in r.stderr, r.stderr
    assert (tmp_path / "results.csv").read_bytes() == earlier.encode()
    assert not (tmp_path / "metrics.json").exists()
