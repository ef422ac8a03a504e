"""Named cases of the reference simulation on the study's Dask cluster
(harness/studies/cluster.py), printed as one Markdown table and saved as JSON (the ablations
and the unseen plants)."""
import argparse
import functools
import json
from pathlib import Path

from harness.studies import cluster as dask_cluster
from harness.studies.cluster import Case, Cluster, outcome, run_study


def table_command(description, run_case, names, first_column, study, argv=None):
    """A study command of named cases (the ablations, the unseen plants): its options (--out
    and the cluster's), then run_table; returns the exit code."""
    log = f"{study}_cases"
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    dask_cluster.add_arguments(ap, log)
    args = ap.parse_args(argv)
    where = dask_cluster.cluster_of(ap, args, args.out, log)
    run_table(run_case, names, first_column, args.out, study, where)
    return 0


def run_named(run_case, params):
    """The summary of the case params["name"]: run_case(name) -> (name, summary)."""
    return run_case(params["name"])[1]


def run_table(run_case, names, first_column, out, study, cluster=Cluster()):
    """run_case(name) -> (name, metrics.result_summary(result)) for each name, on the
    cluster, each logged as it ends in out/<study>_cases.csv; prints a Markdown table and
    writes the rows as JSON to out/<study>.json."""
    cases = [Case(name, {"name": name}) for name in names]
    logged = run_study(functools.partial(run_named, run_case), cases, cluster, out,
                       f"{study}_cases")
    rows = {case.key: outcome(row) for case, row in zip(cases, logged)}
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
