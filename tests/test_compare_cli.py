"""harness/compare.py, the command: its options, and a short run that writes the table for
every controller (the study's pieces: tests/studies/test_compare.py)."""
import json
import subprocess
import sys

import pytest

from conftest import ROOT

SCRIPT = ROOT / "harness" / "compare.py"
OPTIONS = ("--out", "--master", "--repeats", "--stop", "--no-cases")
BASELINES = ["SMCController", "MPCController", "T3FLCController"]


def run(*args, timeout=120):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def test_help_names_every_option():
    r = run("--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: compare.py")
    for option in OPTIONS:
        assert option in r.stdout, option


@pytest.mark.parametrize("args, said", [
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["--repeats", "0"], "--repeats must be at least 1"),
    (["--master", "newton"], "argument --master: invalid choice: 'newton'"),
    (["--stop", "soon"], "argument --stop: invalid float value: 'soon'"),
])
def test_a_bad_option_is_refused_before_anything_runs(tmp_path, args, said):
    r = run(*args, "--out", tmp_path / "out") if "--out" in OPTIONS else run(*args)
    assert r.returncode == 2 and said in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_compare_writes_the_table_for_every_controller(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--out",
                        str(tmp_path), "--stop", "2", "--repeats", "1", "--no-cases"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((tmp_path / "compare.json").read_text())
    names = {row["controller"] for row in summary["paper"]}
    assert names == {"T3Controller", *BASELINES}
    for row in summary["paper"]:
        assert row["ended"] == "completed"
        assert row["wall_s"] > 0 and row["controller_step_us"] > 0
    assert "1.0154" in r.stdout and "0.5014" in r.stdout      # the paper's rows beside ours
    assert (tmp_path / "compare.csv").read_text().count("\n") == 5
    assert (tmp_path / "compare_errors.png").stat().st_size > 10_000
