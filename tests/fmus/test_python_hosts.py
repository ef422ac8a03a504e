"""Our FMUs in Python hosts of every version on the machine, and in Pythons without numpy.

In a Python host the host's interpreter runs the FMU's code, whatever its version: the loader
calls only Python's stable C API.  Each version (pyenv's 3.10, 3.12 and 3.13 beside this 3.11)
gets a venv with fmpy and numpy from the package index, and runs the paper's loop through plain
fmpy (tests/fmus/fmu_child.py) on the ordinary and the standalone FMUs: the same numbers, to the
bit, as here.  A Python without numpy (``python -S``: no site-packages) gets a refused instance
and a message that says what is missing and what to do; a standalone FMU in such a host of its
own runtime's version takes its own packages.  A Python version that is missing fails the test
with what to install; it never skips.
"""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import FMU_CHILD, ROOT, run_child

PYENV = Path.home() / ".pyenv" / "versions"
OTHER_VERSIONS = ("3.10", "3.12", "3.13")
STDLIB_HOST = ROOT / "tests" / "fmus" / "stdlib_host.py"
LOOP = ("loop", "controller-first", "12")       # fmu_child's case: 12 s of the paper's loop


def interpreter(version):
    """pyenv's python of a minor version (the newest patch release it has)."""
    found = sorted(PYENV.glob(f"{version}.*/bin/python{version}"))
    assert found, (f"Python {version} is not on this machine (looked in {PYENV}): these tests "
                   f"run the FMUs in every Python host from 3.10 to 3.13; install it, e.g. "
                   f"`pyenv install {version}`")
    return found[-1]


@pytest.fixture(scope="session")
def venvs(tmp_path_factory):
    """{version: the python of a fresh venv with fmpy and numpy}, made on first use."""
    made = {}

    def venv(version):
        if version not in made:
            folder = tmp_path_factory.mktemp(f"venv{version}")
            subprocess.run([str(interpreter(version)), "-m", "venv", str(folder)], check=True,
                           timeout=300)
            python = folder / "bin" / "python"
            # no .pyc written ahead: the loop imports a small part of what pip installs
            r = subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-compile",
                                "fmpy", "numpy"], capture_output=True, text=True, timeout=900)
            assert r.returncode == 0, f"pip install fmpy numpy for {version}:\n{r.stderr[-3000:]}"
            made[version] = python
        return made[version]

    return venv


def loop_in(python, fmus):
    r = subprocess.run([str(python), str(FMU_CHILD), LOOP[0], str(fmus), *LOOP[1:]],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{python} exited {r.returncode}:\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def here(dist):
    """The loop on the ordinary FMUs in this interpreter, the reference."""
    return run_child(*LOOP[:1], dist, *LOOP[1:])


@pytest.mark.parametrize("version", OTHER_VERSIONS)
@pytest.mark.parametrize("kind", ["ordinary", "standalone"])    # ordinary first: the standalone
                                                                 # build may be going on
@pytest.mark.slow
@pytest.mark.venv
def test_fmpy_on_every_python_runs_them_as_this_one(version, kind, venvs, here, request):
    fmus = request.getfixturevalue("dist" if kind == "ordinary" else "standalone")
    assert loop_in(venvs(version), fmus) == here


def extracted(fmus, model, folder):
    with zipfile.ZipFile(fmus / f"{model}.fmu") as fmu:
        fmu.extractall(folder)
    return folder


def stdlib_host(python, folder, *flags, steps=200):
    r = subprocess.run([str(python), *flags, str(STDLIB_HOST), str(folder), "T3Controller",
                        str(steps)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"exit {r.returncode}:\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.splitlines()[-1]), r.stderr


def test_a_python_without_numpy_gets_a_refusal_that_says_what_to_do(dist, tmp_path):
    folder = extracted(dist, "T3Controller", tmp_path / "ordinary")
    out, stderr = stdlib_host(sys.executable, folder, "-S")
    assert not out["instantiated"]
    assert "imports numpy" in stderr and "python -m pip install numpy" in stderr, stderr
    assert f"Python {sys.version.split()[0]}" in stderr and "--standalone" in stderr, stderr
    assert "Traceback" not in stderr


@pytest.mark.slow
def test_a_standalone_fmu_brings_its_packages_to_a_python_of_its_version(dist, standalone,
                                                                         tmp_path):
    """This Python without site-packages runs the standalone FMU on the FMU's numpy; the
    outputs equal the ordinary FMU's with this Python's numpy."""
    mine, _ = stdlib_host(sys.executable, extracted(standalone, "T3Controller", tmp_path / "s"),
                          "-S")
    theirs, _ = stdlib_host(sys.executable, extracted(dist, "T3Controller", tmp_path / "o"))
    assert mine["instantiated"] and mine["outputs"] == theirs["outputs"]


@pytest.mark.slow
def test_a_standalone_fmu_in_a_python_of_another_version_without_numpy_says_so(standalone,
                                                                               tmp_path):
    folder = extracted(standalone, "T3Controller", tmp_path / "standalone")
    out, stderr = stdlib_host(interpreter("3.13"), folder, "-S")
    assert not out["instantiated"]
    carried = f"Python {sys.version_info.major}.{sys.version_info.minor}"
    assert "imports numpy" in stderr and f"carries {carried}" in stderr, stderr

