"""Studies on Dask (``dask.distributed``): the same study on a laptop and on a cluster, and
nothing lost when a worker dies.

* :func:`open_client` connects to a running ``dask scheduler`` (``--scheduler ADDRESS``), or
  starts a local cluster of one single-threaded worker process per core.
* :class:`CaseLog` writes each case's result the moment it arrives, one row per case in
  ``cases.csv`` (flushed), so a study stopped at any point keeps what it finished; ``--resume``
  runs only the cases not in it.  At the end the rows also go to ``cases.parquet``
  (pyarrow), their parameters and results as columns.
* :func:`run_cases` submits the cases not yet logged, as many at a time as the workers have
  threads, and logs each as it completes.  A worker
  that dies (SIGKILL, a segfault in an FMU) loses no case: the scheduler runs its cases
  again elsewhere.  A case that kills its worker twice is logged as ``crashed`` with its
  parameters, and the study goes on.  That needs the scheduler's ``allowed-failures`` at 1
  (SCHEDULER_CONFIG); a scheduler started by hand takes it from
  ``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1``, and one started without it is named.

The FMUs reach the workers as files.  A local cluster's workers take them from dist/, the path
they share with the study.  A scheduler's workers get them sent, once per worker
(:class:`ShippedFmus`, a worker plugin that writes them into the worker's own directory), so
the workers need the package installed and nothing else of the study's machine.  Each worker
process extracts an FMU once (harness.core.fmu) and frees its instances after each case.

:func:`run_study` is what each study's command calls: its cases, logged in its output folder,
on the cluster its :class:`Cluster` names (:func:`add_arguments` gives every command the same
options, the engine that runs the cases among them: harness/studies/engine_choice.py).
"""
import contextlib
import csv
import hashlib
import json
import os
import sys
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path

from harness.core.extras import requires
from harness.studies import engine_choice
from harness.studies.catalog import FMU_FOLDER_VARIABLE, fmu_folder

with requires("studies", "the studies' Dask cluster"):
    import dask
    import pyarrow as pa
    import pyarrow.parquet as pq
    from distributed import Client, LocalCluster, WorkerPlugin, as_completed
    from distributed.scheduler import KilledWorker
    from tqdm import tqdm

# a case that kills the worker running it is run once more, then logged as crashed
ALLOWED_FAILURES = 1
SCHEDULER_CONFIG = {"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}
FIELDS = ("key", "status", "message", "params", "result")


@dataclass(frozen=True)
class Case:
    """One run of a study: a key unique in the study, and the parameters its function takes
    (JSON-serialisable)."""

    key: str
    params: dict


@dataclass(frozen=True)
class Cluster:
    """Where a study's cases run.

    Parameters
    ----------
    scheduler : str or None
        Address of a running ``dask scheduler`` (``tcp://10.0.0.5:8786``); None starts a local
        cluster.
    workers : int or None
        The local cluster's worker processes (default: one per core).
    progress : bool
        Show the progress bar.
    """

    scheduler: str | None = None
    workers: int | None = None
    progress: bool = True


class ShippedFmus(WorkerPlugin):
    """The project's FMU files, sent with the plugin to every worker of a scheduler (those
    that join later too) and written, once per worker, into the worker's local directory,
    in a folder named by their digest (a study with other builds of the FMUs gets another).

    Parameters
    ----------
    files : dict
        {file name: its bytes}.
    """

    name = "t3nwr-fmus"

    def __init__(self, files):
        self.files = dict(files)
        digest = hashlib.sha256()
        for name in sorted(self.files):
            digest.update(name.encode() + b"\0" + self.files[name])
        self.digest = digest.hexdigest()[:16]

    @classmethod
    def of_folder(cls, folder):
        """The FMUs (``*.fmu``) of `folder`."""
        return cls({path.name: path.read_bytes() for path in sorted(Path(folder).glob("*.fmu"))})

    def setup(self, worker):
        folder = Path(worker.local_directory) / "fmus" / self.digest
        if not folder.is_dir():
            folder.parent.mkdir(parents=True, exist_ok=True)
            part = Path(tempfile.mkdtemp(dir=folder.parent))
            for name, data in self.files.items():
                (part / name).write_bytes(data)
            part.rename(folder)
        os.environ[FMU_FOLDER_VARIABLE] = str(folder)


def scheduler_settings():
    """The settings of SCHEDULER_CONFIG in this process's Dask config (run on a scheduler)."""
    return {name: dask.config.get(name) for name in SCHEDULER_CONFIG}


def settings_warnings(settings):
    """What a scheduler whose settings differ from SCHEDULER_CONFIG does to a study, and the
    environment variable that mends it, one line per setting."""
    effects = {"distributed.scheduler.allowed-failures":
               "a case that kills its worker is tried {value} + 1 times, not twice"}
    lines = []
    for name, wanted in SCHEDULER_CONFIG.items():
        value = settings.get(name)
        if value is not None and float(value) != float(wanted):
            variable = "DASK_" + name.upper().replace(".", "__").replace("-", "_")
            lines.append(f"{name.rsplit('.', 1)[1]} is {value}: "
                         f"{effects[name].format(value=value)}; start it with "
                         f"{variable}={wanted}")
    return lines


@contextlib.contextmanager
def open_client(scheduler=None, workers=None, fmus=None):
    """A Dask client: of the scheduler at `scheduler` (an address such as
    ``tcp://10.0.0.5:8786``), or of a local cluster of `workers` processes (default: one per
    core) with one thread each, closed on leaving.  A scheduler's workers are sent the FMUs
    of the folder `fmus` (default: the one this process takes them from)."""
    if scheduler:
        with Client(scheduler) as client:
            for line in settings_warnings(client.run_on_scheduler(scheduler_settings)):
                print(f"warning: the scheduler at {scheduler}: {line}", file=sys.stderr)
            client.register_plugin(ShippedFmus.of_folder(fmus or fmu_folder()))
            yield client
        return
    with dask.config.set(SCHEDULER_CONFIG):
        with LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                          processes=True, dashboard_address=":0") as cluster, \
                Client(cluster) as client:
            yield client


