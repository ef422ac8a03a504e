"""Studies on Dask in the bench: one batch of Monte Carlo cases (harness/studies/montecarlo.py)
run serially in this process and on a local cluster of single-threaded worker processes
(harness/studies/cluster.py), and what the distributed path costs.

Every case runs through :func:`timed_draw`, in this process as on a worker: it extracts the
case's FMUs (once per process, harness.core.fmu), then times ``montecarlo.run_draw``, the case
function, which builds its own FMU instances.  So the serial and the distributed runs do the
same work per case, and the time a worker spends outside the case function is the cost of
the distributed path.

The figures (:func:`batch_figures` of each run of the batch, :func:`bench_figures` of their
medians):

* the serial wall: from the first case's start to the last case's end, in this process;
* the cluster's wall: from the call that submits the first case (``run_cases``) to the last
  result logged; the cluster's start-up (the processes, and each worker importing this
  module, and through it the case function's) is timed apart and is not in it;
* the parallel efficiency: serial wall / (workers x cluster wall);
* the machine's own parallel efficiency, the ceiling of the cluster's: the same batch on a
  plain pool of as many spawned processes (``concurrent.futures``, one case at a time per
  process, no Dask), serial wall / (workers x pool wall).  Two processes that share a VM's
  cores, caches and memory bandwidth run each case slower than one process alone; the ratio
  pool wall / cluster wall is then what Dask itself costs (1 when nothing);
* the overhead per case, from the workers' point of view: each worker's busy wall (from the
  first submission to the end of its last case) minus the time it spent inside the case
  function, summed over the workers and divided by the number of cases.  It holds the
  scheduling and the transfers of each case and of its result, the log of each result
  before the next case is submitted, and the FMU extraction on each worker's first case.
  It is given as a fraction of the mean serial case;
* the cases one core runs per hour: 3600 / the mean serial case wall (the whole case
  function, not only its stepping loop).

The times across processes are ``time.time()`` stamps: the cluster is local, so they are of
one clock.
"""
import json
import os
import socket
import statistics
import tempfile
import time
from dataclasses import asdict, dataclass, fields

from harness.core.fmu import extract_once
from harness.studies import montecarlo
from harness.studies.catalog import SENSOR_ACTUATOR_CONFIG, case_system
from harness.studies.cluster import CaseLog, open_client, run_cases
from harness.studies.runs import pool

WORKERS = 2
CONTROLLER = "T3Controller"
SEED = 19                       # the batch's draws (montecarlo.cases)
CASES = {False: 8, True: 4}     # cases of the full bench and of --quick
STOP = {False: 20.0, True: 2.0}
WALL_KEY = "wall_s"             # the one result of a case that is not the same on every run


@dataclass(frozen=True)
class CaseTiming:
    """Where and when one case ran, as :func:`timed_draw` measured it in the process that ran
    it.

    Attributes
    ----------
    worker : str
        The process: ``host:pid``.
    started, ended : float
        ``time.time()`` at the start and at the end of :func:`timed_draw`.
    extract_s : float
        The wall of extracting the case's FMUs (0 in a process that has them already).
    function_s : float
        The wall of the case function, ``montecarlo.run_draw``.
    """

    worker: str
    started: float
    ended: float
    extract_s: float
    function_s: float


@dataclass(frozen=True)
class Batch:
    """One run of the batch, serial or on the cluster.

    Attributes
    ----------
    wall_s : float
        Its wall: the first submission (or the first case's start) to the last result.
    submitted : float
        ``time.time()`` at that first submission or start.
    results : list of dict
        Each case's result, in the order of the cases.
    timings : list of CaseTiming
        Each case's timing, in the same order.
    startup_s : float
        The cluster's start-up, before `submitted` (0 for the serial run).
    """

    wall_s: float
    submitted: float
    results: list
    timings: list
    startup_s: float = 0.0


@dataclass(frozen=True)
class BatchFigures:
    """The figures of one serial run and one cluster run of the same batch (the module's
    docstring defines them); :func:`bench_figures` takes their medians over repeats."""

    serial_wall_s: float
    cluster_wall_s: float
    pool_wall_s: float
    startup_s: float
    mean_case_s: float
    mean_loop_s: float
    overhead_per_case_s: float
    extract_s: float
    equal_results: bool


