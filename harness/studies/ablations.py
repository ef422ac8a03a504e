"""Ablations of the proposed controller in the reference simulation (paper scenario, 20 s at
1 ms): the worth of each part as a measured number.

    t3nwr ablations [--out DIR] [--engine reference|master|libcosim|ecos]
                    [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/ablations.json, and each case as it ends, DIR/ablations_cases.csv
        (and .parquet)

The cases run on a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  --engine reference (the default) is the
reference simulation; on an FMU engine (``--engine master``, ...) the variants that are
parameters of T3Controller.fmu (FMU_SETTINGS) run as a co-simulation of the paper's loop
instead; the one that is not (the T3-FLS without the reference prior) is left out, and the
command says so before it starts.
"""
from t3nwr.control import ControllerParams
from t3nwr.controller import T3Law
from t3nwr.simulate import simulate

from harness.core.metrics import simulate_summary
from harness.core.process import run_and_exit
from harness.studies.report import table_command

VARIANTS = {
    "proposed (defaults)": ({}, "reference"),
    "without observer feed-forward": ({"feedforward_observer": False}, "reference"),
    "without T3-FLS": ({"use_fuzzy": False}, "reference"),
    "T3-FLS without reference prior (paper's f_hat)": ({}, "none"),
    "printed surface psi1 = x2e + x3e": ({"printed_surface": True}, "reference"),
    "paper's + s in psi3": ({"s_weight": 1.0}, "reference"),
}
# the variants as parameters of the controller FMU (T3Controller.fmu), for the FMU engines:
# its prior of f is the reference model's, so the variant without it is the reference's alone
FMU_SETTINGS = {name: {("controller", k): v for k, v in overrides.items()}
                for name, (overrides, prior) in VARIANTS.items() if prior == "reference"}


def run_case(name):
    """(name, summary) of one variant, in the reference simulation."""
    overrides, prior = VARIANTS[name]
    r = simulate(T3Law(ControllerParams(**overrides), f_prior=prior), stop=20.0, step=1e-3)
    return name, simulate_summary(r)


def main(argv=None):
    """The command line: run the ablations and print their table; returns the exit code."""
    return table_command(__doc__.splitlines()[0], run_case, VARIANTS, "variant", "ablations",
                         argv, FMU_SETTINGS)


if __name__ == "__main__":
    run_and_exit(main)
