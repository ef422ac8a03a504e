"""harness/studies/cluster.py: studies on a real Dask cluster.

The tests start a scheduler and two workers on 127.0.0.1 with the `dask scheduler` and
`dask worker` commands (each worker under its nanny, which restarts it when it dies), run
cases on them, and check that nothing is lost: a worker SIGKILLed while it runs a case loses
no case, and a case whose FMU (tests/studies/crashing_fmu.py, with our binary) segfaults its
worker is tried twice, logged as crashed, and the rest finish.  The Monte Carlo cases must
equal, to the bit, the same cases run here, serially.
"""
import csv
import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from fmpy.validation import validate_fmu
from pythonfmu import FmuBuilder

import build_fmu
from conftest import harness_command
from harness.studies import montecarlo, success_rates
from harness.studies.cluster import (ALLOWED_FAILURES, FMU_FOLDER_VARIABLE, Case, CaseLog,
                                     Cluster, ShippedFmus, run_cases, run_study,
                                     scheduler_settings, settings_warnings)


def comparable(result):
    """A case's result without its wall time (the only figure that differs between runs)."""
    return {k: v for k, v in result.items() if k != "wall_s"}


def kill_a_busy_worker(client, killed):
    """SIGKILL the process of the first worker seen running a case; its address goes into
    `killed`."""
    while True:
        busy = [address for address, keys in client.processing().items() if keys]
        if busy:
            pids = client.run(os.getpid, workers=busy[:1])
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append(busy[0])
            return
        time.sleep(0.05)


@pytest.mark.slow
def test_a_worker_killed_mid_study_loses_no_case(cluster, tmp_path, dist, monkeypatch):
    monkeypatch.setenv(FMU_FOLDER_VARIABLE, str(dist))      # the workers' FMUs, here too
    cases = montecarlo.cases(6, 11, ["T3Controller"], stop=2.0)
    log = CaseLog(tmp_path / "study")
    killed = []
    killer = threading.Thread(target=kill_a_busy_worker, args=(cluster, killed), daemon=True)
    killer.start()
    rows = run_cases(cluster, montecarlo.run_draw, cases, log, progress=False)
    log.close()
    killer.join(timeout=60)
    assert killed, "no worker was seen running a case"
    assert sorted(r["key"] for r in rows) == sorted(c.key for c in cases)
    assert all(r["status"] == "ok" for r in rows), [r["message"] for r in rows]
    with open(log.path, newline="") as f:                   # each case once in the file
        assert sorted(row["key"] for row in csv.DictReader(f)) == sorted(c.key for c in cases)
    serial = {c.key: comparable(montecarlo.run_draw(c.params)) for c in cases}
    assert {r["key"]: comparable(r["result"]) for r in rows} == serial


@pytest.fixture(scope="module")
def crashing_fmu(tmp_path_factory):
    """CrashingFmu (tests/studies/crashing_fmu.py), built by pythonfmu with the project's own
    Linux binary, the loader, in place of pythonfmu's (as build_fmu.py puts it in); fmpy finds
    no problem in it."""
    folder = tmp_path_factory.mktemp("crashing_fmu")
    stock = Path(FmuBuilder.build_FMU(Path(__file__).with_name("crashing_fmu.py"), dest=folder))
    ours = build_fmu.native_loader.with_loader(stock, folder / "ours" / stock.name)
    assert validate_fmu(str(ours)) == []
    return ours


