"""Ablations of the proposed controller in the reference simulation (harness/studies/ablations.py):
the worth of each part as a measured number.

    python harness/ablations.py [--out DIR]      (writes DIR/ablations.json)
"""
import argparse
from pathlib import Path

from harness.studies import ablations
from harness.studies.report import run_table


def main(argv=None):
    """Run the ablations and print their table; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    args = ap.parse_args(argv)
    run_table(ablations.run_case, ablations.VARIANTS, "variant", Path(args.out) / "ablations.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
