"""Ablations of the proposed controller in the reference simulation (paper scenario, 20 s at
1 ms): the worth of each part as a measured number.

    python harness/ablations.py [--out DIR]      (writes DIR/ablations.json)
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.report import run_table, summarise  # noqa: E402
from t3nwr.control import ControllerParams  # noqa: E402
from t3nwr.controller import T3Controller  # noqa: E402
from t3nwr.simulate import simulate  # noqa: E402

VARIANTS = {
    "proposed (defaults)": ({}, "reference"),
    "without observer feed-forward": ({"feedforward_observer": False}, "reference"),
    "without T3-FLS": ({"use_fuzzy": False}, "reference"),
    "T3-FLS without reference prior (paper's f_hat)": ({}, "none"),
    "printed surface psi1 = x2e + x3e": ({"printed_surface": True}, "reference"),
    "paper's + s in psi3": ({"s_weight": 1.0}, "reference"),
}


def run_case(name):
    overrides, prior = VARIANTS[name]
    r = simulate(T3Controller(ControllerParams(**overrides), f_prior=prior), stop=20.0, step=1e-3)
    return name, summarise(r)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    args = ap.parse_args(argv)
    run_table(run_case, VARIANTS, "variant", Path(args.out) / "ablations.json")


if __name__ == "__main__":
    main()
