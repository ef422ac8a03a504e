"""What the tests share.

- Where they write: the session's temporary folders, never the checkout, which the run
  compares with what it was at the start (`pytest_sessionfinish`); every harness run takes
  the project's FMUs from the folder T3NWR_FMU_FOLDER names (`fmus_outside_the_checkout`,
  `the_session_fmus`), and the masters' C loop is built in the session's folder
  (T3NWR_NATIVE_FOLDER).
- What is made once per session for every test worker (`shared_once`, under a file lock):
  the FMUs (`dist`, `standalone`) and the paper's run on each of our masters (`paper_cosim`).
- The order the two workers take the files in (`LONGEST_FIRST`), and parametrisations of
  which the quick tier runs a few (`slow_except`).
- Runs: a child process that drives FMUs through plain fmpy (`run_child`); cosim.py in a
  child process and in this one (`run_cosim`, `cosim_in_process`, and any command's main:
  `command_in_process`; the `t3nwr` command in a child: `run_harness`,
  `harness_command`) and its result files (`read_results`, `read_metrics`); a Ctrl-C of
  a cosim.py run at a point it cannot have passed (`interrupt_through_fifo`).
- FMU files that hold a model description only (`fake_fmu`), for the tests of what reads
  one and runs none; an exported SSP package of the paper's system (`exported`); a real Dask
  cluster on 127.0.0.1 (`cluster`).

The harness and build_fmu are installed (pip install -e .): nothing is put on sys.path here.
"""
import csv
import io
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import hypothesis
import pytest
from distributed import Client
from filelock import FileLock

from harness import cosim
from harness.core.stepping import NATIVE_FOLDER_VARIABLE
from harness.studies.cluster import ALLOWED_FAILURES, FMU_FOLDER_VARIABLE

ROOT = Path(__file__).resolve().parents[1]
# hypothesis keeps no example database (.hypothesis/ in the working folder; its other caches:
# hypothesis_outside_the_checkout): nothing of a test run is written into the checkout
hypothesis.settings.register_profile("t3nwr", database=None)
hypothesis.settings.load_profile("t3nwr")
FMU_CHILD = ROOT / "tests" / "fmus" / "fmu_child.py"
DASK = Path(sys.executable).with_name("dask")


# what a test run may leave in the checkout: Python's and pytest's caches
CACHES = {".git", "__pycache__", ".pytest_cache"}
CHECKOUT_BEFORE = pytest.StashKey[dict]()


def checkout_files():
    """{path: mtime} of the checkout's files and folders, caches (CACHES, *.egg-info) left
    out."""
    found = {}
    for folder, subfolders, files in os.walk(ROOT):
        subfolders[:] = [d for d in subfolders if d not in CACHES and not d.endswith(".egg-info")]
        for name in subfolders + files:
            path = Path(folder, name)
            found[path] = path.lstat().st_mtime_ns
    return found


def pytest_sessionstart(session):
    """The checkout as the run found it (in the controller, not in each xdist worker)."""
    if not hasattr(session.config, "workerinput"):
        session.config.stash[CHECKOUT_BEFORE] = checkout_files()


