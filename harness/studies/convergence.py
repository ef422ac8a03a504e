"""How the co-simulation converges to the in-process reference as the communication step
shrinks, for each master: the deviations of the states and of the RMSE table, and their
observed orders (command: harness/convergence.py).
"""
import numpy as np
from t3nwr.simulate import simulate

from harness.core.master import MASTERS
from harness.core.tracking import rmse, true_errors
from harness.engines.master import simulate_system
from harness.studies.metrics import SIMULATE_TRACKING

STEPS = (8e-3, 4e-3, 2e-3, 1e-3, 5e-4)
GRID = 8e-3           # common comparison grid [s]
FINE = 2.5e-4         # step of the reference simulation [s]


def measure(system, stop=3.0, steps=STEPS):
    """{(master, h): (RMS deviation of x1..x3 from the reference on the common grid,
    the states on that grid, |RMSE table - reference's RMSE table|)}."""
    ref = simulate(stop=stop, step=FINE)
    grid = np.arange(0, int(round(stop / GRID)) + 1)
    ref_x = np.stack([ref.columns[t.actual] for t in SIMULATE_TRACKING], axis=1)
    ref_x = ref_x[grid * int(GRID / FINE)]
    ref_rmse = rmse(true_errors(ref.columns, SIMULATE_TRACKING))
    out = {}
    for master in MASTERS:
        for h in steps:
            _, cols, _ = simulate_system(system, master, stop, h)
            x = np.stack([cols[t.actual] for t in system.tracking], axis=1)
            x = x[grid * int(round(GRID / h))]
            table = rmse(true_errors(cols, system.tracking))
            out[(master, h)] = (np.sqrt(np.mean((x - ref_x) ** 2, axis=0)), x,
                                np.abs(table - ref_rmse))
    return out


def observed_order(steps, errs):
    """Least-squares slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(np.maximum(errs, 1e-300)), 1)[0])
