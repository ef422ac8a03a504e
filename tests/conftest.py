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


def run_child(case, dist, *args, timeout=300, env=None):
    """Run tests/fmu_child.py CASE in a child process (env: variables to add to its
    environment); the host must exit cleanly."""
    import json
    import os

    r = subprocess.run([sys.executable, str(ROOT / "tests" / "fmu_child.py"), case, str(dist),
                        *map(str, args)], capture_output=True, text=True, timeout=timeout,
                       env={**os.environ, **(env or {})})
    assert r.returncode == 0, f"child exited with {r.returncode}:\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.strip().splitlines()[-1])
