"""harness/robustness.py, the command: its options (the grid runs every controller for 20 s
under 16 conditions; its pieces: tests/studies/test_robustness.py)."""
import subprocess
import sys

import pytest

from conftest import ROOT

SCRIPT = ROOT / "harness" / "robustness.py"
OPTIONS = ("--out", "--stop")


def run(*args, timeout=120):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def test_help_names_every_option():
    r = run("--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: robustness.py")
    for option in OPTIONS:
        assert option in r.stdout, option


@pytest.mark.parametrize("args, said", [
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["--stop", "soon"], "argument --stop: invalid float value: 'soon'"),
])
def test_a_bad_option_is_refused_before_anything_runs(tmp_path, args, said):
    r = run(*args, "--out", tmp_path / "out") if "--out" in OPTIONS else run(*args)
    assert r.returncode == 2 and said in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
