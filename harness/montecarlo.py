"""Monte Carlo robustness of every controller FMU on random plants, on Dask
(harness/studies/montecarlo.py; with --robot, of the robot's controllers on random robots,
harness/studies/robot_montecarlo.py).

    python harness/montecarlo.py [--robot] --samples N [--seed S] [--out DIR]
                                 [--controller MODEL ...] [--engine master|libcosim|ecos]
                                 [--scheduler ADDRESS | --workers N] [--resume] [--stop S]
                                 [--no-progress]
        writes DIR/cases.csv (each case as it finishes), DIR/cases.parquet,
        DIR/summary.json and DIR/montecarlo_ecdf.png

Without --scheduler the cases run on a local Dask cluster, one worker process per core (or
--workers N).  --resume keeps DIR/cases.csv and runs only the cases not in it (the same
--samples, --seed and --stop make the same cases).  --robot runs the robot's controllers
(T3UnicycleController, KanayamaController) for 40 s at 0.01 s, into out/robot_montecarlo
unless --out says otherwise.  --engine runs the cases on libcosim or ecos instead of our
master; the reference engine runs neither study's systems (a sensor loop, a robot).
"""
import argparse
import json
from pathlib import Path

from harness.core.process import run_and_exit
from harness.studies import cluster, engine_choice, montecarlo, robot_montecarlo
from harness.studies.catalog import controllers, ensure_built

CHAINED_STOP = 20.0
CHAINED_OUT = "out/montecarlo"
ROBOT_OUT = "out/robot_montecarlo"


def parse(argv=None):
    """The parsed options, with --stop, --out and --controller filled in for the study
    chosen; refuses (exit 2) a bad one."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", action="store_true",
                    help="the robot's controllers on random robots and trajectories")
    ap.add_argument("--samples", type=int, required=True, help="random plants to draw")
    ap.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    ap.add_argument("--out", help=f"output folder (default {CHAINED_OUT}, "
                                  f"{ROBOT_OUT} with --robot)")
    ap.add_argument("--controller", action="append", metavar="MODEL",
                    choices=controllers() + controllers(robot=True),
                    help="a controller to run (repeatable; default: all of the study's): "
                         f"{', '.join(controllers())}; with --robot "
                         f"{', '.join(controllers(robot=True))}")
    ap.add_argument("--stop", type=float,
                    help=f"stop time [s] (default {CHAINED_STOP:g}, "
                         f"{robot_montecarlo.STOP:g} with --robot)")
    cluster.add_arguments(ap)
    args = ap.parse_args(argv)
    if args.samples < 1:
        ap.error("--samples must be at least 1")
    names = controllers(robot=args.robot)
    wrong = [name for name in args.controller or () if name not in names]
    if wrong:
        study = "with --robot" if args.robot else "without --robot"
        ap.error(f"argument --controller: {wrong[0]!r} is not a controller {study} "
                 f"(choose from {', '.join(names)})")
    args.controller = list(dict.fromkeys(args.controller or names))    # each once
    if args.stop is None:
        args.stop = robot_montecarlo.STOP if args.robot else CHAINED_STOP
    if args.stop <= 0:
        ap.error("--stop must be positive")
    args.out = Path(args.out or (ROBOT_OUT if args.robot else CHAINED_OUT))
    return ap, args


def main(argv=None):
    """Run the study, print its summary, write its files; returns the exit code."""
    ap, args = parse(argv)
    where = cluster.cluster_of(ap, args, args.out)
    names = args.controller
    ensure_built()
    engine_choice.refuse(ap, args.engine, robot_montecarlo.systems(names) if args.robot
                         else montecarlo.systems(names))
    if args.robot:
        cases = robot_montecarlo.cases(args.samples, args.seed, names, args.stop,
                                       engine=args.engine)
        rows = cluster.run_study(robot_montecarlo.run_sample, cases, where, args.out)
        summary = robot_montecarlo.summarise(rows, names)
        measure = robot_montecarlo.MEASURE
        settings = {"robot": True, "samples": args.samples, "seed": args.seed,
                    "stop": args.stop, "step": robot_montecarlo.STEP,
                    "bound": robot_montecarlo.BOUND,
                    **engine_choice.named({"engine": args.engine})}
    else:
        cases = montecarlo.cases(args.samples, args.seed, names, args.stop, args.engine)
        rows = cluster.run_study(montecarlo.run_draw, cases, where, args.out)
        summary = montecarlo.summarise(rows, names)
        measure = montecarlo.CHAINED
        settings = {"samples": args.samples, "seed": args.seed, "stop": args.stop,
                    **engine_choice.named({"engine": args.engine})}
    print(json.dumps(summary, indent=2))
    if args.robot:
        print(robot_montecarlo.table(summary))
    out = args.out
    for path in (out / "cases.parquet", montecarlo.write_summary(out, summary, settings),
                 montecarlo.plot_ecdf(rows, names, out / "montecarlo_ecdf.png", measure)):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    run_and_exit(main)
