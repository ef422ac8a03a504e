"""The paper's Table 2 reproduced: every controller FMU of the project on the paper's
scenario, and the same table on harder cases (harness/studies/compare.py).

    python harness/compare.py [--out DIR] [--engine master|libcosim|ecos]
                              [--master gauss-seidel|jacobi] [--repeats R] [--stop S]
                              [--no-cases] [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/compare.json, DIR/compare.csv, DIR/compare_errors.png, and the harder
        cases as they end, DIR/compare_cases.csv (and .parquet)

Execution time is measured the same way for every controller: the paper case is run R times
(default 3), one run at a time, each in a fresh process; the table gives the median wall time
of the stepping loop and the median of the controller FMU's mean fmi2DoStep.  The harder cases
are not timed: they run on a Dask cluster (harness/studies/cluster.py), the scheduler at
ADDRESS or a local one of N workers (default: one per core).  --engine runs every case on
libcosim or ecos instead of our master (--master is our master's coupling; theirs is Jacobi);
the reference engine runs T3Controller's loop alone, not the comparison's.
"""
import argparse

from harness.core.config import PAPER_CONFIG
from harness.core.algorithm import MASTERS
from harness.core.process import run_and_exit
from harness.studies import cluster, compare, engine_choice
from harness.studies.catalog import case_system, controllers, ensure_built

LOG = "compare_cases"


def main(argv=None):
    """Run the comparison, print its tables, write its files; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--master", choices=MASTERS, default="gauss-seidel")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of the paper case")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    ap.add_argument("--no-cases", action="store_true", help="the paper case only")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    where = cluster.cluster_of(ap, args, args.out, LOG)
    names = controllers()
    engine_choice.refuse(ap, args.engine, (case_system(PAPER_CONFIG, n) for n in names))
    ensure_built()
    rows = compare.run_paper(names, args.stop, args.master, args.repeats, args.engine)
    how = args.master if args.engine == "master" else f"engine {args.engine}"
    print(f"Paper scenario, {args.stop:g} s at 1 ms, {how}; timings: median of "
          f"{args.repeats} runs, one at a time")
    print(compare.paper_table(rows))
    cases = [] if args.no_cases else compare.run_cases(names, args.stop, args.master,
                                                       where, args.out, args.engine)
    if cases:
        print("\nHarder cases (same controllers, same defaults)")
        print(compare.cases_table(cases))
    for path in compare.write(rows, cases, args.out, args.master, args.stop, args.repeats,
                              args.engine):
        print(f"wrote {path}")
    return 0 if all(r["ended"] == "completed" for r in rows + cases) else 1


if __name__ == "__main__":
    run_and_exit(main)
