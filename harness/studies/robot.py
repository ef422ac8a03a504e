"""The proposed controller against Kanayama's on a differential-drive robot: three
trajectories, four conditions, two communication steps, co-simulated (docs/results.md, "The
robot").

    t3nwr robot [--out DIR] [--step H ...] [--tune] [--engine master|libcosim|ecos]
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

Each case is one of the configs harness/configs/diffdrive_{circle,figure8,lane}.toml (the
robot 0.3 m ahead, 0.2 m to the left and 0.2 rad off the reference's start; 40 s) with a
controller and a condition of the plant, run by our master (controller-first Gauss-Seidel), or
the engine the cases are given (harness/studies/engine_choice.py), at a communication step of
0.01 s and of 0.001 s.  The figures are the robot's true errors after 10 s (the late window of
harness/core/metrics.py: from stop / 2 in runs shorter than 20 s), from the plant's pose and
the trajectory's outputs.

The conditions:
- nominal: the default robot (wheels up to 40 rad/s, no lag, no slip);
- slip and skid: 5 % longitudinal slip and a lateral skid of 0.02 m/s at 1 rad/s;
- wheel limit: the wheels saturate at 14 rad/s (0.7 m/s at the rim), which the paths need
  up to 12.8 rad/s (the lane) and the start's transient more: it binds.  The proposed
  controller runs twice: with its twist limits left at their defaults (those of a robot with
  40 rad/s wheels) and told the robot's (max_speed 0.7 m/s, max_turn_rate 4.67 rad/s);
  Kanayama's law has no limits to tell;
- motor lag: a first-order wheel lag of 50 ms.

Tuning (`tune`): the procedure of the chained-form baselines (docs/baselines.md) on the robot:
each controller's two main gains at their first cut times 0.4, 1 and 2.5 (Kanayama's K_theta
tied to K_y as in its default), nine candidates,
each run on the three trajectories under slip and skid at 0.01 s; a candidate is admissible
when every run completes with a late position error below 0.1 m, and the admissible one with
the smallest sum over the trajectories of RMSE(position) [m] + RMSE(heading) [rad] wins.
"""
import argparse
from dataclasses import asdict, dataclass, fields
import itertools
import json
import math
from pathlib import Path

import numpy as np
from t3nwr.diffdrive import DiffDriveParams
from t3nwr.kanayama import KanayamaParams
from t3nwr.unicycle import TwistLimits, robot_params

from harness.core.config import CONFIGS
from harness.core.errors import CosimError
from harness.core.metrics import robot_metrics
from harness.core.process import run_and_exit
from harness.core.system import split_name
from harness.studies import cluster, engine_choice
from harness.studies.catalog import case_system, controller_instance, ensure_built
from harness.studies.robot_figures import wheel_limit

SHAPES = ("circle", "figure8", "lane")
CONTROLLERS = ("T3UnicycleController", "KanayamaController")
WHEEL_LIMIT = 14.0                      # rad/s: 0.7 m/s at the rim of the default wheel
TOLD_LIMITS = dict(zip(("max_speed", "max_turn_rate"),
                       DiffDriveParams(max_wheel_speed=WHEEL_LIMIT).twist_limits()))
CONDITIONS = {
    "nominal": {},
    "slip and skid": {"plant.slip": 0.05, "plant.skid_amplitude": 0.02},
    "wheel limit": {"plant.max_wheel_speed": WHEEL_LIMIT},
    "wheel limit, told": {"plant.max_wheel_speed": WHEEL_LIMIT,
                          **{f"controller.{k}": v for k, v in TOLD_LIMITS.items()}},
    "motor lag": {"plant.motor_time_constant": 0.05},
}
STEPS = (0.01, 0.001)
STOP = 40.0
# controller -> {gain: first-cut value} for the tuning (the defaults are the winners)
FIRST_CUT = {"T3UnicycleController": {"learning_rate": 12.5, "phi_filter_time": 0.02},
             "KanayamaController": {"x_gain": 10.0, "y_gain": 64.0}}
SPREAD = (0.4, 1.0, 2.5)
ADMISSIBLE = 0.1        # m: the late position error of every tuning run stays below
TUNE_LOG = "robot_tune_cases"   # the tuning's log, beside the comparison's robot_cases
# the targets after 10 s: {shape: {condition: position [m]}}; heading on the circle
TARGETS = {"circle": {"nominal": 0.02, "slip and skid": 0.05},
           "figure8": {"nominal": 0.05, "slip and skid": 0.1},
           "lane": {"nominal": 0.05, "slip and skid": 0.1}}
HEADING_TARGET = ("circle", "nominal", 0.02)
LOG = "robot_cases"             # the comparison's log: DIR/robot_cases.csv


