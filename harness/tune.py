"""The tuning procedure behind every controller's defaults (harness/studies/tune.py): the same
search, with the same budget, for each controller FMU of the project.

    python harness/tune.py [--out DIR] [--stop S]        (writes DIR/tuning.json)
"""
import argparse
import json
from pathlib import Path

from harness.core.process import run_and_exit
from harness.studies import tune


def main(argv=None):
    """Run the grid search, print it, write DIR/tuning.json; 1 when a default is not the best."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    args = ap.parse_args(argv)
    summary = tune.tune(args.stop)
    print(tune.report(summary))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tuning.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out / 'tuning.json'}")
    return 0 if all(s["defaults_are_best"] for s in summary.values()) else 1


if __name__ == "__main__":
    run_and_exit(main)
