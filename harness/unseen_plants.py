"""The proposed controller, default parameters, on plants it was not tuned for, in the
reference simulation (harness/studies/unseen_plants.py).

    python harness/unseen_plants.py [--out DIR] [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/unseen_plants.json, and each case as it ends, DIR/unseen_plants_cases.csv
        (and .parquet)

The cases run on a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).
"""
import argparse

from harness.studies import cluster, unseen_plants
from harness.studies.report import run_table

STUDY = "unseen_plants"
LOG = f"{STUDY}_cases"


def main(argv=None):
    """Run the unseen plants and print their table; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = cluster.cluster_of(ap, args, args.out, LOG)
    run_table(unseen_plants.run_case, unseen_plants.unseen_plants(), "plant",
              args.out, STUDY, where)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
