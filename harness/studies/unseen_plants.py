"""The proposed controller, default parameters, on plants it was not tuned for
(t3nwr.scenarios): RMSE and the largest |e_i| after 10 s, in the reference simulation.

    t3nwr unseen-plants [--out DIR] [--engine reference|master|libcosim|ecos]
                        [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/unseen_plants.json, and each case as it ends, DIR/unseen_plants_cases.csv
        (and .parquet)

The cases run on a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  --engine reference (the default) is the
reference simulation; on an FMU engine (``--engine master``, ...) the plants that are
parameters of NWRPlant.fmu (FMU_SETTINGS) run as a co-simulation of the paper's loop instead;
the one that is not (the sum of two sines: the FMU has one sine term) is left out, and the
command says so before it starts.
"""
from t3nwr.controller import T3Law
from t3nwr.scenarios import unseen_plants
from t3nwr.simulate import simulate

from harness.core.metrics import simulate_summary
from harness.core.process import run_and_exit
from harness.studies.report import table_command


# The same cases as parameters of the plant FMU (NWRPlant.fmu), for the FMU engines
FMU_SETTINGS = {
    "linear coefficient -1.3": {("plant", "f_linear"): -1.3},
    "linear coefficient -0.7": {("plant", "f_linear"): -0.7},
    "disturbance x2": {("plant", "disturbance_scale"): 2.0},
    "disturbance x-2": {("plant", "disturbance_scale"): -2.0},
    "6 sin(0.6 t)": {("plant", "disturbance_scale"): 0.0, ("plant", "sine_amplitude"): 6.0,
                     ("plant", "sine_frequency"): 0.6},
    "unmodelled 0.5 sin(x1+x2) tanh(x3/10)": {("plant", "unmodelled_amplitude"): 0.5},
    "x0 one above": {("plant", f"x{i}_start"): v for i, v in ((1, 3.5), (2, 1.5), (3, 1.5))},
    "x0 one below": {("plant", f"x{i}_start"): v for i, v in ((1, 1.5), (2, -0.5), (3, -0.5))},
}


def run_case(name):
    """(name, summary) of one unseen plant, in the reference simulation."""
    plant, x0 = unseen_plants()[name]
    return name, simulate_summary(simulate(T3Law(), plant, x0=x0, stop=20.0, step=1e-3))


def main(argv=None):
    """The command line: run the unseen plants and print their table; returns the exit
    code."""
    return table_command(__doc__.splitlines()[0], run_case, unseen_plants(), "plant",
                         "unseen_plants", argv, FMU_SETTINGS)


if __name__ == "__main__":
    run_and_exit(main)
