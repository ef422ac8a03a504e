"""Ablations of the proposed controller in the reference simulation (paper scenario, 20 s at
1 ms): the worth of each part as a measured number.

    python harness/ablations.py [--out DIR]      (writes DIR/ablations.json)
"""
import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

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


def run_variant(name):
    overrides, prior = VARIANTS[name]
    r = simulate(T3Controller(ControllerParams(**overrides), f_prior=prior), stop=20.0, step=1e-3)
    late = r.time >= 10.0
    with np.errstate(all="ignore"):
        rmse = r.rmse()
        late_max = max(float(np.max(np.abs(r.columns[f"e{i}"][late]))) for i in (1, 2, 3)) \
            if r.ok else float("nan")
    return name, {"ok": r.ok, "ended": r.message, "rmse": rmse, "late_max_abs_e": late_max}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    args = ap.parse_args(argv)
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = dict(pool.map(run_variant, VARIANTS))
    print("| variant | x1e | x2e | x3e | max abs e after 10 s | ended |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, row in rows.items():
        cells = " | ".join(f"{row['rmse'][k]:.4g}" for k in ("x1e", "x2e", "x3e"))
        print(f"| {name} | {cells} | {row['late_max_abs_e']:.3g} | {row['ended']} |")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "ablations.json").write_text(json.dumps(rows, indent=2, default=str))


if __name__ == "__main__":
    main()
