"""`python harness/cosim.py --engine reference` as a user runs it."""
import csv
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cosim(*args):
    return subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), *args],
                          capture_output=True, text=True, timeout=300)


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


def test_ctrl_c_keeps_results_written_so_far(tmp_path):
    import signal
    import time
    proc = subprocess.Popen([sys.executable, str(ROOT / "harness" / "cosim.py"), "--engine",
                             "reference", "--out", str(tmp_path), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv_path = tmp_path / "results.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:    # rows reach the file while the run goes on
        if csv_path.exists() and csv_path.stat().st_size > 50_000:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["ended"].startswith("interrupted") and 0 < m["last_time"] < 20.0
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    assert len(rows) - 1 == m["rows"] and float(rows[-1][0]) == m["last_time"]