def pytest_sessionfinish(session, exitstatus):
    """Fail the run when a test wrote into the checkout: a file that was not there (dist/,
    out/, a result), or a file of dist/ or out/ written again."""
    before = session.config.stash.get(CHECKOUT_BEFORE, None)
    if before is None:
        return
    after = checkout_files()
    written = sorted(str(p.relative_to(ROOT)) for p, mtime in after.items()
                     if p not in before or (before[p] != mtime and p.is_file() and
                                            p.relative_to(ROOT).parts[0] in ("dist", "out")))
    if written:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        reporter.write("\n")
        reporter.write_sep("=", "the tests wrote into the checkout", red=True)
        reporter.write_line(f"{ROOT}: " + ", ".join(written[:10])
                            + (" ..." if len(written) > 10 else ""), red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


# the test files that take longest, measured, in the order the two workers should start them
# (--dist loadfile --no-loadscope-reorder hands files out in collection order): the long ones
# first, so that the workers end together, and the bench first of all, whose standalone build
# the Python hosts' file then finds done.  Every other file follows in its own order.
LONGEST_FIRST = ["tests/benchmark/test_measure.py", "tests/mathematics/test_scenarios.py",
                 "tests/fmus/test_python_hosts.py", "tests/fmus/test_robot_fmus.py",
                 "tests/fmus/test_standalone_fmus.py", "tests/studies/test_reference_family.py",
                 "tests/fmus/test_unseen_plant_fmus.py", "tests/fmus/test_baseline_fmus.py",
                 "tests/test_commands.py", "tests/test_robot_cli.py"]


def pytest_collection_modifyitems(config, items):
    """The files of LONGEST_FIRST first, in its order; the rest after, as collected."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))


def session_folder(tmp_path_factory):
    """The temporary folder of this pytest session that every xdist worker shares: the parent
    of a worker's own base folder (pytest-N/popen-gwK), the base folder itself without
    workers (-p no:xdist, -n 0)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def shared_once(tmp_path_factory, name, make):
    """The folder `name` of the session's shared folder, filled by `make(folder)` once for
    the whole session: the first worker to get here makes it under a file lock while the
    others wait, and all of them reuse it.  A `make` that fails leaves no folder marked done,
    so each worker that needs it tries (and reports) again."""
    shared = session_folder(tmp_path_factory)
    folder, done = shared / name, shared / f"{name}.done"
    with FileLock(shared / f"{name}.lock"):
        if not done.exists():
            if folder.exists():                 # what a failed attempt left
                shutil.rmtree(folder)
            folder.mkdir()
            make(folder)
            done.touch()
    return folder


def build_fmus(*options, timeout):
    """A make for shared_once: `python build_fmu.py OPTIONS --out FOLDER`, as a user calls
    it, which must succeed; what it printed is kept beside the folder (build_log)."""
    def make(folder):
        r = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), *options,
                            "--out", str(folder)],
                           capture_output=True, text=True, timeout=timeout)
        assert r.returncode == 0, r.stdout + r.stderr
        build_log(folder).write_text(r.stdout)
    return make


def build_log(folder):
    """What build_fmu.py printed when it built the session's FMU folder `folder`."""
    return folder.with_name(f"{folder.name}.log")


@pytest.fixture(scope="session")
def dist(tmp_path_factory):
    """The FMUs, built once per session by the entry point a user calls."""
    return shared_once(tmp_path_factory, "dist", build_fmus(timeout=300))


@pytest.fixture(scope="session")
def standalone(tmp_path_factory, dist):
    """The standalone NWRPlant, T3Controller and MPCController (scipy and osqp inside), built
    once per session by the entry point a user calls, into standalone/ of `dist`, where
    `build_fmu.py --standalone` and the bench put them."""
    return shared_once(tmp_path_factory, f"{dist.name}/standalone", build_fmus(
        "--standalone", "--model", "NWRPlant", "--model", "T3Controller", "--model",
        "MPCController", timeout=600))


def slow_except(values, *quick):
    """The values of a parametrisation with all but those in `quick` marked slow: the quick
    tier (-m "not slow") runs these, the whole suite every one."""
    return [value if value in quick else pytest.param(value, marks=pytest.mark.slow)
            for value in values]


@pytest.fixture(scope="session")
def paper_cosim(tmp_path_factory, dist):
    """The paper's system through `cosim.py --master MASTER` (20 s at 1 ms, no plots), run
    once per session for every test worker that asks (shared_once): paper_cosim(master) is
    the folder of its results.csv and metrics.json.  The engines' tests compare theirs with
    these runs of our masters."""
    def run(master):
        def make(folder):
            r = cosim_in_process("--master", master, "--out", folder, "--no-plots",
                                 "--no-progress", fmus=dist)
            assert r.returncode == 0, r.stderr[-3000:]
        return shared_once(tmp_path_factory, f"paper-{master}", make)
    return run


