"""The proposed controller, default parameters, on plants it was not tuned for
(t3nwr.scenarios): RMSE and the largest |e_i| after 10 s, in the reference simulation.

    python harness/unseen_plants.py [--out DIR]      (writes DIR/unseen_plants.json)
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.report import run_table, summarise  # noqa: E402
from t3nwr.controller import T3Controller  # noqa: E402
from t3nwr.scenarios import unseen_plants  # noqa: E402
from t3nwr.simulate import simulate  # noqa: E402


def run_case(name):
    plant, x0 = unseen_plants()[name]
    return name, summarise(simulate(T3Controller(), plant, x0=x0, stop=20.0, step=1e-3))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    args = ap.parse_args(argv)
    run_table(run_case, unseen_plants(), "plant", Path(args.out) / "unseen_plants.json")


if __name__ == "__main__":
    main()
