"""Tune a controller's gains: the grid search behind every controller's defaults
(docs/baselines.md), or an optimiser over random plants (harness/studies/optimise.py).

    t3nwr tune [--out DIR] [--stop S] [--engine master|libcosim|ecos]
        the grid search on the paper's scenario, for every controller: DIR/tuning.json;
        exit 1 when a default is not the grid's best
    t3nwr tune --optimizer tpe|cmaes|de [--controller MODEL] [--trials N]
               [--batch B] [--train K] [--heldout K] [--seed S]
               [--span LOW HIGH] [--out DIR]
        the optimiser on K random plants, checked on K others, beside the grid search at the
        same number of simulations: DIR/tuning_<optimizer>.json, DIR/tuning_<optimizer>.png,
        and the parameter file DIR/tuned_<MODEL>.toml (python harness/cosim.py --controller
        MODEL --set-file DIR/tuned_<MODEL>.toml runs it)

The grid search is the same search, with the same budget, for each controller FMU, the
proposed one included.  For each controller, two main gains
(harness/studies/searched_gains.py), each at its first-cut value c times 0.4, 1 and 2.5: a
3 x 3 grid, nine co-simulations of the paper scenario (20 s at 1 ms, Gauss-Seidel, the plant
FMU), every other parameter at its default.  A candidate is admissible when its run completes
and max |e_i| after 10 s stays below 0.2; the admissible candidate with the smallest
RMSE(x1e) + RMSE(x2e) + RMSE(x3e) wins, and the winner is what the defaults must be (the
command says whether they are).  The proposed controller's Table 1 gains are the paper's and
are not searched: its two are the ones the paper leaves open (docs/paper-deviations.md).

Both run on a Dask cluster (harness/studies/cluster.py): the scheduler at --scheduler ADDRESS,
or a local one of --workers N (default: one per core).  Each simulation is written as it ends
(DIR/tune_cases.csv); --resume runs only those not there.  --engine runs the simulations on
libcosim or ecos instead of our master; the reference engine runs neither search's systems
(the grid's other controllers, the optimiser's sensor loop).
"""
import argparse
import json
from pathlib import Path

from harness.core.config import PAPER_CONFIG
from harness.core.process import run_and_exit
from harness.studies import cluster as dask_cluster, engine_choice, montecarlo, optimise
from harness.studies.catalog import case_system, controllers, ensure_built
from harness.studies.cluster import Cluster, outcome, run_study
from harness.studies.runs import BOUND, case, run_case
from harness.studies.searched_gains import FIRST_CUT, defaults, gains_key, grid

LOG = "tune_cases"             # the simulations' log: DIR/tune_cases.csv
# the options of --optimizer, and their defaults
OPTIMIZER_DEFAULTS = {"controller": "T3Controller", "trials": 16, "batch": 4, "train": 8,
                      "heldout": 8, "seed": 0, "span": optimise.SPAN}


def objective(row):
    """Sum of the RMSEs, or None when the candidate is not admissible."""
    if row["ended"] != "completed" or row["late_max_abs_e"] >= BOUND:
        return None
    return sum(row["rmse"].values())


def systems():
    """The systems the grid search runs: the paper's loop with each controller (nothing
    built)."""
    return (case_system(PAPER_CONFIG, controller) for controller in FIRST_CUT)


def tune(stop=20.0, cluster=Cluster(), folder=None, engine=engine_choice.DEFAULT):
    """Every controller's grid, on the cluster on `engine` (logged in folder/tune_cases.csv):
    its runs, its best, its defaults."""
    ensure_built()
    cases, candidates = [], []
    for controller in FIRST_CUT:
        for gains in grid(controller):
            settings = {("controller", k): v for k, v in gains.items()}
            cases.append(case(controller, f"paper/{gains_key(gains)}", settings, stop,
                              engine=engine))
            candidates.append((controller, gains))
    rows = [outcome(row) for row in run_study(run_case, cases, cluster, folder, "tune_cases")]
    results = {}
    for (controller, gains), row in zip(candidates, rows):
        results.setdefault(controller, []).append(
            {"gains": gains, "objective": objective(row), "ended": row["ended"],
             "rmse": row.get("rmse"), "late_max_abs_e": row.get("late_max_abs_e")})
    summary = {}
    for controller, runs in results.items():
        admissible = [r for r in runs if r["objective"] is not None]
        best = min(admissible, key=lambda r: r["objective"]) if admissible else None
        summary[controller] = {"runs": runs, "best": best, "defaults": defaults(controller),
                               "defaults_are_best": bool(best) and all(
                                   abs(best["gains"][k] - v) <= 1e-12 * abs(v)
                                   for k, v in defaults(controller).items())}
    return summary


def report(summary):
    """The search's runs and verdicts as text."""
    lines = ["| controller | gains | RMSE x1e, x2e, x3e | max abs e after 10 s | objective |",
             "|" + " --- |" * 5]
    for controller, s in summary.items():
        for r in s["runs"]:
            mark = " **best**" if r is s["best"] else ""
            gains = ", ".join(f"{k} = {v:g}" for k, v in r["gains"].items())
            rmse = ", ".join(f"{v:.4f}" for v in r["rmse"].values()) if r["rmse"] else r["ended"]
            late = f"{r['late_max_abs_e']:.3g}" if r["late_max_abs_e"] is not None else "-"
            obj = f"{r['objective']:.4f}" if r["objective"] is not None else "not admissible"
            lines.append(f"| {controller} | {gains} | {rmse} | {late} | {obj}{mark} |")
    for controller, s in summary.items():
        lines.append(f"\n{controller}: best {s['best']['gains'] if s['best'] else None}; "
                     f"defaults {s['defaults']}: "
                     f"{'the same' if s['defaults_are_best'] else 'DIFFERENT from the best'}")
    return "\n".join(lines)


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
    dask_cluster.add_arguments(ap, LOG)
    return ap


def main(argv=None):
    """The command line: run the search, print it, write its files; returns the exit code."""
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
    where = dask_cluster.cluster_of(ap, args, args.out, LOG)
    engine_choice.refuse(ap, args.engine, montecarlo.systems([args.controller])
                         if args.optimizer else systems())
    out = Path(args.out)
    if args.optimizer:
        return run_optimizer(args, where, out)
    summary = tune(args.stop, where, out, args.engine)
    print(report(summary))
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
    log = dask_cluster.CaseLog(out, LOG)
    try:
        with dask_cluster.open_client(where.scheduler, where.workers) as client:
            result = optimise.run_tuning(tuning, client, log, where.progress)
    finally:
        log.close()
    log.write_parquet()
    print(optimise.report_table(result))
    stem = f"tuning_{args.optimizer}"
    (out / f"{stem}.json").write_text(json.dumps(result, indent=2) + "\n")
    parameters = out / f"tuned_{args.controller}.toml"
    parameters.write_text(optimise.parameter_file(result))
    for path in (out / f"{stem}.json", optimise.plot_progress(result, out / f"{stem}.png"),
                 parameters):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    run_and_exit(main)
