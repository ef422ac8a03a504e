"""Ablations of the proposed controller in the reference simulation (harness/studies/ablations.py):
the worth of each part as a measured number.

    python harness/ablations.py [--out DIR] [--engine reference|master|libcosim|ecos]
                                [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/ablations.json, and each case as it ends, DIR/ablations_cases.csv
        (and .parquet)

The cases run on a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  --engine reference (the default) is the
reference simulation; an FMU engine co-simulates the variants that are parameters of
T3Controller.fmu, all but the T3-FLS without the reference prior.
"""
from harness.studies import ablations
from harness.studies.report import table_command


def main(argv=None):
    """Run the ablations and print their table; returns the exit code."""
    return table_command(__doc__.splitlines()[0], ablations.run_case, ablations.VARIANTS,
                         "variant", "ablations", argv, ablations.FMU_SETTINGS)


if __name__ == "__main__":
    raise SystemExit(main())
