"""Named cases of the reference simulation on the study's Dask cluster
(harness/studies/cluster.py), printed as one Markdown table and saved as JSON (the ablations
and the unseen plants).

Their engine is the reference simulation of the mathematics (``--engine reference``, the
default): each case is the study's ``run_case(name)``.  On an FMU engine a case is the
paper's loop (T3Controller.fmu and NWRPlant.fmu) with the case's FMU settings, 20 s at 1 ms,
and a case that has none (not every variant of the mathematics is a parameter of the FMUs)
is not run: the command says which before it starts, and the table says it too.
"""
import argparse
import functools
import json
import sys
from pathlib import Path

from harness.core.config import PAPER_CONFIG
from harness.core.errors import CosimError
from harness.core.metrics import tracking_summary
from harness.studies import cluster as dask_cluster, engine_choice
from harness.studies.catalog import case_system, ensure_built
from harness.studies.cluster import Case, Cluster, outcome, run_study

REFERENCE = "reference"     # these studies' default engine: t3nwr's reference simulation
STOP, STEP = 20.0, 1e-3     # s: every case's run


def table_command(description, run_case, names, first_column, study, argv=None,
                  fmu_settings=None):
    """A study command of named cases (the ablations, the unseen plants): its options (--out,
    --engine and the cluster's), then run_table; returns the exit code.  `fmu_settings`:
    {name: {(fmu, variable): value}}, the cases an FMU engine runs."""
    log = f"{study}_cases"
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    dask_cluster.add_arguments(ap, log, engine=REFERENCE)
    args = ap.parse_args(argv)
    where = dask_cluster.cluster_of(ap, args, args.out, log)
    names = list(names)
    if args.engine != REFERENCE:
        fmu_settings = fmu_settings or {}
        runs = [name for name in names if name in fmu_settings]
        if not runs:
            ap.error(f"--engine {args.engine}: no case of this study is a parameter of the "
                     "FMUs; it runs on --engine reference only")
        left = [name for name in names if name not in fmu_settings]
        if left:
            print(f"note: --engine {args.engine} runs the cases that are parameters of the "
                  f"FMUs; not run: {'; '.join(left)}", file=sys.stderr)
        ensure_built()
    run_table(run_case, names, first_column, args.out, study, where, args.engine,
              fmu_settings)
    return 0


def run_named(run_case, params):
    """The summary of the case params["name"]: run_case(name) -> (name, summary)."""
    return run_case(params["name"])[1]


def run_on_fmus(params):
    """The summary of a case on an FMU engine (params: its name, ``engine`` and ``settings``
    as [fmu, variable, value] lists): {ok, ended, rmse, late_max_abs_e}, as the reference
    simulation's (harness.core.metrics.simulate_summary)."""
    system = case_system(PAPER_CONFIG, "T3Controller")
    settings = {(fmu, var): value for fmu, var, value in params["settings"]}
    try:
        result = engine_choice.completed_run(system, params, STOP, STEP, settings)
    except CosimError as exc:
        return {"ok": False, "ended": f"error: {exc}"}
    return {"ok": True, "ended": "completed", **tracking_summary(result)}


def fmu_case(name, engine, settings):
    """The Case of `name` on the FMU engine `engine`, keyed 'name@engine'."""
    return Case(f"{name}@{engine}", {
        "name": name, "engine": engine,
        "settings": [[fmu, var, value] for (fmu, var), value in settings.items()]})


def run_table(run_case, names, first_column, out, study, cluster=Cluster(), engine=REFERENCE,
              fmu_settings=None):
    """Each name's summary, on the cluster, each logged as it ends in
    out/<study>_cases.csv: run_case(name) -> (name, metrics.simulate_summary(result)) on the
    reference engine, else the paper's loop with fmu_settings[name] on `engine` (the names
    without settings not run); prints a Markdown table and writes the rows as JSON to
    out/<study>.json."""
    if engine == REFERENCE:
        cases = {name: Case(name, {"name": name}) for name in names}
        function = functools.partial(run_named, run_case)
    else:
        cases = {name: fmu_case(name, engine, fmu_settings[name]) for name in names
                 if name in (fmu_settings or {})}
        function = run_on_fmus
    logged = dict(zip(cases, run_study(function, list(cases.values()), cluster, out,
                                       f"{study}_cases")))
    rows = {name: outcome(logged[name]) if name in logged else
            {"ok": False, "ended": f"not run: not a parameter of the FMUs on --engine {engine}"}
            for name in names}
    print(f"| {first_column} | x1e | x2e | x3e | max abs e after 10 s | ended |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, row in rows.items():
        if "rmse" not in row:
            print(f"| {name} | | | | | {row['ended']} |")
            continue
        cells = " | ".join(f"{row['rmse'][k]:.4g}" for k in ("x1e", "x2e", "x3e"))
        print(f"| {name} | {cells} | {row['late_max_abs_e']:.3g} | {row['ended']} |")
    (Path(out) / f"{study}.json").write_text(json.dumps(rows, indent=2, default=str) + "\n")
    return rows