def run_child(case, dist, *args, timeout=300, env=None):
    """Run tests/fmus/fmu_child.py CASE in a child process (env: variables to add to its
    environment); the host must exit cleanly."""
    r = subprocess.run([sys.executable, str(FMU_CHILD), case, str(dist), *map(str, args)],
                       capture_output=True, text=True, timeout=timeout,
                       env={**os.environ, **(env or {})})
    assert r.returncode == 0, f"child exited with {r.returncode}:\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.strip().splitlines()[-1])


def fake_fmu(path, variables, co_simulation=True):
    """An FMU file with a model description and nothing else: enough for what reads FMUs
    (config, SSP export and import, wiring, engines' column lists), never to instantiate.

    variables: [(name, causality, type, dependencies), ...]; dependencies (outputs only) is
    a list of input names the output depends on directly, or None (or left out) for "the
    FMU does not say".  Value references are 1, 2, ... in order.
    """
    index = {v[0]: i for i, v in enumerate(variables, start=1)}
    scalars, unknowns = [], []
    for i, (name, causality, kind, *deps) in enumerate(variables, start=1):
        start = ' start="0"' if causality in ("input", "parameter") else ""
        initial = ' initial="calculated"' if causality == "output" else ""
        variability = ("fixed" if causality == "parameter"
                       else "continuous" if kind == "Real" else "discrete")
        scalars.append(f'<ScalarVariable name="{name}" valueReference="{i}" '
                       f'causality="{causality}" variability="{variability}"{initial}>'
                       f'<{kind}{start}/></ScalarVariable>')
        if causality == "output":
            depends = deps[0] if deps else None
            listed = ("" if depends is None else
                      f' dependencies="{" ".join(str(index[n]) for n in depends)}"')
            unknowns.append(f'<Unknown index="{i}"{listed}/>')
    kind = "CoSimulation" if co_simulation else "ModelExchange"
    xml = ('<?xml version="1.0" encoding="UTF-8"?>\n'
           f'<fmiModelDescription fmiVersion="2.0" modelName="{Path(path).stem}" '
           'guid="{00000000-0000-0000-0000-000000000000}" variableNamingConvention="flat">'
           f'<{kind} modelIdentifier="{Path(path).stem}"/>'
           f'<ModelVariables>{"".join(scalars)}</ModelVariables>'
           f'<ModelStructure><Outputs>{"".join(unknowns)}</Outputs></ModelStructure>'
           '</fmiModelDescription>')
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as fmu:
        fmu.writestr("modelDescription.xml", xml)
    return Path(path)


def interrupt_through_fifo(command, out, min_bytes=50_000, min_rows=0, timeout=300):
    """Run `command` (a cosim.py run into the folder `out`) with out/results.csv made a FIFO
    first, and Ctrl-C it where the run cannot be past: the harness's writes block while the
    pipe (64 KiB) is full, so it waits for this reader.  Reads until more than `min_bytes`
    and at least `min_rows` whole rows have come, sends SIGINT, then reads to the end.

    Returns (exit code, the bytes read before the signal, all the bytes, stdout + stderr).
    """
    out.mkdir(parents=True, exist_ok=True)
    fifo = out / "results.csv"
    os.mkfifo(fifo)
    log_path = out.parent / f"{out.name}.log"
    with open(log_path, "w") as log:
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
    # a reader from the start: the harness's open for writing does not wait for one
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    data, before = bytearray(), None
    deadline = time.monotonic() + timeout
    try:
        while True:
            assert time.monotonic() < deadline, f"no end of the rows:\n{log_path.read_text()}"
            select.select([fd], [], [], 0.2)
            try:
                chunk = os.read(fd, 1 << 16)
            except BlockingIOError:         # a writer, nothing written yet
                continue
            if chunk:
                data += chunk
                if before is None and len(data) > min_bytes and \
                        data.count(b"\n") - 1 >= min_rows:
                    before = bytes(data)
                    process.send_signal(signal.SIGINT)
                continue
            if data:                        # no writer any more: the harness closed the file
                break
            assert process.poll() is None, \
                f"exited with {process.returncode} before a row:\n{log_path.read_text()}"
            time.sleep(0.05)                # the harness has not opened the file yet
        code = process.wait(timeout=120)
    finally:
        os.close(fd)
        if process.poll() is None:
            process.kill()
            process.wait()
    assert before is not None, f"the run ended before the signal:\n{log_path.read_text()}"
    return code, before, bytes(data), log_path.read_text()


