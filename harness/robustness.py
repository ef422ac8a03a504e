"""Every controller FMU of the project under noise, quantisation, delay, saturation, rate limit,
lag, stronger disturbances and perturbed plants, in one grid (harness/studies/robustness.py).

    python harness/robustness.py [--out DIR] [--stop S] [--engine master|libcosim|ecos]
                                 [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/robustness.json, DIR/robustness.csv, DIR/robustness.png, and the runs as
        they end, DIR/robustness_cases.csv (and .parquet)

The runs go to a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  --engine runs them on libcosim or ecos
instead of our master (both pass a feed-through FMU's output, the sensor's and the actuator's,
on one step late: docs/engines.md); the reference engine runs no sensor or actuator.
"""
import argparse

from harness.core.process import run_and_exit
from harness.studies import cluster, engine_choice, robustness

LOG = "robustness_cases"


def main(argv=None):
    """Run the grid, print its table, write its files; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = cluster.cluster_of(ap, args, args.out, LOG)
    engine_choice.refuse(ap, args.engine, robustness.systems())
    rows = robustness.run_grid(args.stop, where, args.out, args.engine)
    print(robustness.table(rows))
    paths = robustness.write(rows, args.out)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    run_and_exit(main)
