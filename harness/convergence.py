"""How the co-simulation converges to the in-process reference as the communication step
shrinks, for each master (harness/studies/convergence.py).

    python harness/convergence.py [--stop S]      (default 3 s: the transient, where it matters)
"""
import argparse

import numpy as np

from harness.core.master import MASTERS
from harness.core.process import run_and_exit
from harness.studies.catalog import ensure_built, prepared
from harness.studies.convergence import STEPS, measure, observed_order


def main(argv=None):
    """Measure the convergence and print its table and orders; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=3.0, help="stop time [s] (default 3)")
    args = ap.parse_args(argv)
    ensure_built()
    out = measure(prepared(), args.stop)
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
    return 0


if __name__ == "__main__":
    run_and_exit(main)
