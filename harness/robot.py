"""The proposed controller against Kanayama's on a differential-drive robot: three
trajectories, four conditions, two communication steps (harness/studies/robot.py).

    python harness/robot.py [--out DIR] [--step H ...] [--tune] [--engine master|libcosim|ecos]
                            [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/robot.json, and the runs as they end, DIR/robot_cases.csv (and .parquet);
        prints the tables

The runs go to a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  --engine runs them on libcosim or ecos
instead of our master (their Jacobi coupling holds the plant one step behind the controller's
command: docs/engines.md); the reference engine runs no robot.

--tune runs the tuning procedure instead (nine candidates per controller on the three
trajectories under slip and skid) and exits 1 when a controller's defaults are not its
winner.  The comparison exits 1 when the proposed controller misses a target
(`missed_targets`; docs/robot.md).
"""
import argparse
from dataclasses import fields
import math

from t3nwr.kanayama import KanayamaParams
from t3nwr.unicycle import TwistLimits, robot_params

from harness.core.process import run_and_exit
from harness.studies import cluster, engine_choice, robot as study
from harness.studies.catalog import ensure_built

# the targets after 10 s: {shape: {condition: position [m]}}; heading on the circle
TARGETS = {"circle": {"nominal": 0.02, "slip and skid": 0.05},
           "figure8": {"nominal": 0.05, "slip and skid": 0.1},
           "lane": {"nominal": 0.05, "slip and skid": 0.1}}
HEADING_TARGET = ("circle", "nominal", 0.02)
LOG = "robot_cases"


def defaults():
    """The controllers' defaults of the tuned gains."""
    kanayama = {f.name: f.default for f in fields(KanayamaParams)}
    t3 = robot_params()
    return {"T3UnicycleController": {k: getattr(t3, k) for k in study.FIRST_CUT[
                "T3UnicycleController"]},
            "KanayamaController": {k: kanayama[k] for k in (*study.FIRST_CUT[
                "KanayamaController"], "theta_gain")}}


def missed_targets(rows):
    """The proposed controller's rows that miss a target, as text: a run that does not
    complete, a command beyond its limits, a position (or on the circle, nominal, heading)
    error above its target, a position error under slip and skid above Kanayama's."""
    missed = []
    kanayama = {(r["shape"], r["condition"], r["step"]): r for r in rows
                if r["controller"] == "KanayamaController" and r["ended"] == "completed"}
    for r in rows:
        if r["controller"] != "T3UnicycleController":
            continue
        target = TARGETS[r["shape"]].get(r["condition"])
        where = f"{r['shape']}, {r['condition']}, {r['step']} s"
        other = kanayama.get((r["shape"], r["condition"], r["step"]))
        if r["ended"] != "completed":
            missed.append(f"{where}: {r['ended']}")
        elif not commands_bounded(r):
            missed.append(f"{where}: a command beyond its limits")
        elif (r["condition"] == "slip and skid" and other is not None
              and r["late_max_position_error"] > other["late_max_position_error"]):
            missed.append(f"{where}: position {r['late_max_position_error']:.3g} > "
                          f"Kanayama's {other['late_max_position_error']:.3g}")
        elif target is not None and r["late_max_position_error"] > target:
            missed.append(f"{r['shape']}, {r['condition']}, {r['step']} s: position "
                          f"{r['late_max_position_error']:.3g} > {target}")
        elif (r["shape"], r["condition"]) == HEADING_TARGET[:2] and \
                r["late_max_heading_error"] > HEADING_TARGET[2]:
            missed.append(f"{r['shape']}, {r['condition']}, {r['step']} s: heading "
                          f"{r['late_max_heading_error']:.3g} > {HEADING_TARGET[2]}")
    return missed


def commands_bounded(row):
    """Whether a row's peak commands are finite and within the twist limits it ran with."""
    limits = TwistLimits(**{k.split(".", 1)[1]: v for k, v in row.get("settings", {}).items()
                            if k in ("controller.max_speed", "controller.max_turn_rate")})
    return (math.isfinite(row["peak_v"]) and math.isfinite(row["peak_omega"])
            and row["peak_v"] <= limits.max_speed * (1 + 1e-9)
            and row["peak_omega"] <= limits.max_turn_rate * (1 + 1e-9))


def main(argv=None):
    """Run the comparison (or the tuning), print, write; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--step", type=float, action="append",
                    help="a communication step [s] (repeatable; default 0.01 and 0.001)")
    ap.add_argument("--stop", type=float, default=study.STOP, help="stop time [s] (40)")
    ap.add_argument("--tune", action="store_true", help="run the tuning procedure instead")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = cluster.cluster_of(ap, args, args.out, study.TUNE_LOG if args.tune else LOG)
    engine_choice.refuse(ap, args.engine, study.systems())
    ensure_built()
    if args.tune:
        rows = study.tune(where, args.stop, args.out, args.engine)
        best = study.winners(rows)
        agree = study.defaults_are_winners(best, defaults())
        for controller, ok in agree.items():
            gains, score = best.get(controller, ({}, float("nan")))
            print(f"{controller}: winner {gains} (objective {score:.4g}); defaults "
                  f"{defaults()[controller]}: {'the winner' if ok else 'NOT the winner'}")
        print(f"wrote {study.write({'tuning': rows}, args.out)}")
        return 0 if all(agree.values()) else 1
    steps = tuple(dict.fromkeys(args.step or study.STEPS))             # each once
    rows = study.compare(steps, args.stop, where, args.out, args.engine)
    for step in steps:
        print(f"\ncommunication step {step} s: late (after 10 s) max position error [m], "
              "heading error [rad], peak |omega| [rad/s]\n" + study.table(rows, step))
    missed = missed_targets(rows)
    print("\nproposed controller: " + ("every target met" if not missed
                                       else "missed: " + "; ".join(missed)))
    print(f"wrote {study.write({'comparison': rows}, args.out)}")
    return 1 if missed else 0


if __name__ == "__main__":
    run_and_exit(main)
