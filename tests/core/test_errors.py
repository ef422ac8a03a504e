"""harness/core/errors.py: CosimError, the one error type the harness raises for what a user
can act on, and what the command line prints of it."""
import subprocess
import sys

import pytest

from conftest import ROOT
from harness.core.errors import CosimError
from harness.core.experiment import steps_for


def test_cosim_error_is_an_exception_that_keeps_its_message():
    assert issubclass(CosimError, Exception) and not issubclass(CosimError, (ValueError,
                                                                             RuntimeError))
    with pytest.raises(CosimError, match="^FMU plant: fmi2DoStep returned discard$"):
        raise CosimError("FMU plant: fmi2DoStep returned discard")


def test_the_harness_raises_it_for_bad_input():
    with pytest.raises(CosimError):
        steps_for(1.0, 0.3)


def test_the_command_line_prints_it_without_a_traceback(tmp_path):
    """cosim.py turns a CosimError into 'error: <message>' on stderr and exit code 1."""
    r = subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), "--engine",
                        "reference", "--stop", "0.0105", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert r.stderr.strip() == "error: stop 0.0105 s is not a whole number of steps of 0.001 s"
    assert "Traceback" not in r.stderr
