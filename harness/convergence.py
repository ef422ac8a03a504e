"""How the co-simulation converges to the in-process reference as the communication step
shrinks, for each master (harness/studies/convergence.py).

    python harness/convergence.py [--stop S] [--engine master|libcosim|ecos|reference]
        (default 3 s: the transient, where it matters)

--engine measures libcosim's, ecos's or the reference engine's runs instead of our two
masters'.
"""
import argparse

import numpy as np

from harness.core.process import run_and_exit
from harness.studies.catalog import ensure_built, prepared
from harness.studies.convergence import STEPS, couplings, measure, observed_order
from harness.studies.engine_choice import CHOICES, DEFAULT, chosen, refuse


def main(argv=None):
    """Measure the convergence and print its table and orders; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=3.0, help="stop time [s] (default 3)")
    ap.add_argument("--engine", choices=CHOICES, default=DEFAULT,
                    help="what runs the system (default master: both of its couplings)")
    args = ap.parse_args(argv)
    args.engine = chosen(args.engine)
    ensure_built()
    system = prepared()
    refuse(ap, args.engine, [system])
    out = measure(system, args.stop, engine=args.engine)
    print("| master | h [s] | RMS dev. x1, x2, x3 | abs. RMSE diff. x1e, x2e, x3e |")
    print("| --- | --- | --- | --- |")
    for (label, h), (dev, _, table) in out.items():
        print(f"| {label} | {h:g} | " + ", ".join(f"{v:.2e}" for v in dev) + " | "
              + ", ".join(f"{v:.2e}" for v in table) + " |")
    for label in couplings(args.engine):
        dev = np.array([out[(label, h)][0] for h in STEPS])
        table = np.array([out[(label, h)][2] for h in STEPS])
        print(f"{label}: observed order, states " + ", ".join(
            f"{observed_order(STEPS, dev[:, i]):.2f}" for i in range(3)) + "; RMSE table " +
            ", ".join(f"{observed_order(STEPS, table[:, i]):.2f}" for i in range(3)))
    return 0


if __name__ == "__main__":
    run_and_exit(main)