class CaseLog:
    """The results of a study's cases in `folder`: ``<name>.csv``, one row per case, appended
    as each arrives.  Rows already there (a study resumed) count as done."""

    def __init__(self, folder, name="cases"):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.path = self.folder / f"{name}.csv"
        self.rows = self._read() if self.path.exists() else []
        self.done = {row["key"] for row in self.rows}
        new = not self.path.exists()
        self._file = open(self.path, "a", newline="")
        self._writer = csv.DictWriter(self._file, FIELDS)
        if new:
            self._writer.writeheader()
            self._file.flush()

    def _read(self):
        with open(self.path, newline="") as f:
            return [{**row, "params": json.loads(row["params"]),
                     "result": json.loads(row["result"])} for row in csv.DictReader(f)]

    def write(self, case, status, message="", result=None):
        """Log one case (once: a key already logged is an error)."""
        if case.key in self.done:
            raise ValueError(f"case {case.key!r} is logged already")
        row = {"key": case.key, "status": status, "message": message, "params": case.params,
               "result": result or {}}
        self._writer.writerow({**row, "params": json.dumps(case.params),
                               "result": json.dumps(row["result"])})
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows.append(row)
        self.done.add(case.key)

    def close(self):
        self._file.close()

    def write_parquet(self):
        """``cases.parquet``: a column per field, per parameter and per result value."""
        records = [{"key": r["key"], "status": r["status"], "message": r["message"],
                    **{f"param.{k}": _cell(v) for k, v in r["params"].items()},
                    **{f"result.{k}": _cell(v) for k, v in r["result"].items()}}
                   for r in self.rows]
        names = sorted({name for record in records for name in record})
        table = pa.table({name: [record.get(name) for record in records] for name in names})
        path = self.folder / f"{self.name}.parquet"
        pq.write_table(table, path)
        return path


def _cell(value):
    """A value as one Parquet cell: numbers and text as they are, anything else as JSON."""
    return value if isinstance(value, (int, float, str, bool, type(None))) else json.dumps(value)


