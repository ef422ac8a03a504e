"""Every controller FMU on a family of references it was not tuned for, where the x3
channel's gain passes zero (harness/studies/reference_family.py).

    python harness/reference_family.py [--out DIR] [--controller MODEL ...]
                                       [--part start|sine ...] [--start X ...] [--stop S]
                                       [--engine master|libcosim|ecos|reference]
                                       [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/reference_family.json, DIR/reference_family.png and the runs as they end,
        DIR/reference_family_cases.csv (and .parquet)

Each member runs 20 s at 1 ms under our master, on a Dask cluster (harness/studies/cluster.py):
the scheduler at ADDRESS, or a local one of N workers (default: one per core).  The exit code is 1
when the proposed controller misses a target on a member it ran (docs/results.md).  --engine
runs the members on libcosim, ecos or, for T3Controller alone (--controller T3Controller),
the reference engine.
"""
import argparse

from harness.core.config import PAPER_CONFIG
from harness.core.process import run_and_exit
from harness.studies import cluster, engine_choice, reference_family as family
from harness.studies.catalog import case_system, controllers, ensure_built

LOG = "reference_family_cases"


def main(argv=None):
    """Run the family, print its table, write its files; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--controller", action="append", choices=controllers(),
                    help="a controller to run (repeatable; default: all)")
    ap.add_argument("--part", action="append", choices=("start", "sine"),
                    help="a part of the family (repeatable; default: both)")
    ap.add_argument("--start", action="append", type=float,
                    help="only the start members with this x1d(0) (repeatable)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = cluster.cluster_of(ap, args, args.out, LOG)
    parts = set(args.part or ("start", "sine"))
    members = [m for m in family.members()
               if ("sine" if m.sine_amplitude else "start") in parts
               and (args.start is None or m.sine_amplitude or m.x1d_start in args.start)]
    names = list(dict.fromkeys(args.controller or controllers()))      # each once
    engine_choice.refuse(ap, args.engine, (case_system(PAPER_CONFIG, n) for n in names))
    ensure_built()
    rows = family.run(names, members, args.stop, cluster=where, folder=args.out,
                      engine=args.engine)
    print(family.table(rows))
    verdicts = family.verdicts(rows)
    missed = [name for name, v in verdicts.items() if not v["ok"]]
    print(f"{family.TARGET_CONTROLLER}: targets met on {len(verdicts) - len(missed)} of "
          f"{len(verdicts)} members" + (f"; missed on {', '.join(missed)}" if missed else ""))
    for path in family.write(rows, args.out):
        print(f"wrote {path}")
    return 1 if missed else 0


if __name__ == "__main__":
    run_and_exit(main)
