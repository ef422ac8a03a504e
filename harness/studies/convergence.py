"""How the co-simulation converges to the in-process reference as the communication step
shrinks, for each master (or the engine it is given, harness/studies/engine_choice.py): the
deviations of the states and of the RMSE table, and their observed orders.

    t3nwr convergence [--stop S] [--engine master|libcosim|ecos|reference]
        (default 3 s: the transient, where it matters)

--engine measures libcosim's, ecos's or the reference engine's runs instead of our two
masters'.
"""
import argparse

import numpy as np
from t3nwr.simulate import simulate

from harness.core.algorithm import MASTERS
from harness.core.metrics import SIMULATE_TRACKING, rmse, tracking_errors
from harness.core.process import run_and_exit
from harness.engines.execution import run
from harness.studies import engine_choice
from harness.studies.catalog import ensure_built, prepared
from harness.studies.engine_choice import DEFAULT as DEFAULT_ENGINE

STEPS = (8e-3, 4e-3, 2e-3, 1e-3, 5e-4)
GRID = 8e-3           # common comparison grid [s]
FINE = 2.5e-4         # step of the reference simulation [s]


def couplings(engine=DEFAULT_ENGINE):
    """{label: (engine, master)} of the runs measured: each of our masters on the master
    engine, else the engine's own coupling, labelled by the engine's name."""
    if engine == DEFAULT_ENGINE:
        return {master: (engine, master) for master in MASTERS}
    return {engine: (engine, MASTERS[0])}


def measure(system, stop=3.0, steps=STEPS, engine=DEFAULT_ENGINE):
    """{(label, h): (RMS deviation of x1..x3 from the reference on the common grid,
    the states on that grid, |RMSE table - reference's RMSE table|)}, a label per coupling
    (:func:`couplings`)."""
    ref = simulate(stop=stop, step=FINE)
    grid = np.arange(0, int(round(stop / GRID)) + 1)
    ref_x = np.stack([ref.columns[t.actual] for t in SIMULATE_TRACKING], axis=1)
    ref_x = ref_x[grid * int(GRID / FINE)]
    ref_rmse = rmse(tracking_errors(ref, SIMULATE_TRACKING))
    out = {}
    for label, (name, master) in couplings(engine).items():
        for h in steps:
            result = run(system, name, stop, h, master=master, echo=None).check()
            x = np.stack([result[t.actual] for t in system.tracking], axis=1)
            x = x[grid * int(round(GRID / h))]
            table = rmse(tracking_errors(result))
            out[(label, h)] = (rmse(x - ref_x), x, np.abs(table - ref_rmse))
    return out


def observed_order(steps, errs):
    """Least-squares slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(np.maximum(errs, 1e-300)), 1)[0])


def main(argv=None):
    """The command line: measure the convergence and print its table and orders; returns the
    exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=3.0, help="stop time [s] (default 3)")
    ap.add_argument("--engine", choices=engine_choice.CHOICES, default=DEFAULT_ENGINE,
                    help="what runs the system (default master: both of its couplings)")
    args = ap.parse_args(argv)
    args.engine = engine_choice.chosen(args.engine)
    ensure_built()
    system = prepared()
    engine_choice.refuse(ap, args.engine, [system])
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
