"""Monte Carlo robustness of every controller FMU on random plants, on Dask
(harness/studies/cluster.py; with --robot, of the robot's controllers on random robots,
harness/studies/robot_montecarlo.py).

    t3nwr montecarlo [--robot] --samples N [--seed S] [--out DIR]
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

Each sample draws, from its own seed, a plant of the paper's loop with a sensor
(harness/configs/sensor_actuator.toml, the actuator passing its command through), from
these distributions (uniform unless said):

========================  ==========================================================
f's -1 coefficient        -1 x U(0.7, 1.3) (within +-30 %)
disturbance scale         U(0.5, 2.5)
an added sine             amplitude U(0, 3), frequency U(0.2, 1.2) rad/s, phase U(0, 2 pi)
the unmodelled term       amplitude U(0, 0.5)
initial state offsets     U(-1, 1) added to each of x1(0), x2(0), x3(0)
sensor noise              sd U(0, 0.01), the sensor's seed drawn too
========================  ==========================================================

Every controller runs every sample: 20 s at 1 ms, Gauss-Seidel, on our master or the engine
the cases are given (harness/studies/engine_choice.py).  A run succeeds when it completes and
its largest true |e| after 10 s (harness/core/metrics.py's late window) stays below 0.1.  The
report (harness/studies/success_rates.py, by :data:`CHAINED`) gives per controller the
success rate with its 95 % Wilson interval, quantiles of the late error and of the RMSE, and
an ECDF plot of the late error.  The robot's study reports with the same functions, by its
own measure.
"""
import argparse
import json
import math
from pathlib import Path

import numpy as np
from t3nwr.paper import PLANT_X0

from harness.core.errors import CosimError
from harness.core.metrics import tracking_summary
from harness.core.process import run_and_exit
from harness.studies import cluster as dask_cluster, engine_choice, robot_montecarlo
from harness.studies.catalog import (SENSOR_ACTUATOR_CONFIG, case_system, controllers,
                                     ensure_built)
from harness.studies.cluster import Case
from harness.studies.success_rates import Measure, plot_ecdf, summarise

CHAINED_STOP = 20.0          # s: the chained-form study's stop time
CHAINED_OUT = "out/montecarlo"
ROBOT_OUT = "out/robot_montecarlo"

BOUND = 0.1                 # the late error a run that succeeds stays below


# the chained-form study's report
CHAINED = Measure(late="late_max_abs_e", bound=BOUND,
                  quantiles={"late_max_abs_e": "late_max_abs_e", "rmse": "rmse_max"},
                  label="late max |e| (after 10 s)")


def draw(seed):
    """The plant and sensor settings of one sample, as [fmu, variable, value] lists."""
    rng = np.random.default_rng(seed)
    plant = {"f_linear": -1.0 * rng.uniform(0.7, 1.3),
             "disturbance_scale": rng.uniform(0.5, 2.5),
             "sine_amplitude": rng.uniform(0.0, 3.0),
             "sine_frequency": rng.uniform(0.2, 1.2),
             "sine_phase": rng.uniform(0.0, 2 * math.pi),
             "unmodelled_amplitude": rng.uniform(0.0, 0.5)}
    for i, x0 in enumerate(PLANT_X0, start=1):
        plant[f"x{i}_start"] = x0 + rng.uniform(-1.0, 1.0)
    sensor = {"noise_std": rng.uniform(0.0, 0.01), "seed": int(rng.integers(1, 2**31 - 1))}
    return ([["plant", k, float(v)] for k, v in plant.items()]
            + [["sensor", k, v] for k, v in sensor.items()])


def cases(samples, seed, names, stop=20.0, engine=engine_choice.DEFAULT):
    """The study's cases: every controller in `names` on every sample's draw (sample i is
    drawn from the seed sequence of `seed`, its i-th child), on `engine`."""
    seeds = np.random.SeedSequence(seed).spawn(samples)
    draws = [draw(s) for s in seeds]
    return [Case(engine_choice.keyed(f"{name}/{i}", engine), engine_choice.with_engine(
                {"controller": name, "sample": i, "settings": draws[i], "stop": stop}, engine))
            for i in range(samples) for name in names]


def systems(names):
    """The study's systems: the sensor loop with each controller of `names` (nothing
    built)."""
    return (case_system(SENSOR_ACTUATOR_CONFIG, name) for name in names)


def run_draw(params):
    """One case (Case.params) -> its figures; runs on a worker."""
    system = case_system(SENSOR_ACTUATOR_CONFIG, params["controller"])
    settings = {(fmu, name): value for fmu, name, value in params["settings"]}
    try:
        result = engine_choice.completed_run(system, params, params["stop"], 1e-3, settings)
    except CosimError as exc:       # the FMU's message, with its name and time
        return {"ended": f"error: {exc}", "success": False}
    summary = tracking_summary(result, BOUND)
    rmse = summary["rmse"]
    return {"ended": "completed", "success": bool(summary["tracks"]),
            "late_max_abs_e": summary["late_max_abs_e"],
            "rmse_max": float(max(rmse.values())), "rmse": rmse, "wall_s": result.wall_s}


def write_summary(folder, summary, settings):
    """summary.json in folder."""
    path = Path(folder) / "summary.json"
    path.write_text(json.dumps({"settings": settings, "controllers": summary}, indent=2) + "\n")
    return path


def parse(argv=None):
    """The command's parsed options, with --stop, --out and --controller filled in for the
    study chosen; refuses (exit 2) a bad one."""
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
    dask_cluster.add_arguments(ap)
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
    """The command line: run the study, print its summary, write its files; returns the exit
    code."""
    ap, args = parse(argv)
    where = dask_cluster.cluster_of(ap, args, args.out)
    names = args.controller
    engine_choice.refuse(ap, args.engine, robot_montecarlo.systems(names) if args.robot
                         else systems(names))
    ensure_built()
    if args.robot:
        drawn = robot_montecarlo.cases(args.samples, args.seed, names, args.stop,
                                       engine=args.engine)
        rows = dask_cluster.run_study(robot_montecarlo.run_sample, drawn, where, args.out)
        summary = robot_montecarlo.summarise(rows, names)
        measure = robot_montecarlo.MEASURE
        settings = {"robot": True, "samples": args.samples, "seed": args.seed,
                    "stop": args.stop, "step": robot_montecarlo.STEP,
                    "bound": robot_montecarlo.BOUND,
                    **engine_choice.named({"engine": args.engine})}
    else:
        drawn = cases(args.samples, args.seed, names, args.stop, args.engine)
        rows = dask_cluster.run_study(run_draw, drawn, where, args.out)
        summary = summarise(rows, names, CHAINED)
        measure = CHAINED
        settings = {"samples": args.samples, "seed": args.seed, "stop": args.stop,
                    **engine_choice.named({"engine": args.engine})}
    print(json.dumps(summary, indent=2))
    if args.robot:
        print(robot_montecarlo.table(summary))
    out = args.out
    for path in (out / "cases.parquet", write_summary(out, summary, settings),
                 plot_ecdf(rows, names, out / "montecarlo_ecdf.png", measure)):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    run_and_exit(main)
