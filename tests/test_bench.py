"""harness/bench.py end to end in its quick form: what it writes, not how fast (timing targets
are the benchmark's to report, not a test's to assert on a noisy machine)."""
import json
import math
import subprocess
import sys

from conftest import ROOT

KEYS = ("cosim_wall_s", "direct_wall_s", "master_overhead_fraction", "controller_step_us",
        "noop_step_us")


def test_quick_bench_writes_every_figure(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "harness" / "bench.py"), "--quick",
                        "--repeats", "1", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    b = json.loads((tmp_path / "bench.json").read_text())
    for key in KEYS:
        assert math.isfinite(b[key]) and b[key] > 0, key
    assert 0 < b["master_overhead_fraction"] < 1
    # the direct-call baseline runs the very step functions of the FMUs: same trajectory
    assert b["direct_equals_cosim"] < 1e-9
    # and so do the FMU classes driven in Python, without the FMI layer, to the bit
    assert b["slaves_equal_cosim"] == 0.0
    assert set(b["engines_wall_s"]) == {"gauss-seidel", "jacobi", "python loop", "direct",
                                        "slaves", "reference", "libcosim"}
    assert all(w > 0 for w in b["engines_wall_s"].values())
    assert set(b["sets"]) == {"3", "5", "7"}
    assert all(r["controller_step_us"] > 0 for r in b["sets"].values())
    assert len(b["steps"]["10000"]["rss_mib"]) >= 10
    assert b["controller"]["direct_step_us"] > 0 and b["floor"]["get_real_us"] > 0
    for line in ("FMI call floor", "direct-call baseline", "targets"):
        assert line in r.stdout