def csv_rows(data):
    """The rows of results.csv bytes, header first."""
    return list(csv.reader(data.decode().splitlines()))


@pytest.fixture(scope="session", autouse=True)
def hypothesis_outside_the_checkout(tmp_path_factory):
    """hypothesis's caches (its storage directory, .hypothesis/ in the working folder by
    default) go to the session's temporary folder."""
    patch = pytest.MonkeyPatch()
    patch.setenv("HYPOTHESIS_STORAGE_DIRECTORY", str(tmp_path_factory.mktemp("hypothesis")))
    yield
    patch.undo()


@pytest.fixture(scope="session", autouse=True)
def fmus_outside_the_checkout(tmp_path_factory):
    """Every harness run of the session, in process or in a child process, takes the
    project's FMUs from, and builds them into, the folder T3NWR_FMU_FOLDER names, never the
    checkout's dist/.  A test that runs the project's FMUs asks for `dist`, and
    the_session_fmus points there; without it the folder is one that cannot be made (below a
    file), so such a test fails with a path that says what it lacks instead of building the
    FMUs again, or passing on those an earlier test left."""
    blocker = tmp_path_factory.getbasetemp() / "the test did not ask for the dist fixture"
    blocker.touch()
    patch = pytest.MonkeyPatch()
    patch.setenv(FMU_FOLDER_VARIABLE, str(blocker / "dist"))
    # the masters' loop in C is no FMU: every test may use it, built in the session's folder
    patch.setenv(NATIVE_FOLDER_VARIABLE, str(session_folder(tmp_path_factory) / "native"))
    yield
    patch.undo()


@pytest.fixture(autouse=True)
def the_session_fmus(request, monkeypatch):
    """A test that asks for `dist` runs the harness on those FMUs (T3NWR_FMU_FOLDER)."""
    if "dist" in request.fixturenames:
        monkeypatch.setenv(FMU_FOLDER_VARIABLE, str(request.getfixturevalue("dist")))


def run_cosim(*args, cwd=None, timeout=600):
    """`python harness/cosim.py ARGS` as a user types it, in a child process; the finished
    process.  For what only the child process shows: exit codes of the command as typed,
    signals, a process killed."""
    return subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def harness_command(*args):
    """The argv of `t3nwr ARGS` from this checkout, ``python -m harness ARGS``."""
    return [sys.executable, "-m", "harness", *map(str, args)]


