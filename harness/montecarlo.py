"""Monte Carlo robustness of every controller FMU on random plants, on Dask
(harness/studies/montecarlo.py).

    python harness/montecarlo.py --samples N [--seed S] [--out DIR] [--controller MODEL ...]
                                 [--scheduler ADDRESS | --workers N] [--resume] [--stop S]
        writes DIR/cases.csv (each case as it finishes), DIR/cases.parquet,
        DIR/summary.json and DIR/montecarlo_ecdf.png

Without --scheduler the cases run on a local Dask cluster, one worker process per core (or
--workers N).  --resume keeps DIR/cases.csv and runs only the cases not in it (the same
--samples, --seed and --stop make the same cases).
"""
import argparse
import json
from pathlib import Path

from harness.core.process import run_and_exit
from harness.studies import montecarlo
from harness.studies.catalog import controllers, ensure_built
from harness.studies.cluster import CaseLog, open_client, run_cases


def main(argv=None):
    """Run the study, print its summary, write its files; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, required=True, help="random plants to draw")
    ap.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    ap.add_argument("--out", default="out/montecarlo", help="output folder")
    ap.add_argument("--controller", action="append", choices=controllers(),
                    help="a controller to run (repeatable; default: all)")
    ap.add_argument("--scheduler", help="address of a running dask scheduler")
    ap.add_argument("--workers", type=int, help="local workers (default: one per core)")
    ap.add_argument("--resume", action="store_true", help="run only the cases not yet in --out")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    if args.samples < 1:
        ap.error("--samples must be at least 1")
    out = Path(args.out)
    if (out / "cases.csv").exists() and not args.resume:
        ap.error(f"{out / 'cases.csv'} exists: pass --resume to go on with it, or another --out")
    names = args.controller or controllers()
    ensure_built()
    cases = montecarlo.cases(args.samples, args.seed, names, args.stop)
    log = CaseLog(out)
    try:
        with open_client(args.scheduler, args.workers) as client:
            rows = run_cases(client, montecarlo.run_draw, cases, log,
                             progress=not args.no_progress)
    finally:
        log.close()
    keys = {case.key for case in cases}
    rows = [r for r in rows if r["key"] in keys]
    summary = montecarlo.summarise(rows, names)
    settings = {"samples": args.samples, "seed": args.seed, "stop": args.stop}
    print(json.dumps(summary, indent=2))
    for path in (log.write_parquet(), montecarlo.write_summary(out, summary, settings),
                 montecarlo.plot_ecdf(rows, names, out / "montecarlo_ecdf.png")):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    run_and_exit(main)
