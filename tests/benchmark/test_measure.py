"""harness/benchmark/measure.py: the quick bench run (harness/bench.py --quick) end to end, what
it writes, not how fast (timing targets are the benchmark's to report, not a test's to assert
on a noisy machine); and the pieces that make its figures: medians, the table, the verdicts."""
import json
import math
import subprocess
import sys

import pytest

from conftest import ROOT
from harness.benchmark import measure

KEYS = ("cosim_wall_s", "direct_wall_s", "master_overhead_fraction", "controller_step_us",
        "noop_step_us")
DASK_KEYS = ("serial_wall_s", "cluster_wall_s", "pool_wall_s", "pool_efficiency",
             "cluster_vs_pool", "startup_s", "mean_case_s", "mean_loop_s",
             "overhead_per_case_s", "extract_s", "efficiency", "overhead_fraction",
             "cases_per_core_hour")


@pytest.mark.slow
def test_quick_bench_writes_every_figure(tmp_path, dist, standalone):
    """The bench's standalone T3Controller is the session's (in dist/standalone/)."""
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
    assert all(b["floor_ours"][k] > 0 for k in ("do_step_us", "get_real_us", "set_real_us"))
    robot = b["robot_controller"]
    assert robot["robot_step_us"] > 0 and robot["paper_step_us"] > 0 and robot["ratio"] > 0
    alone, ordinary = b["standalone"]["standalone"], b["standalone"]["ordinary"]
    assert alone["size_mb"] > 20 * ordinary["size_mb"]          # it carries its Python
    assert alone["first_instantiate_s"] > 0 and alone["step_us"] > 0 < ordinary["step_us"]
    for line in ("FMI call floor", "direct-call baseline", "targets", "T3UnicycleController",
                 "standalone and ordinary", "studies on Dask", "Dask parallel efficiency"):
        assert line in r.stdout
    check_dask(b["dask"])


def check_dask(d):
    """The studies on Dask of a quick bench: 4 cases of 2 s on 2 workers, every figure
    finite and positive, the efficiency and the overhead's fraction those of the walls
    beside them, and the cluster's results the serial ones to the bit but for wall time."""
    assert (d["cases"], d["stop"], d["workers"]) == (4, 2.0, 2)
    for key in DASK_KEYS:
        assert math.isfinite(d[key]) and d[key] > 0, key
    assert d["efficiency"] == d["serial_wall_s"] / (2 * d["cluster_wall_s"])
    assert d["pool_efficiency"] == d["serial_wall_s"] / (2 * d["pool_wall_s"])
    assert d["cluster_vs_pool"] == d["pool_wall_s"] / d["cluster_wall_s"]
    assert d["overhead_fraction"] == d["overhead_per_case_s"] / d["mean_case_s"]
    assert d["cases_per_core_hour"] == 3600 / d["mean_case_s"]
    assert d["equal_results"] is True
    records = d["records"]
    assert [r["key"] for r in records] == [f"T3Controller/{i}" for i in range(4)]
    for r in records:
        serial, cluster = dict(r["serial"]), dict(r["cluster"])
        assert serial.pop("wall_s") > 0 and cluster.pop("wall_s") > 0
        assert serial == cluster and serial["ended"] == "completed"
        # the cluster's cases ran on its two workers, the serial ones in the bench's process
        assert r["cluster_timing"]["worker"] != r["serial_timing"]["worker"]
    assert len({r["serial_timing"]["worker"] for r in records}) == 1
    assert len({r["cluster_timing"]["worker"] for r in records}) <= 2


def test_medians_are_per_key_over_runs():
    runs = [{"wall_s": 3.0, "us": 10.0}, {"wall_s": 1.0, "us": 30.0}, {"wall_s": 2.0, "us": 20.0}]
    assert measure.medians(runs) == {"wall_s": 2.0, "us": 20.0}
    calls = iter(runs)
    assert measure.median_of(3, lambda: next(calls)) == {"wall_s": 2.0, "us": 20.0}


def figures(gs=1.0, direct=0.9, libcosim=2.0, overhead=0.05, step_us=40.0, rss=(50.0, 51.0),
            robot_ratio=1.05, efficiency=0.9, dask_overhead=0.01):
    """A bench.json of the full benchmark, with the figures the verdicts look at."""
    steps = {str(n): {"wall_s": n * 1e-5, "rss_mib": list(rss)} for n in (1000, 10000, 100000,
                                                                         1000000)}
    return {"stop": 20.0, "cosim_wall_s": gs, "master_overhead_fraction": overhead,
            "controller_step_us": step_us, "steps": steps,
            "engines_wall_s": {"gauss-seidel": gs, "direct": direct, "libcosim": libcosim},
            "robot_controller": {"ratio": robot_ratio},
            "dask": {"workers": 2, "efficiency": efficiency, "overhead_fraction": dask_overhead}}


def test_verdicts_meet_and_miss_each_target():
    assert all(line.startswith("met   ") for line in measure.verdicts(figures()))
    missed = measure.verdicts(figures(gs=3.0, direct=1.0, libcosim=2.0, overhead=0.2,
                                      step_us=80.0, rss=(50.0, 60.0), robot_ratio=1.5,
                                      efficiency=0.8, dask_overhead=0.04))
    assert [line.split()[0] for line in missed] == ["MISSED"] * 6 + ["met"] + ["MISSED"] * 3
    assert "T3UnicycleController step <= 1.2 x T3Controller's" in missed[5]
    assert "co-simulation <= 1.25 x direct-call baseline: 3" in missed[0]
    assert "Dask parallel efficiency >= 0.85 on 2 workers: 0.8" in missed[8]
    assert "Dask overhead <= 3 % of a case: 0.04" in missed[9]
