"""The paper's Table 2 reproduced: every controller FMU of the project on the paper's
scenario, same master and step, and the same table on harder cases.

    t3nwr compare [--out DIR] [--engine master|libcosim|ecos]
                  [--master gauss-seidel|jacobi] [--repeats R] [--stop S]
                  [--no-cases] [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/compare.json, DIR/compare.csv, DIR/compare_errors.png, and the harder
        cases as they end, DIR/compare_cases.csv (and .parquet)

RMSE is of the true tracking errors (plant state minus reference) over every communication
point (20 s at 1 ms).  Execution time is measured the same way for every controller: the
paper case is run R times (default 3), one run at a time, each in a fresh process of this
machine, and the table gives the median wall time of the stepping loop and the median over
runs of the controller FMU's mean fmi2DoStep time.  The harder cases are not timed: they run
on the study's Dask cluster (harness/studies/cluster.py), the scheduler at ADDRESS or a local
one of N workers (default: one per core).  --engine runs every case on libcosim or ecos
instead of our master (--master is our master's coupling; theirs is Jacobi); the reference
engine runs T3Controller's loop alone, not the comparison's.
"""
import argparse
import csv
import json
import multiprocessing
import platform
import statistics
from pathlib import Path

import numpy as np
from t3nwr.paper import TABLE2

from harness.core.algorithm import MASTERS
from harness.core.config import PAPER_CONFIG
from harness.core.process import run_and_exit
from harness.studies import cluster as dask_cluster, engine_choice
from harness.studies.catalog import case_system, controllers, ensure_built
from harness.studies.cluster import Cluster, outcome, run_study
from harness.studies.engine_choice import DEFAULT as DEFAULT_ENGINE
from harness.studies.runs import case, pool, run_case

LOG = "compare_cases"          # the harder cases' log: DIR/compare_cases.csv

PAPER_ROW = {"T3Controller": "proposed", "T3FLCController": "T3-FLC [40]",
             "SMCController": "SMC [7]", "MPCController": "predictive [39]"}
CASES = {
    "disturbance x2": {("plant", "disturbance_scale"): 2.0},
    "f linear coefficient -1.3 (+30 %)": {("plant", "f_linear"): -1.3},
    "f linear coefficient -0.7 (-30 %)": {("plant", "f_linear"): -0.7},
    "u1d + 0.5 sin t": {("controller", "u1d_sine_amplitude"): 0.5},
    # no controller can track this one: the reference, made with the nominal f, then needs
    # x2e ~ -0.3 x2d / 1.3 for x3 to follow (docs/baselines.md)
    "f coupling coefficient 3.9 (+30 %), reference infeasible": {("plant", "f_coupling"): 3.9},
}


def run_paper(names, stop, master, repeats, engine=DEFAULT_ENGINE):
    """The paper case, every controller `repeats` times, one run at a time; returns one row
    per controller with the first run's errors and the medians of the timings (the
    controller's step time None on an engine that does not time it)."""
    rows = []
    with pool(1) as one:
        for name in names:
            runs = [one.submit(run_case, case(name, "paper", {}, stop, master, i == 0,
                                              engine).params).result()
                    for i in range(repeats)]
            row = runs[0]
            if row["ended"] == "completed":
                done = [r for r in runs if r["ended"] == "completed"]
                row["wall_s_runs"] = [r["wall_s"] for r in done]
                row["wall_s"] = statistics.median(row["wall_s_runs"])
                steps = [r["controller_step_us"] for r in done]
                row["controller_step_us"] = (statistics.median(steps)
                                             if None not in steps else None)
            rows.append(row)
    return rows


def run_cases(names, stop, master, cluster=Cluster(), folder=None, engine=DEFAULT_ENGINE):
    """The harder cases of every controller, on the cluster, logged in
    folder/compare_cases.csv."""
    cases = [case(name, label, settings, stop, master, engine=engine)
             for label, settings in CASES.items() for name in names]
    return [outcome(row) for row in run_study(run_case, cases, cluster, folder,
                                              "compare_cases")]


def fmt(row, key):
    """An RMSE of a row as the tables print it."""
    return f"{row['rmse'][key]:.4f}" if row["ended"] == "completed" else "-"


