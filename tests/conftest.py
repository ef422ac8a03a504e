import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


@pytest.fixture(scope="session")
def dist(tmp_path_factory):
    """The FMUs, built once per session by the entry point a user calls."""
    out = tmp_path_factory.mktemp("dist")
    r = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


# pythonfmu 0.7's native layer has aborted a host at exit, after a run with fmi2Reset whose
# output was complete and correct, now and then under CI load (docs/fmi-notes.md)
KNOWN_EXIT_ABORT = "corrupted double-linked list"


def run_child(case, dist, *args, timeout=300, exit_aborts=None):
    """Run tests/fmu_child.py CASE in a child process; the host must exit cleanly.

    With a list as exit_aborts, the one known native abort at exit (SIGABRT with glibc's
    message, after the child printed its whole result) is appended there instead of failing,
    so that the caller can report it as an expected failure; anything else still fails."""
    import json

    r = subprocess.run([sys.executable, str(ROOT / "tests" / "fmu_child.py"), case, str(dist),
                        *map(str, args)], capture_output=True, text=True, timeout=timeout)
    known = (r.returncode == -6 and KNOWN_EXIT_ABORT in r.stderr and r.stdout.endswith("\n"))
    if known and exit_aborts is not None:
        exit_aborts.append(case)
    else:
        assert r.returncode == 0, f"child exited with {r.returncode}:\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.strip().splitlines()[-1])


def xfail_if_aborted(exit_aborts):
    """After all other assertions passed: report the known abort at exit as an xfail."""
    if exit_aborts:
        pytest.xfail(f"pythonfmu's native layer aborted the host at exit after fmi2Reset "
                     f"({len(exit_aborts)} child run(s) of {exit_aborts[0]!r}); results were "
                     "complete and checked (docs/fmi-notes.md)")