@pytest.mark.slow
def test_a_case_whose_fmu_segfaults_its_worker_is_crashed_and_the_rest_finish(
        cluster, tmp_path, crashing_fmu):
    """Five cases run CrashingFmu with fmpy on the workers, y = gain * t**2 to t = 1; c2's FMU
    segfaults in its step at t = 0.5, which kills the worker process: that case is tried
    ALLOWED_FAILURES + 1 times and logged as crashed with its parameters, the others end with
    the formula's values, and the nannies bring the workers back."""
    from crashing_case import run_fmu          # on the workers' PYTHONPATH too
    stop, step = 1.0, 0.01
    cases = [Case(f"c{i}", {"fmu": str(crashing_fmu), "gain": i + 1.0, "crash": i == 2,
                            "crash_time": 0.5, "attempts": str(tmp_path / f"c{i}.attempts"),
                            "stop": stop, "step": step})
             for i in range(5)]
    log = CaseLog(tmp_path / "study")
    run_cases(cluster, run_fmu, cases, log, progress=False)
    log.close()
    rows = {r["key"]: r for r in CaseLog(tmp_path / "study").rows}     # as cases.csv has them
    assert {k: r["status"] for k, r in rows.items()} == {
        "c0": "ok", "c1": "ok", "c2": "crashed", "c3": "ok", "c4": "ok"}, rows
    assert rows["c2"]["params"] == cases[2].params and rows["c2"]["result"] == {}
    attempts = (tmp_path / "c2.attempts").read_text().splitlines()
    assert attempts == ["attempt"] * (ALLOWED_FAILURES + 1)
    assert {k: r["result"] for k, r in rows.items() if k != "c2"} == {
        f"c{i}": {"time": pytest.approx(stop), "y": pytest.approx((i + 1.0) * stop ** 2),
                  "rows": round(stop / step) + 1} for i in (0, 1, 3, 4)}
    cluster.wait_for_workers(2, timeout=120)        # the nannies brought them back


@pytest.mark.slow
def test_a_resumed_log_runs_only_the_missing_cases(cluster, tmp_path):
    from crashing_case import run
    cases = [Case(f"c{i}", {"x": i}) for i in range(4)]
    first = CaseLog(tmp_path / "study")
    run_cases(cluster, run, cases[:2], first, progress=False)
    first.close()
    again = CaseLog(tmp_path / "study")
    assert again.done == {"c0", "c1"}
    rows = run_cases(cluster, run, cases, again, progress=False)
    again.close()
    assert sorted(r["key"] for r in rows) == ["c0", "c1", "c2", "c3"]
    table = pq.read_table(again.write_parquet()).to_pydict()
    assert sorted(table["key"]) == ["c0", "c1", "c2", "c3"]
    assert sorted(table["result.twice"]) == [0, 2, 4, 6]


def test_a_case_is_logged_once(tmp_path):
    log = CaseLog(tmp_path)
    log.write(Case("a", {"x": 1}), "ok", result={"y": 2})
    with pytest.raises(ValueError, match="logged already"):
        log.write(Case("a", {"x": 1}), "ok")
    log.close()
    assert CaseLog(tmp_path).rows[0]["result"] == {"y": 2}


def test_a_log_of_other_cases_under_the_same_keys_is_refused_before_any_runs(tmp_path):
    log = CaseLog(tmp_path)
    log.write(Case("a", {"x": 1.5, "names": ["p", "q"]}), "ok", result={"y": 2})
    log.close()
    again = CaseLog(tmp_path)
    with pytest.raises(ValueError, match="case 'a' is in .*cases.csv with other parameters"):
        run_cases(None, print, [Case("a", {"x": 1.25, "names": ["p", "q"]})], again)
    # the same parameters (a tuple is a list once logged) are the same case: nothing to run
    assert run_cases(None, print, [Case("a", {"x": 1.5, "names": ("p", "q")})], again,
                     progress=False) == again.rows
    again.close()


def test_cases_with_the_same_key_are_refused_before_any_runs(tmp_path):
    log = CaseLog(tmp_path)
    with pytest.raises(ValueError, match=r"not unique: \['a'\]"):
        run_cases(None, print, [Case("a", {}), Case("b", {}), Case("a", {})], log)
    log.close()
    assert log.rows == []


