"""The proposed controller, default parameters, on plants it was not tuned for, in the
reference simulation (harness/studies/unseen_plants.py).

    python harness/unseen_plants.py [--out DIR]      (writes DIR/unseen_plants.json)
"""
import argparse
from pathlib import Path

from harness.studies import unseen_plants
from harness.studies.report import run_table


def main(argv=None):
    """Run the unseen plants and print their table; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    args = ap.parse_args(argv)
    run_table(unseen_plants.run_case, unseen_plants.unseen_plants(), "plant",
              Path(args.out) / "unseen_plants.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
