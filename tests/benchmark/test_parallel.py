"""harness/benchmark/parallel.py: how the bench's figures of studies on Dask are made from the
timings of a batch (on made-up timings, so no cluster and no timing thresholds), and the
timed case a worker runs (on a short case in this process).  The quick bench end to end, on
a real cluster, is test_measure.py's."""
import json

import pytest

from harness.benchmark import parallel
from harness.benchmark.parallel import Batch, CaseTiming


def timing(worker, started, ended, function_s, extract_s=0.0):
    return CaseTiming(worker, started, ended, extract_s, function_s)


def result(e, wall):
    return {"ended": "completed", "late_max_abs_e": e, "rmse": {"x1e": e / 2}, "wall_s": wall}


def batch(wall_s, timings, results=None, submitted=100.0, startup_s=0.0):
    results = results or [result(0.01 * (i + 1), 1.0) for i in range(len(timings))]
    return Batch(wall_s, submitted, results, timings, startup_s)


def test_overhead_is_each_workers_busy_wall_outside_the_case_function():
    # worker a: busy from the submission at 100 to its last end at 110, 9 s in its cases;
    # worker b: busy to 109, 8.5 s in its cases
    cluster = batch(10.5, [timing("a", 100.5, 105.0, 4.4, extract_s=0.1),
                           timing("b", 100.4, 104.5, 4.0),
                           timing("a", 105.2, 110.0, 4.6),
                           timing("b", 104.6, 109.0, 4.5)])
    assert parallel.worker_overhead_s(cluster) == pytest.approx((10.0 - 9.0) + (9.0 - 8.5))


def test_results_compare_to_the_bit_but_for_wall_time():
    a = batch(1.0, [timing("s", 0, 1, 1.0)], [result(0.1, 1.0)])
    assert parallel.equal_results(a, batch(1.0, a.timings, [result(0.1, 7.0)]))
    one_ulp = 0.1 + 2 ** -56
    assert one_ulp != 0.1
    assert not parallel.equal_results(a, batch(1.0, a.timings, [result(one_ulp, 1.0)]))


def test_batch_figures_of_a_serial_and_a_cluster_run():
    serial = batch(8.0, [timing("me", 0, 2, 2.0, extract_s=0.05)] * 2
                   + [timing("me", 0, 2, 1.0)] * 2,
                   [result(0.01 * i, 1.5) for i in range(4)])
    cluster = batch(3.0, [timing("a", 100.2, 101.5, 1.2, extract_s=0.1),
                          timing("b", 100.1, 101.6, 1.4, extract_s=0.3),
                          timing("a", 101.6, 102.9, 1.2), timing("b", 101.7, 102.8, 1.1)],
                    [result(0.01 * i, 2.5) for i in range(4)], startup_s=4.0)
    plain = batch(4.5, serial.timings, [result(0.01 * i, 2.0) for i in range(4)])
    f = parallel.batch_figures(serial, cluster, plain)
    assert (f.serial_wall_s, f.cluster_wall_s, f.pool_wall_s, f.startup_s) == (8.0, 3.0, 4.5,
                                                                                4.0)
    assert f.mean_case_s == 1.5 and f.mean_loop_s == 1.5
    assert f.overhead_per_case_s == pytest.approx(((2.9 - 2.4) + (2.8 - 2.5)) / 4)
    assert f.extract_s == pytest.approx(0.2)          # the mean over the workers
    assert f.equal_results


def test_bench_figures_are_medians_and_the_ratios_of_the_medians(monkeypatch):
    def run_pair(serial_wall, cluster_wall):
        """A serial batch of 4 equal cases, and a cluster batch with 0.2 s per worker outside
        its two cases."""
        return (batch(serial_wall, [timing("me", 0, 1, serial_wall / 4)] * 4),
                batch(cluster_wall, [timing(w, 100, 100 + cluster_wall, cluster_wall / 2 - 0.1)
                                     for w in "aabb"], startup_s=3.0))

    pairs, current = [run_pair(9.0, 5.0), run_pair(8.0, 4.0), run_pair(10.0, 6.0)], []
    monkeypatch.setattr(parallel, "run_serial",
                        lambda cases: (current.insert(0, pairs.pop(0)), current[0][0])[1])
    monkeypatch.setattr(parallel, "run_on_cluster", lambda cases, workers: current[0][1])
    monkeypatch.setattr(parallel, "run_on_pool",
                        lambda cases, workers: batch(current[0][1].wall_s - 0.5,
                                                     current[0][0].timings))
    d = parallel.bench_figures(repeats=3, quick=True)
    assert (d["cases"], d["stop"], d["workers"]) == (4, 2.0, 2)
    assert (d["serial_wall_s"], d["cluster_wall_s"], d["mean_case_s"]) == (9.0, 5.0, 2.25)
    assert d["efficiency"] == 9.0 / (2 * 5.0)
    assert d["pool_wall_s"] == 4.5 and d["pool_efficiency"] == 9.0 / (2 * 4.5)
    assert d["cluster_vs_pool"] == 4.5 / 5.0
    assert d["overhead_per_case_s"] == pytest.approx(0.1)   # 0.2 s per worker, 4 cases
    assert d["overhead_fraction"] == d["overhead_per_case_s"] / 2.25
    assert d["cases_per_core_hour"] == 3600 / 2.25
    assert d["equal_results"] is True
    assert [r["key"] for r in d["records"]] == [f"T3Controller/{i}" for i in range(4)]
    assert d["records"][0]["serial_timing"]["function_s"] == 9.0 / 4    # the first run's
    json.dumps(d)


def test_the_timed_case_is_the_case_function_with_its_timing(dist):
    case = parallel.batch_cases(quick=True)[0]
    params = {**case.params, "stop": 0.05}
    out = parallel.timed_draw(params)
    json.dumps(out)                     # what the study's log writes
    t = CaseTiming(**out["timing"])
    assert t.started < t.ended and t.function_s > 0 and t.extract_s >= 0
    assert t.ended - t.started >= t.function_s + t.extract_s
    assert parallel.without_wall(out["result"]) == parallel.without_wall(
        parallel.montecarlo.run_draw(params))
    assert out["result"]["wall_s"] < t.function_s   # the loop's wall is inside the case's


def test_a_case_that_ends_early_is_refused():
    cases = parallel.batch_cases(quick=True)[:2]
    good = batch(1.0, [timing("me", 0, 1, 0.5)] * 2)
    assert parallel.completed(cases, good, "here") is good
    early = batch(1.0, good.timings, [result(0.1, 1.0), {"ended": "error: x", "success": False}])
    with pytest.raises(RuntimeError, match="T3Controller/1: error: x"):
        parallel.completed(cases, early, "here")
