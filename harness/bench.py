"""Speed of the controller FMU and of our co-simulation, measured side by side in one process
(harness/benchmark/measure.py; docs/performance.md).

    python harness/bench.py [--out DIR] [--repeats N] [--quick]

Prints a table and writes DIR/bench.json.  --quick: 2 s instead of 20 s, at most 1e4 steps
and 4 cases on Dask, not 8 (for the tests; its figures are not the benchmark's).
"""
import argparse
import json
from pathlib import Path

from harness.benchmark.measure import measure, table
from harness.core.process import run_and_exit


def main(argv=None):
    """Measure, print the table, write DIR/bench.json; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="output folder (default out/bench)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per figure (default 3)")
    ap.add_argument("--quick", action="store_true", help="short runs, for the tests")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    result = measure(args.repeats, args.quick)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    print(table(result))
    print(f"wrote {out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    run_and_exit(main)