def run_cases(client, function, cases, log, progress=True):
    """Run function(case.params) -> result dict for each case not in `log`, on the client's
    workers, logging each as it completes: ``ok``, ``failed`` (the function raised: its
    message) or ``crashed`` (it killed its worker twice).  Returns the log's rows.
    `progress`: show a bar of these cases (True), or advance a tqdm bar of the caller's (a
    study of several calls, which closes it).

    At most as many cases are in flight as the workers have threads: a worker then holds only
    the case it runs, and a worker that dies counts against that case, not against cases
    queued behind it (the scheduler's count of failures is per case)."""
    keys = [case.key for case in cases]
    if len(set(keys)) != len(keys):
        raise ValueError("the cases' keys are not unique: "
                         f"{sorted({k for k in keys if keys.count(k) > 1})}")
    logged = {row["key"]: row["params"] for row in log.rows}
    for case in cases:
        if case.key in logged and logged[case.key] != json.loads(json.dumps(case.params)):
            raise ValueError(f"case {case.key!r} is in {log.path} with other parameters: "
                             "that log is of another study; take another folder")
    todo = [case for case in cases if case.key not in log.done]
    run = uuid.uuid4().hex[:8]          # task keys unique across studies on one scheduler
    counts = {"failed": 0, "crashed": 0}
    own_bar = not isinstance(progress, tqdm)
    if own_bar:
        bar = tqdm(total=len(cases), initial=len(cases) - len(todo), unit="case",
                   disable=not progress)
    else:
        bar = progress
        bar.update(len(cases) - len(todo))
    if not todo:                        # all logged already: no cluster needed
        if own_bar:
            bar.close()
        return log.rows
    waiting, running = list(reversed(todo)), {}
    finished = as_completed()

    def submit_while_room():
        room = max(1, sum(client.nthreads().values()))
        while waiting and len(running) < room:
            case = waiting.pop()
            future = client.submit(function, case.params, key=f"{case.key}-{run}", pure=False)
            running[future] = case
            finished.add(future)

    submit_while_room()
    for future in finished:
        case = running.pop(future)
        try:
            log.write(case, "ok", result=future.result())
        except KilledWorker:
            counts["crashed"] += 1
            log.write(case, "crashed", "the case killed its worker process twice")
        except Exception as exc:        # noqa: BLE001 -- the case's own failure, logged
            counts["failed"] += 1
            log.write(case, "failed", f"{type(exc).__name__}: {exc}")
        bar.update()
        bar.set_postfix(running=len(running), **counts)
        submit_while_room()
    if own_bar:
        bar.close()
    return log.rows


def add_arguments(ap, name="cases", engine=engine_choice.DEFAULT):
    """The options every study's command takes: --engine, --scheduler, --workers, --resume
    and --no-progress (`name`: the study's log, DIR/<name>.csv, as the help says it;
    `engine`: the study's default engine)."""
    ap.add_argument("--engine", choices=engine_choice.CHOICES, default=engine,
                    help=f"what runs each case (default {engine}): master, our master on "
                         "fmpy's FMI API ('fmpy' is its old name); libcosim; ecos; reference, "
                         "the paper's loop in one process, no FMUs")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="address of a running dask scheduler (default: a local cluster)")
    where.add_argument("--workers", type=int,
                       help="worker processes of the local cluster (default: one per core)")
    ap.add_argument("--resume", action="store_true",
                    help=f"keep DIR/{name}.csv and run only the cases not in it")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")


def cluster_of(ap, args, out, name="cases"):
    """The Cluster of parsed arguments; refuses (ap.error) a bad --workers, and an existing
    log in `out` without --resume.  An old engine name in args.engine is replaced by its
    new one, with a note."""
    args.engine = engine_choice.chosen(args.engine)
    if args.workers is not None and args.workers < 1:
        ap.error("--workers must be at least 1")
    log = Path(out) / f"{name}.csv"
    if log.exists() and not args.resume:
        ap.error(f"{log} exists: pass --resume to go on with it, or another --out")
    return Cluster(args.scheduler, args.workers, progress=not args.no_progress)


def run_study(function, cases, cluster=Cluster(), folder=None, name="cases"):
    """Run function(case.params) for each case on the cluster, logging each in
    ``folder/<name>.csv`` (and, at the end, ``<name>.parquet``); cases already in the log are
    not run again.  Without a folder, the log is a temporary one.

    Returns
    -------
    list of dict
        The log's row of each case, in the order of `cases` (:func:`outcome` reads one).
    """
    with contextlib.ExitStack() as stack:
        if folder is None:
            folder = stack.enter_context(tempfile.TemporaryDirectory(prefix="study-"))
        log = CaseLog(folder, name)
        try:
            with open_client(cluster.scheduler, cluster.workers) as client:
                run_cases(client, function, cases, log, cluster.progress)
        finally:
            log.close()
        log.write_parquet()
        rows = {row["key"]: row for row in log.rows}
        return [rows[case.key] for case in cases]


def outcome(row):
    """A logged case as its study reads it: the result, or the parameters and why none."""
    if row["status"] == "ok":
        return row["result"]
    return {**row["params"], "ended": f"{row['status']}: {row['message']}", "tracks": False}