def batch_cases(quick=False):
    """The batch: Monte Carlo draws of the controller (4 per worker, of 20 s; with `quick`
    2 per worker, of 2 s)."""
    return montecarlo.cases(CASES[quick], SEED, [CONTROLLER], STOP[quick])


def draw_fmus(params):
    """The FMU files a Monte Carlo case (Case.params) opens: those of its system."""
    return list(case_system(SENSOR_ACTUATOR_CONFIG, params["controller"]).fmus.values())


def timed_draw(params):
    """One Monte Carlo case, timed in the process that runs it: its FMUs extracted first
    (timed apart, so that the case function's own wall is what a process with the FMUs
    extracted spends), then ``montecarlo.run_draw(params)``.

    Returns
    -------
    dict
        ``{"result": the case's result, "timing": a CaseTiming as a dict}`` (JSON, for the
        study's log).
    """
    started, clock = time.time(), time.perf_counter()
    for path in draw_fmus(params):
        extract_once(path)
    extracted = time.perf_counter()
    result = montecarlo.run_draw(params)
    done = time.perf_counter()
    timing = CaseTiming(f"{socket.gethostname()}:{os.getpid()}", started, time.time(),
                        extracted - clock, done - extracted)
    return {"result": result, "timing": asdict(timing)}


def ready(_=None):
    """Nothing: run on every worker (and pool process) at start-up, it makes each import this
    module (and the case function's) before the batch is timed; the FMUs are extracted in
    each process's first case, on both sides."""
    return os.getpid()


def batch_of(outputs, wall_s, submitted, startup_s=0.0):
    """A Batch of :func:`timed_draw`'s outputs, in the order of the cases."""
    return Batch(wall_s, submitted, [out["result"] for out in outputs],
                 [CaseTiming(**out["timing"]) for out in outputs], startup_s)


def completed(cases, batch, where):
    """`batch`, when every case of it ran its 20 s (or its stop) to the end.

    Raises
    ------
    RuntimeError
        Naming the cases that ended early (an FMU's error): their walls are not a case's.
    """
    bad = [f"{case.key}: {result['ended']}" for case, result in zip(cases, batch.results)
           if result["ended"] != "completed"]
    if bad:
        raise RuntimeError(f"cases that ended early {where}: " + "; ".join(bad))
    return batch


def run_serial(cases):
    """The batch, one case after the other, in this process."""
    submitted, start = time.time(), time.perf_counter()
    outputs = [timed_draw(case.params) for case in cases]
    return completed(cases, batch_of(outputs, time.perf_counter() - start, submitted),
                     "in this process")


def run_on_cluster(cases, workers=WORKERS):
    """The batch on a local cluster of `workers` single-threaded processes, through the
    study's runner (``run_cases``, its log in a temporary folder).  The cluster is started,
    and its workers have imported the case function, before the timed part.

    Raises
    ------
    RuntimeError
        When a case did not end ``ok`` on the cluster, or ended early.
    """
    start = time.perf_counter()
    with open_client(workers=workers) as client, \
            tempfile.TemporaryDirectory(prefix="bench-dask-") as folder:
        client.run(ready)
        startup_s = time.perf_counter() - start
        log = CaseLog(folder)
        try:
            submitted, clock = time.time(), time.perf_counter()
            rows = run_cases(client, timed_draw, cases, log, progress=False)
            wall_s = time.perf_counter() - clock
        finally:
            log.close()
    by_key = {row["key"]: row for row in rows}
    bad = [f"{key}: {row['status']} {row['message']}" for key, row in by_key.items()
           if row["status"] != "ok"]
    if bad:
        raise RuntimeError("cases that did not run on the cluster: " + "; ".join(bad))
    batch = batch_of([by_key[case.key]["result"] for case in cases], wall_s, submitted,
                     startup_s)
    return completed(cases, batch, "on the cluster")


def run_on_pool(cases, workers=WORKERS):
    """The wall of the batch on a pool of `workers` spawned processes without Dask, the
    cases handed out one at a time; the pool is started, and its processes have imported the
    case function, before the timed part."""
    with pool(workers) as executor:
        list(executor.map(ready, range(workers)))
        start = time.perf_counter()
        outputs = list(executor.map(timed_draw, [case.params for case in cases]))
        wall_s = time.perf_counter() - start
    return completed(cases, batch_of(outputs, wall_s, 0.0), "on the pool")


