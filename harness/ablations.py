"""Ablations of the proposed controller in the reference simulation (harness/studies/ablations.py):
the worth of each part as a measured number.

    python harness/ablations.py [--out DIR] [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/ablations.json, and each case as it ends, DIR/ablations_cases.csv
        (and .parquet)

The cases run on a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).
"""
import argparse

from harness.studies import ablations, cluster
from harness.studies.report import run_table

STUDY = "ablations"
LOG = f"{STUDY}_cases"


def main(argv=None):
    """Run the ablations and print their table; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = cluster.cluster_of(ap, args, args.out, LOG)
    run_table(ablations.run_case, ablations.VARIANTS, "variant", args.out, STUDY, where)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
