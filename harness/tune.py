"""Tune a controller's gains: the grid search behind every controller's defaults
(harness/studies/tune.py), or an optimiser over random plants (harness/studies/optimise.py).

    python harness/tune.py [--out DIR] [--stop S] [--engine master|libcosim|ecos]
        the grid search on the paper's scenario, for every controller: DIR/tuning.json;
        exit 1 when a default is not the grid's best
    python harness/tune.py --optimizer tpe|cmaes|de [--controller MODEL] [--trials N]
                           [--batch B] [--train K] [--heldout K] [--seed S]
                           [--span LOW HIGH] [--out DIR]
        the optimiser on K random plants, checked on K others, beside the grid search at the
        same number of simulations: DIR/tuning_<optimizer>.json, DIR/tuning_<optimizer>.png,
        and the parameter file DIR/tuned_<MODEL>.toml (python harness/cosim.py --controller
        MODEL --set-file DIR/tuned_<MODEL>.toml runs it)

Both run on a Dask cluster (harness/studies/cluster.py): the scheduler at --scheduler ADDRESS,
or a local one of --workers N (default: one per core).  Each simulation is written as it ends
(DIR/tune_cases.csv); --resume runs only those not there.  --engine runs the simulations on
libcosim or ecos instead of our master; the reference engine runs neither search's systems
(the grid's other controllers, the optimiser's sensor loop).
"""
import argparse
import json
from pathlib import Path

from harness.core.process import run_and_exit
from harness.studies import cluster, engine_choice, montecarlo, optimise, tune
from harness.studies.catalog import controllers, ensure_built

LOG = "tune_cases"
# the options of --optimizer, and their defaults
OPTIMIZER_DEFAULTS = {"controller": "T3Controller", "trials": 16, "batch": 4, "train": 8,
                      "heldout": 8, "seed": 0, "span": optimise.SPAN}


def parser():
    """The command's options."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    ap.add_argument("--optimizer", choices=optimise.OPTIMIZERS,
                    help="tune by this optimiser over random plants (default: the grid)")
    ap.add_argument("--controller", choices=controllers(),
                    help="with --optimizer: the controller to tune (default T3Controller)")
    ap.add_argument("--trials", type=int, help="with --optimizer: candidates to try (default "
                                               "16; a square, the grid's n x n)")
    ap.add_argument("--batch", type=int,
                    help="with --optimizer: candidates proposed and run together (default 4)")
    ap.add_argument("--train", type=int, help="with --optimizer: training plants (default 8)")
    ap.add_argument("--heldout", type=int, help="with --optimizer: held-out plants (default 8)")
    ap.add_argument("--seed", type=int, help="with --optimizer: seed of plants and optimiser "
                                             "(default 0)")
    ap.add_argument("--span", type=float, nargs=2, metavar=("LOW", "HIGH"),
                    help="with --optimizer: each gain from its first cut x LOW to x HIGH "
                         "(default 0.4 2.5, the grid search's)")
    cluster.add_arguments(ap, LOG)
    return ap


def main(argv=None):
    """Run the search, print it, write its files; returns the exit code."""
    ap = parser()
    args = ap.parse_args(argv)
    given = [name for name in OPTIMIZER_DEFAULTS if getattr(args, name) is not None]
    if given and not args.optimizer:
        ap.error(f"--{given[0]} is an option of --optimizer; the grid search takes --out, "
                 "--stop, --engine and the cluster's options")
    for name, default in OPTIMIZER_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    for name in ("trials", "batch", "train", "heldout"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be at least 1")
    low, high = args.span
    if not 0 < low < 1 < high:
        ap.error(f"--span {low:g} {high:g}: LOW below 1 and HIGH above 1 (factors of the "
                 "first cut)")
    refused = args.optimizer and optimise.trials_refused(args.optimizer, args.controller,
                                                         args.trials)
    if refused:
        ap.error(refused)
    where = cluster.cluster_of(ap, args, args.out, LOG)
    engine_choice.refuse(ap, args.engine, montecarlo.systems([args.controller])
                         if args.optimizer else tune.systems())
    out = Path(args.out)
    if args.optimizer:
        return run_optimizer(args, where, out)
    summary = tune.tune(args.stop, where, out, args.engine)
    print(tune.report(summary))
    out.mkdir(parents=True, exist_ok=True)
    (out / "tuning.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out / 'tuning.json'}")
    return 0 if all(s["defaults_are_best"] for s in summary.values()) else 1


def run_optimizer(args, where, out):
    """The optimiser's search and its report files."""
    ensure_built()
    tuning = optimise.Tuning(args.optimizer, args.controller, args.trials, args.batch,
                             args.train, args.heldout, args.seed, args.stop,
                             tuple(args.span), args.engine)
    log = cluster.CaseLog(out, LOG)
    try:
        with cluster.open_client(where.scheduler, where.workers) as client:
            report = optimise.run_tuning(tuning, client, log, where.progress)
    finally:
        log.close()
    log.write_parquet()
    print(optimise.report_table(report))
    stem = f"tuning_{args.optimizer}"
    (out / f"{stem}.json").write_text(json.dumps(report, indent=2) + "\n")
    parameters = out / f"tuned_{args.controller}.toml"
    parameters.write_text(optimise.parameter_file(report))
    for path in (out / f"{stem}.json", optimise.plot_progress(report, out / f"{stem}.png"),
                 parameters):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    run_and_exit(main)
