"""The proposed controller, default parameters, on plants it was not tuned for, in the
reference simulation (harness/studies/unseen_plants.py).

    python harness/unseen_plants.py [--out DIR] [--engine reference|master|libcosim|ecos]
                                    [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/unseen_plants.json, and each case as it ends, DIR/unseen_plants_cases.csv
        (and .parquet)

The cases run on a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  --engine reference (the default) is the
reference simulation; an FMU engine co-simulates the plants that are parameters of
NWRPlant.fmu, all but the sum of two sines.
"""
from harness.studies import unseen_plants
from harness.studies.report import table_command


def main(argv=None):
    """Run the unseen plants and print their table; returns the exit code."""
    return table_command(__doc__.splitlines()[0], unseen_plants.run_case,
                         unseen_plants.unseen_plants(), "plant", "unseen_plants", argv,
                         unseen_plants.FMU_SETTINGS)


if __name__ == "__main__":
    raise SystemExit(main())