def paper_table(rows):
    """The paper case's rows beside Table 2, as a Markdown table."""
    lines = ["| controller | x1e | x2e | x3e | wall s (median) | controller step us | "
             "max abs e after 10 s | paper: x1e | x2e | x3e | execution time s |",
             "|" + " --- |" * 11]
    for r in rows:
        p = TABLE2[PAPER_ROW[r["controller"]]] if r["controller"] in PAPER_ROW else [""] * 4
        if r["ended"] != "completed":
            lines.append(f"| {r['controller']} | {r['ended']} |" + " |" * 10)
            continue
        step_us = r["controller_step_us"]
        lines.append(f"| {r['controller']} | {fmt(r, 'x1e')} | {fmt(r, 'x2e')} | "
                     f"{fmt(r, 'x3e')} | {r['wall_s']:.2f} | "
                     f"{'-' if step_us is None else f'{step_us:.0f}'} | "
                     f"{r['late_max_abs_e']:.3g} | " + " | ".join(str(v) for v in p) + " |")
    return "\n".join(lines)


def cases_table(rows):
    """The harder cases' rows as a Markdown table."""
    lines = ["| case | controller | x1e | x2e | x3e | max abs e after 10 s | tracks (< 0.2) |",
             "|" + " --- |" * 7]
    for r in rows:
        if r["ended"] != "completed":
            lines.append(f"| {r['case']} | {r['controller']} | | | | | no: {r['ended']} |")
            continue
        lines.append(f"| {r['case']} | {r['controller']} | {fmt(r, 'x1e')} | {fmt(r, 'x2e')} "
                     f"| {fmt(r, 'x3e')} | {r['late_max_abs_e']:.3g} | "
                     f"{'yes' if r['tracks'] else '**no**'} |")
    return "\n".join(lines)


def plot(rows, path):
    """The error trajectories of every controller on shared axes, as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 8))
    for r in rows:
        if "trajectory" not in r:
            continue
        t = np.array(r["trajectory"]["time"])
        for i, ax in enumerate(axes):
            ax.plot(t, r["trajectory"]["e"][i], linewidth=0.9, label=r["controller"])
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"x{i + 1}e [-]")
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2)
    axes[0].set_title("Tracking errors x_i - x_id of every controller, paper scenario")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(rows, cases, out, master, stop, repeats, engine=DEFAULT_ENGINE):
    """DIR/compare.json, .csv and compare_errors.png; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {**({} if engine == DEFAULT_ENGINE else {"engine": engine}),
               "master": master, "step": 1e-3, "stop": stop, "repeats": repeats,
               "machine": {"processor": platform.processor() or platform.machine(),
                           "python": platform.python_version(),
                           "cpus": multiprocessing.cpu_count()},
               "paper": [{k: v for k, v in r.items() if k != "trajectory"} for r in rows],
               "cases": cases}
    (out / "compare.json").write_text(json.dumps(summary, indent=2) + "\n")
    with open(out / "compare.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "controller", "x1e", "x2e", "x3e", "late_max_abs_e", "tracks",
                    "wall_s", "controller_step_us", "ended"])
        for r in rows + cases:
            rm = r.get("rmse", {})
            w.writerow([r["case"], r["controller"], rm.get("x1e"), rm.get("x2e"), rm.get("x3e"),
                        r.get("late_max_abs_e"), r["tracks"],
                        r.get("wall_s") if r["case"] == "paper" else "",
                        r.get("controller_step_us") if r["case"] == "paper" else "", r["ended"]])
    plot(rows, out / "compare_errors.png")
    return [out / name for name in ("compare.json", "compare.csv", "compare_errors.png")]


def main(argv=None):
    """The command line: run the comparison, print its tables, write its files; returns the
    exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--master", choices=MASTERS, default="gauss-seidel")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of the paper case")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    ap.add_argument("--no-cases", action="store_true", help="the paper case only")
    dask_cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    where = dask_cluster.cluster_of(ap, args, args.out, LOG)
    names = controllers()
    engine_choice.refuse(ap, args.engine, (case_system(PAPER_CONFIG, n) for n in names))
    ensure_built()
    rows = run_paper(names, args.stop, args.master, args.repeats, args.engine)
    how = args.master if args.engine == "master" else f"engine {args.engine}"
    print(f"Paper scenario, {args.stop:g} s at 1 ms, {how}; timings: median of "
          f"{args.repeats} runs, one at a time")
    print(paper_table(rows))
    cases = [] if args.no_cases else run_cases(names, args.stop, args.master, where,
                                               args.out, args.engine)
    if cases:
        print("\nHarder cases (same controllers, same defaults)")
        print(cases_table(cases))
    for path in write(rows, cases, args.out, args.master, args.stop, args.repeats,
                      args.engine):
        print(f"wrote {path}")
    return 0 if all(r["ended"] == "completed" for r in rows + cases) else 1


if __name__ == "__main__":
    run_and_exit(main)