def test_the_draws_follow_the_documented_distributions():
    draws = [dict(((fmu, k), v) for fmu, k, v in montecarlo.draw(s)) for s in range(400)]
    f = [d[("plant", "f_linear")] for d in draws]
    assert -1.3 <= min(f) and max(f) <= -0.7
    noise = [d[("sensor", "noise_std")] for d in draws]
    assert 0 <= min(noise) and max(noise) <= 0.01
    sine = [d[("plant", "sine_frequency")] for d in draws]
    assert 0.2 <= min(sine) and max(sine) <= 1.2
    assert montecarlo.draw(5) == montecarlo.draw(5) != montecarlo.draw(6)


def test_wilson_interval():
    low, high = success_rates.wilson(18, 20)
    assert low == pytest.approx(0.699, abs=1e-3) and high == pytest.approx(0.972, abs=1e-3)
    assert success_rates.wilson(0, 10)[0] == 0.0
    assert success_rates.wilson(10, 10)[1] == pytest.approx(1.0, abs=1e-12)
    assert success_rates.wilson(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)


@pytest.mark.slow
def test_the_command_writes_every_file_and_resumes(tmp_path, dist):
    """`t3nwr montecarlo` on a local cluster of two: the files; then --resume runs nothing
    new, and the same --out without it is refused."""
    out = tmp_path / "mc"
    command = harness_command("montecarlo", "--samples", "2", "--controller", "T3Controller",
                              "--stop", "2", "--workers", "2", "--out", out, "--no-progress")
    r = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((out / "summary.json").read_text())["controllers"]["T3Controller"]
    assert summary["cases"] == 2 and 0 <= summary["successes"] <= 2
    low, high = summary["success_rate_95"]
    assert low <= summary["success_rate"] <= high
    assert (out / "montecarlo_ecdf.png").stat().st_size > 0
    assert pq.read_table(out / "cases.parquet").num_rows == 2
    before = (out / "cases.csv").read_text()
    r = subprocess.run(command + ["--resume"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and (out / "cases.csv").read_text() == before, r.stderr
    r = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "pass --resume" in r.stderr


@pytest.mark.slow
def test_a_scheduler_s_workers_are_sent_the_fmus_and_run_from_their_copy(
        cluster, tmp_path, dist, monkeypatch):
    """A study on a scheduler sends its workers the FMUs; the cases then run on each worker's
    own copy, with the results of a local cluster that shares the folder."""
    monkeypatch.setenv(FMU_FOLDER_VARIABLE, str(dist))      # what is sent, and shared locally
    cases = montecarlo.cases(3, 3, ["SMCController"], stop=0.5)
    shared = run_study(montecarlo.run_draw, cases, Cluster(workers=1, progress=False),
                       tmp_path / "shared")
    sent = run_study(montecarlo.run_draw, cases,
                     Cluster(cluster.scheduler.address, progress=False), tmp_path / "sent")
    digest = ShippedFmus.of_folder(dist).digest
    ran = 0
    from worker_probe import extracted_fmus        # on the workers' PYTHONPATH too
    for paths, local in cluster.run(extracted_fmus).values():
        mine = [p for p in paths if Path(p).name == "SMCController.fmu"]
        ran += bool(mine)
        assert mine in ([], [str(Path(local) / "fmus" / digest / "SMCController.fmu")]), paths
    assert ran >= 1
    assert [comparable(r["result"]) for r in sent] == [comparable(r["result"]) for r in shared]


@pytest.mark.slow
def test_a_scheduler_without_the_study_s_settings_is_named_with_the_mend(cluster):
    assert settings_warnings(cluster.run_on_scheduler(scheduler_settings)) == []
    said = settings_warnings({"distributed.scheduler.allowed-failures": 3})
    assert said == ["allowed-failures is 3: a case that kills its worker is tried 3 + 1 times, "
                    "not twice; start it with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1"]
    assert settings_warnings({"distributed.scheduler.allowed-failures": 1}) == []