def cases(steps=STEPS, shapes=SHAPES, conditions=tuple(CONDITIONS)):
    """The comparison's cases: (controller, shape, condition, step); Kanayama's law has no
    'told' variant."""
    for shape, condition, step, controller in itertools.product(shapes, conditions, steps,
                                                                 CONTROLLERS):
        if controller == "KanayamaController" and condition.endswith("told"):
            continue
        yield controller, shape, condition, step


@dataclass(frozen=True)
class Case:
    """One co-simulation of the study.

    Parameters
    ----------
    controller : str
        The robot controller's model name.
    shape : str
        The trajectory: the config harness/configs/diffdrive_<shape>.toml.
    settings : dict
        {"fmu.variable": value} on top of the config's parameters.
    step, stop : float
        Communication step and stop time [s].
    engine : str
        What runs it (harness/studies/engine_choice.py).
    """
    controller: str
    shape: str
    settings: dict
    step: float
    stop: float = STOP
    engine: str = engine_choice.DEFAULT

    def key(self):
        """The case's name in a study's log (with '@engine' off the master)."""
        settings = ",".join(f"{k}={v!r}" for k, v in sorted(self.settings.items()))
        return engine_choice.keyed(
            f"{self.controller}/{self.shape}/{self.step!r}/{self.stop!r}/{settings}",
            self.engine)

    def params(self):
        """The case's fields as a study's log keeps them (the engine off the master only,
        so that logs written before there was a choice resume)."""
        row = asdict(self)
        return engine_choice.with_engine(row, row.pop("engine"))


def config_path(shape):
    """The robot study's config of a trajectory."""
    return CONFIGS / f"diffdrive_{shape}.toml"


def systems(controllers=CONTROLLERS, shapes=SHAPES):
    """The study's systems: each trajectory's config with each controller (nothing built)."""
    return (case_system(config_path(shape), controller)
            for shape in shapes for controller in controllers)


def run_case(case):
    """A Case's row of robot metrics (a Case, or its fields as a dict); runs on a worker."""
    if isinstance(case, dict):
        case = Case(**case)
    system = case_system(config_path(case.shape), case.controller)
    values = {split_name(k, "setting"): float(v) for k, v in case.settings.items()}
    row = {"controller": case.controller, "shape": case.shape, "settings": case.settings,
           "step": case.step, **engine_choice.named(case.params())}
    try:
        result = engine_choice.completed_run(system, case.params(), case.stop, case.step,
                                             values)
    except CosimError as exc:
        return {**row, "ended": f"error: {exc}"}
    wheels = np.abs(np.stack([result[n] for n in system.robot.wheel_speeds]))
    limit = wheel_limit(system, values)
    row.update(ended="completed", wall_s=result.wall_s,
               controller_step_us=result.step_us.get(controller_instance(system)),
               wheels_at_limit=float(np.mean(np.any(wheels >= limit * (1 - 1e-9), axis=0))),
               **robot_metrics(result))
    return row


def run(jobs, where=cluster.Cluster(), folder=None, name="robot_cases"):
    """The rows of the jobs (Cases), on the cluster `where`, logged in folder/<name>.csv."""
    cases = [cluster.Case(job.key(), job.params()) for job in jobs]
    rows = cluster.run_study(run_case, cases, where, folder, name)
    return [cluster.outcome(row) for row in rows]


def comparison_jobs(steps=STEPS, stop=STOP, engine=engine_choice.DEFAULT):
    """The comparison's jobs, each with its condition's name beside it."""
    return [(Case(controller, shape, CONDITIONS[condition], step, stop, engine), condition)
            for controller, shape, condition, step in cases(steps)]


def compare(steps=STEPS, stop=STOP, where=cluster.Cluster(), folder=None,
            engine=engine_choice.DEFAULT):
    """Every case of the comparison, on `engine`: its rows, each with its condition."""
    jobs = comparison_jobs(steps, stop, engine)
    rows = run([job for job, _ in jobs], where, folder)
    for row, (_, condition) in zip(rows, jobs, strict=True):
        row["condition"] = condition
    return rows


def grid(controller):
    """The nine candidate gains of a controller.  Kanayama's K_theta follows K_y as its
    default does, K_theta = 2 sqrt(K_y): critical damping of the linearised heading."""
    names, centres = zip(*FIRST_CUT[controller].items())
    for factors in itertools.product(SPREAD, repeat=len(names)):
        gains = {name: round(c * f, 12) for name, c, f in zip(names, centres, factors)}
        if controller == "KanayamaController":
            gains["theta_gain"] = round(2.0 * math.sqrt(gains["y_gain"]), 12)
        yield gains


