"""How the co-simulation converges to the in-process reference as the communication step
shrinks, for each master: prints the deviations and the observed orders.

    python harness/convergence.py [--stop S]      (default 3 s: the transient, where it matters)
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.config import load_config  # noqa: E402
from harness.master import MASTERS, run_and_exit, simulate_system  # noqa: E402
from t3nwr.simulate import simulate  # noqa: E402

STEPS = (8e-3, 4e-3, 2e-3, 1e-3, 5e-4)
GRID = 8e-3           # common comparison grid [s]
FINE = 2.5e-4         # step of the reference simulation [s]


def measure(system, stop=3.0, steps=STEPS):
    """{(master, h): (RMS deviation of x1..x3 from the reference on the common grid,
    the states on that grid, |RMSE table - reference's RMSE table|)}."""
    ref = simulate(stop=stop, step=FINE)
    grid = np.arange(0, int(round(stop / GRID)) + 1)
    ref_x = np.stack([ref.columns[f"x{i}"] for i in (1, 2, 3)], axis=1)[grid * int(GRID / FINE)]
    ref_rmse = np.array([ref.rmse()[k] for k in ("x1e", "x2e", "x3e")])
    out = {}
    for master in MASTERS:
        for h in steps:
            _, cols, _ = simulate_system(system, master, stop, h)
            x = np.stack([cols[f"plant.x{i}"] for i in (1, 2, 3)], axis=1)
            x = x[grid * int(round(GRID / h))]
            e = np.stack([cols[f"controller.e{i}"] for i in (1, 2, 3)], axis=1)
            rmse = np.sqrt(np.mean(e ** 2, axis=0))
            out[(master, h)] = (np.sqrt(np.mean((x - ref_x) ** 2, axis=0)), x,
                                np.abs(rmse - ref_rmse))
    return out


def observed_order(steps, errs):
    """Least-squares slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(np.maximum(errs, 1e-300)), 1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=3.0)
    args = ap.parse_args(argv)
    out = measure(load_config(), args.stop)
    print("| master | h [s] | RMS dev. x1, x2, x3 | abs. RMSE diff. x1e, x2e, x3e |")
    print("| --- | --- | --- | --- |")
    for (master, h), (dev, _, table) in out.items():
        print(f"| {master} | {h:g} | " + ", ".join(f"{v:.2e}" for v in dev) + " | "
              + ", ".join(f"{v:.2e}" for v in table) + " |")
    for master in MASTERS:
        dev = np.array([out[(master, h)][0] for h in STEPS])
        table = np.array([out[(master, h)][2] for h in STEPS])
        print(f"{master}: observed order, states " + ", ".join(
            f"{observed_order(STEPS, dev[:, i]):.2f}" for i in range(3)) + "; RMSE table " +
            ", ".join(f"{observed_order(STEPS, table[:, i]):.2f}" for i in range(3)))


if __name__ == "__main__":
    run_and_exit(main)
