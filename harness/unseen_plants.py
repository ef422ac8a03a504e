"""The proposed controller, default parameters, on plants it was not tuned for
(t3nwr.scenarios): RMSE and the largest |e_i| after 10 s, in the reference simulation.

    python harness/unseen_plants.py [--out DIR]      (writes DIR/unseen_plants.json)
"""
import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from t3nwr.controller import T3Controller  # noqa: E402
from t3nwr.scenarios import unseen_plants  # noqa: E402
from t3nwr.simulate import simulate  # noqa: E402


def run_case(name):
    plant, x0 = unseen_plants()[name]
    r = simulate(T3Controller(), plant, x0=x0, stop=20.0, step=1e-3)
    late = r.time >= 10.0
    late_max = max(float(np.max(np.abs(r.columns[f"e{i}"][late]))) for i in (1, 2, 3))
    return name, {"ok": r.ok, "rmse": r.rmse(), "late_max_abs_e": late_max}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    args = ap.parse_args(argv)
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = dict(pool.map(run_case, unseen_plants()))
    print("| plant | x1e | x2e | x3e | max abs e after 10 s |")
    print("| --- | --- | --- | --- | --- |")
    for name, row in rows.items():
        cells = " | ".join(f"{row['rmse'][k]:.4g}" for k in ("x1e", "x2e", "x3e"))
        print(f"| {name} | {cells} | {row['late_max_abs_e']:.3g} |")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "unseen_plants.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