def tune(where=cluster.Cluster(), stop=STOP, folder=None, engine=engine_choice.DEFAULT):
    """The tuning's rows: per controller and candidate, the three trajectories' runs, on
    `engine`."""
    jobs, keys = [], []
    slip = CONDITIONS["slip and skid"]
    for controller in CONTROLLERS:
        for gains in grid(controller):
            for shape in SHAPES:
                settings = {**slip, **{f"controller.{k}": v for k, v in gains.items()}}
                jobs.append(Case(controller, shape, settings, 0.01, stop, engine))
                keys.append((controller, gains))
    rows = run(jobs, where, folder, TUNE_LOG)
    for row, (controller, gains) in zip(rows, keys, strict=True):
        row["gains"] = gains
    return rows


def winners(rows):
    """{controller: (the winning gains, its objective)} of the tuning's rows (module
    docstring); a controller with no admissible candidate is missing."""
    scores = {}
    for row in rows:
        key = (row["controller"], tuple(sorted(row["gains"].items())))
        ok = row["ended"] == "completed" and row["late_max_position_error"] < ADMISSIBLE
        score = row["rmse_position"] + row["rmse_heading"] if ok else float("inf")
        scores[key] = scores.get(key, 0.0) + score
    best = {}
    for (controller, gains), score in scores.items():
        if score < float("inf") and (controller not in best or score < best[controller][1]):
            best[controller] = (dict(gains), score)
    return best


def defaults_are_winners(best, defaults):
    """{controller: whether its defaults (defaults[controller]: {gain: value}) are the
    winner's gains}."""
    return {c: c in best and all(np.isclose(best[c][0][k], v) for k, v in defaults[c].items())
            for c in defaults}


def table(rows, step):
    """The comparison at one step as a markdown table: late position [m] / heading [rad]
    errors after 10 s, and the peak turn rate [rad/s], per trajectory and condition."""
    head = ("| trajectory | condition | T3 position | T3 heading | T3 peak omega | "
            "Kanayama position | Kanayama heading | Kanayama peak omega |")
    lines = [head, "| " + " | ".join("---" for _ in range(8)) + " |"]
    by = {(r["controller"], r["shape"], r["condition"]): r for r in rows if r["step"] == step}
    for shape, condition in itertools.product(SHAPES, CONDITIONS):
        cells = [shape, condition]
        for controller in CONTROLLERS:
            r = by.get((controller, shape, condition))
            if r is None:
                cells += ["-", "-", "-"]
            elif r["ended"] != "completed":
                cells += ["failed", "", ""]
            else:
                cells += [f"{r['late_max_position_error']:.2g}",
                          f"{r['late_max_heading_error']:.2g}", f"{r['peak_omega']:.3g}"]
        if any(c != "-" for c in cells[2:]):
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write(result, out_dir):
    """DIR/robot.json; returns its path."""
    path = Path(out_dir) / "robot.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1) + "\n")
    return path


def defaults():
    """The controllers' defaults of the tuned gains."""
    kanayama = {f.name: f.default for f in fields(KanayamaParams)}
    t3 = robot_params()
    return {"T3UnicycleController": {k: getattr(t3, k) for k in FIRST_CUT[
                "T3UnicycleController"]},
            "KanayamaController": {k: kanayama[k] for k in (*FIRST_CUT[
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
    """The command line: run the comparison (or the tuning), print, write; returns the exit
    code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--step", type=float, action="append",
                    help="a communication step [s] (repeatable; default 0.01 and 0.001)")
    ap.add_argument("--stop", type=float, default=STOP, help="stop time [s] (40)")
    ap.add_argument("--tune", action="store_true", help="run the tuning procedure instead")
    cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = cluster.cluster_of(ap, args, args.out, TUNE_LOG if args.tune else LOG)
    engine_choice.refuse(ap, args.engine, systems())
    ensure_built()
    if args.tune:
        rows = tune(where, args.stop, args.out, args.engine)
        best = winners(rows)
        agree = defaults_are_winners(best, defaults())
        for controller, ok in agree.items():
            gains, score = best.get(controller, ({}, float("nan")))
            print(f"{controller}: winner {gains} (objective {score:.4g}); defaults "
                  f"{defaults()[controller]}: {'the winner' if ok else 'NOT the winner'}")
        print(f"wrote {write({'tuning': rows}, args.out)}")
        return 0 if all(agree.values()) else 1
    steps = tuple(dict.fromkeys(args.step or STEPS))             # each once
    rows = compare(steps, args.stop, where, args.out, args.engine)
    for step in steps:
        print(f"\ncommunication step {step} s: late (after 10 s) max position error [m], "
              "heading error [rad], peak |omega| [rad/s]\n" + table(rows, step))
    missed = missed_targets(rows)
    print("\nproposed controller: " + ("every target met" if not missed
                                       else "missed: " + "; ".join(missed)))
    print(f"wrote {write({'comparison': rows}, args.out)}")
    return 1 if missed else 0


if __name__ == "__main__":
    run_and_exit(main)
