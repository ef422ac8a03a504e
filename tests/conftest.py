"""What the tests share: the repository root, the FMUs built once per session (`dist`), a
child process that drives FMUs through plain fmpy (`run_child`), FMU files that hold a model
description only (`fake_fmu`), for the tests of what reads one and runs none, a Ctrl-C of
a cosim.py run at a point it cannot have passed (`interrupt_through_fifo`), cosim.py runs and
their result files (`run_cosim`, `read_results`, `read_metrics`), and an exported SSP package
of the paper's system (`exported`), and a real Dask cluster on 127.0.0.1 (`cluster`).

The harness and build_fmu are installed (pip install -e .): nothing is put on sys.path here.
"""
import csv
import json
import os
import select
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from distributed import Client

from harness.studies.cluster import ALLOWED_FAILURES, FMU_FOLDER_VARIABLE

ROOT = Path(__file__).resolve().parents[1]
FMU_CHILD = ROOT / "tests" / "fmus" / "fmu_child.py"
DASK = Path(sys.executable).with_name("dask")


@pytest.fixture(scope="session")
def dist(tmp_path_factory):
    """The FMUs, built once per session by the entry point a user calls."""
    out = tmp_path_factory.mktemp("dist")
    r = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


@pytest.fixture(scope="session")
def standalone(tmp_path_factory):
    """The standalone NWRPlant, T3Controller and MPCController (scipy and osqp inside), built
    once per session by the entry point a user calls."""
    out = tmp_path_factory.mktemp("standalone")
    r = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--standalone", "--model",
                        "NWRPlant", "--model", "T3Controller", "--model", "MPCController",
                        "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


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


def run_cosim(*args, cwd=None, timeout=600):
    """`python harness/cosim.py ARGS` as a user types it; the finished process."""
    return subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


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
def exported(tmp_path_factory):
    """The paper's system with SSP_SETTINGS, 1 s, as a package `cosim.py --export-ssp` wrote
    (and nothing run)."""
    folder = tmp_path_factory.mktemp("ssp")
    path = folder / "paper.ssp"
    r = run_cosim("--export-ssp", path, "--stop", "1", *SSP_SETTINGS, cwd=folder)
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
