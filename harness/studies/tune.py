"""The tuning procedure behind every controller's defaults (docs/baselines.md): the same
search, with the same budget, for each controller FMU, the proposed one included.

Command: harness/tune.py (writes DIR/tuning.json).

For each controller, two main gains, each at its first-cut value c times 0.4, 1 and 2.5: a
3 x 3 grid, nine co-simulations of the paper scenario (20 s at 1 ms, Gauss-Seidel, the plant
FMU), every other parameter at its default.  A candidate is admissible when its run completes
and max |e_i| after 10 s stays below 0.2; the admissible candidate with the smallest
RMSE(x1e) + RMSE(x2e) + RMSE(x3e) wins, and the winner is what the defaults must be (the
script says whether they are).  The proposed controller's Table 1 gains are the paper's and
are not searched: its two are the ones the paper leaves open (docs/paper-deviations.md).
"""
import itertools
from dataclasses import fields

from t3nwr.baselines import SMCParams, T3FLCParams
from t3nwr.control import ControllerParams
from t3nwr.mpc import MPCParams

from harness.core.config import PAPER_CONFIG
from harness.studies import engine_choice
from harness.studies.catalog import case_system, ensure_built
from harness.studies.cluster import Cluster, outcome, run_study
from harness.studies.runs import BOUND, case, run_case

SPREAD = (0.4, 1.0, 2.5)
# controller -> (its parameter dataclass, {gain: first-cut value})
FIRST_CUT = {
    "T3Controller": (ControllerParams, {"learning_rate": 5.0, "phi_filter_time": 0.05}),
    "SMCController": (SMCParams, {"surface_gain": 10.0, "reaching_gain": 10.0}),
    "MPCController": (MPCParams, {"weight_x3e": 100.0, "weight_integral": 100.0}),
    "T3FLCController": (T3FLCParams, {"learning_rate": 50.0, "reaching_gain": 10.0}),
}


def grid(controller):
    """The 3 x 3 candidate gains of a controller."""
    names, centres = zip(*FIRST_CUT[controller][1].items())
    for factors in itertools.product(SPREAD, repeat=len(names)):
        yield {name: round(c * f, 12) for name, c, f in zip(names, centres, factors)}


def gains_key(gains):
    """A candidate's name in a study's log: 'name=value,...'."""
    return ",".join(f"{name}={value!r}" for name, value in gains.items())


def objective(row):
    """Sum of the RMSEs, or None when the candidate is not admissible."""
    if row["ended"] != "completed" or row["late_max_abs_e"] >= BOUND:
        return None
    return sum(row["rmse"].values())


def defaults(controller):
    """The controller's default values of its two searched gains."""
    params = {f.name: f.default for f in fields(FIRST_CUT[controller][0])}
    return {name: params[name] for name in FIRST_CUT[controller][1]}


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