def run_harness(*args, cwd=None, timeout=600):
    """`t3nwr ARGS` as a user types it (``python -m harness ARGS``), in a child process; the
    finished process."""
    return subprocess.run(harness_command(*args), capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


@dataclass
class Finished:
    """What a command run in process ended with, as subprocess.CompletedProcess has it."""
    returncode: int
    stdout: str
    stderr: str


def command_in_process(main, script, *args, cwd=None, fmus=None):
    """A command of the harness run in this process by its `main(argv)`, as `python SCRIPT
    ARGS` (or `t3nwr SUBCOMMAND ARGS`, SCRIPT "t3nwr SUBCOMMAND") would run it: sys.argv[0] is
    SCRIPT (argparse's prog), the exit code is the
    command's (harness.core.process.run_and_exit's: a message raised with SystemExit is
    printed, code 1), stdout and stderr are captured.  `fmus`: the folder of the project's
    FMUs (T3NWR_FMU_FOLDER) for this run, as a module or session fixture gives it.  The
    SIGINT handler, the working folder and the environment are put back after.  An exception
    the command does not turn into an exit code is raised here, with its traceback."""
    handler, argv, before = signal.getsignal(signal.SIGINT), sys.argv, os.getcwd()
    out, err = io.StringIO(), io.StringIO()
    patch = pytest.MonkeyPatch()
    try:
        sys.argv = [str(script), *map(str, args)]
        if fmus is not None:
            patch.setenv(FMU_FOLDER_VARIABLE, str(fmus))
        if cwd is not None:
            os.chdir(cwd)
        with redirect_stdout(out), redirect_stderr(err):
            try:
                code = main(sys.argv[1:])
            except SystemExit as exc:
                code = exc.code
            if isinstance(code, str):
                print(code, file=sys.stderr)
                code = 1
    finally:
        os.chdir(before)
        patch.undo()
        sys.argv = argv
        signal.signal(signal.SIGINT, handler)
    return Finished(code or 0, out.getvalue(), err.getvalue())


def cosim_in_process(*args, cwd=None, fmus=None):
    """`python harness/cosim.py ARGS` run in this process (command_in_process)."""
    return command_in_process(cosim.main, ROOT / "harness" / "cosim.py", *args, cwd=cwd,
                              fmus=fmus)


def read_results(out):
    """The columns of OUT/results.csv by name, as arrays."""
    import numpy as np

    with open(Path(out) / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    body = np.array(rows[1:], float)
    return {name: body[:, i] for i, name in enumerate(rows[0])}


# the settings of the exported package (`exported`), as --set options
SSP_SETTINGS = ("--set", "plant.x1_start=3", "--set", "controller.use_fuzzy=0",
                "--set", "controller.k=12")


@pytest.fixture(scope="module")
def exported(tmp_path_factory, dist):
    """The paper's system with SSP_SETTINGS, 1 s, as a package `cosim.py --export-ssp` wrote
    (and nothing run)."""
    folder = tmp_path_factory.mktemp("ssp")
    path = folder / "paper.ssp"
    r = cosim_in_process("--export-ssp", path, "--stop", "1", *SSP_SETTINGS, cwd=folder,
                         fmus=dist)
    assert r.returncode == 0, r.stderr
    assert f"wrote {path}" in r.stdout
    assert sorted(p.name for p in folder.iterdir()) == ["paper.ssp"]     # and ran nothing
    return path


def read_metrics(out):
    """OUT/metrics.json."""
    return json.loads((Path(out) / "metrics.json").read_text())


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, dist):
    """A client of a scheduler and two workers started here with the `dask scheduler` and
    `dask worker` commands (each worker under its nanny, which restarts it when it dies); the
    workers take the session's FMUs and import the modules of tests/studies."""
    folder = tmp_path_factory.mktemp("dask")
    assert DASK.exists(), f"{DASK} is missing: `pip install -e .` installs dask"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": str(ALLOWED_FAILURES),
           FMU_FOLDER_VARIABLE: str(dist),
           "PYTHONPATH": os.pathsep.join([str(ROOT / "tests" / "studies"), os.environ.get("PYTHONPATH", "")])}
    scheduler_file = folder / "scheduler.json"
    logs = [open(folder / f"{name}.log", "w") for name in ("scheduler", "worker1", "worker2")]
    processes = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                  stdout=logs[0], stderr=subprocess.STDOUT, env=env)]
    for log in logs[1:]:
        processes.append(subprocess.Popen(
            [str(DASK), "worker", "--scheduler-file", str(scheduler_file), "--nthreads", "1",
             "--host", "127.0.0.1", "--no-dashboard"],
            stdout=log, stderr=subprocess.STDOUT, env=env, cwd=folder))
    try:
        client = Client(scheduler_file=str(scheduler_file), timeout=120)
        client.wait_for_workers(2, timeout=120)
        yield client
        client.close()
    finally:
        for process in processes:
            process.send_signal(signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
        for log in logs:
            log.close()