def worker_overhead_s(batch):
    """The time the workers spent on the batch outside the case function: per worker, its
    busy wall (the first submission to the end of its last case) minus its cases' walls
    inside the function, summed over the workers."""
    busy, inside = {}, {}
    for timing in batch.timings:
        busy[timing.worker] = max(busy.get(timing.worker, 0.0), timing.ended - batch.submitted)
        inside[timing.worker] = inside.get(timing.worker, 0.0) + timing.function_s
    return sum(busy[worker] - inside[worker] for worker in busy)


def without_wall(result):
    """A case's result as JSON text without its wall time: equal texts are equal results,
    to the bit (JSON writes floats as their shortest repr, which reads back exactly)."""
    return json.dumps({k: v for k, v in result.items() if k != WALL_KEY}, sort_keys=True)


def equal_results(a, b):
    """Whether two runs of the batch gave the same results, to the bit, but for wall time."""
    return [without_wall(r) for r in a.results] == [without_wall(r) for r in b.results]


def batch_figures(serial, cluster, plain):
    """The BatchFigures of a serial, a cluster and a plain pool run of the same batch."""
    n = len(serial.timings)
    extracts = {}
    for timing in cluster.timings:
        extracts[timing.worker] = extracts.get(timing.worker, 0.0) + timing.extract_s
    return BatchFigures(
        serial_wall_s=serial.wall_s, cluster_wall_s=cluster.wall_s, pool_wall_s=plain.wall_s,
        startup_s=cluster.startup_s,
        mean_case_s=statistics.fmean(t.function_s for t in serial.timings),
        mean_loop_s=statistics.fmean(r[WALL_KEY] for r in serial.results),
        overhead_per_case_s=worker_overhead_s(cluster) / n,
        extract_s=statistics.fmean(extracts.values()),
        equal_results=equal_results(serial, cluster) and equal_results(serial, plain))


def case_records(cases, serial, cluster):
    """Each case of a batch: its key, and its results and timings, serial and on the
    cluster."""
    return [{"key": case.key, "serial": s, "cluster": c, "serial_timing": asdict(st),
             "cluster_timing": asdict(ct)}
            for case, s, c, st, ct in zip(cases, serial.results, cluster.results,
                                          serial.timings, cluster.timings)]


def bench_figures(repeats=1, quick=False, workers=WORKERS):
    """The bench's figures of studies on Dask, as bench.json holds them under ``dask``: the
    medians over `repeats` runs of the batch, serial then on a new cluster each time; the
    efficiency, the overhead's fraction and the cases per core-hour from those medians; the
    first run's cases.

    Returns
    -------
    dict
        ``cases``, ``stop``, ``workers``, the BatchFigures' medians (``equal_results``: true
        when every run's were), ``efficiency``, ``pool_efficiency``, ``cluster_vs_pool``,
        ``overhead_fraction``,
        ``cases_per_core_hour`` and ``records`` (the first run's cases).
    """
    cases = batch_cases(quick)
    runs, records = [], None
    for _ in range(repeats):
        serial = run_serial(cases)
        cluster = run_on_cluster(cases, workers)
        runs.append(batch_figures(serial, cluster, run_on_pool(cases, workers)))
        records = records or case_records(cases, serial, cluster)
    medians = {f.name: statistics.median(getattr(run, f.name) for run in runs)
               for f in fields(BatchFigures) if f.name != "equal_results"}
    return {"cases": len(cases), "stop": cases[0].params["stop"], "workers": workers,
            **medians, "equal_results": all(run.equal_results for run in runs),
            "efficiency": medians["serial_wall_s"] / (workers * medians["cluster_wall_s"]),
            "pool_efficiency": medians["serial_wall_s"] / (workers * medians["pool_wall_s"]),
            "cluster_vs_pool": medians["pool_wall_s"] / medians["cluster_wall_s"],
            "overhead_fraction": medians["overhead_per_case_s"] / medians["mean_case_s"],
            "cases_per_core_hour": 3600.0 / medians["mean_case_s"],
            "records": records}
