"""Every controller FMU of the project under noise, quantisation, delay, saturation, rate limit,
lag, stronger disturbances and perturbed plants, in one grid: 20 s at 1 ms, Gauss-Seidel
(harness/configs/sensor_actuator.toml).

    t3nwr robustness [--out DIR] [--stop S] [--engine master|libcosim|ecos]
                     [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/robustness.json, DIR/robustness.csv, DIR/robustness.png, and the runs as
        they end, DIR/robustness_cases.csv (and .parquet)

Errors are the true tracking errors of the system's tracked variables (plant state minus
reference; the controller's own e_i outputs see the noise).  A controller loses tracking where
the run fails or its largest |e| after 10 s (harness/core/metrics.py's late window) reaches
0.1.  The saturation rows clip at multiples of the largest |u| of the nominal run.

The runs go to a Dask cluster (harness/studies/cluster.py): the scheduler at ADDRESS, or a
local one of N workers (default: one per core).  Every case runs on the engine it is given
(harness/studies/engine_choice.py; default our master): --engine runs them on libcosim or
ecos instead (both pass a feed-through FMU's output, the sensor's and the actuator's, on one
step late: docs/engines.md); the reference engine runs no sensor or actuator.
"""
import argparse
import csv
import json
from pathlib import Path

import numpy as np

from harness.core.errors import CosimError
from harness.core.metrics import late_window, tracking_summary
from harness.core.process import run_and_exit
from harness.core.system import split_name
from harness.studies import cluster as dask_cluster, engine_choice
from harness.studies.catalog import (SENSOR_ACTUATOR_CONFIG as CONFIG, case_system,
                                     controllers, ensure_built)
from harness.studies.cluster import Case, Cluster, outcome, run_study

LOG = "robustness_cases"       # the runs' log: DIR/robustness_cases.csv

BOUND = 0.1


def both(name, value):
    """The same actuator setting on both channels."""
    return {("actuator", f"u1_{name}"): value, ("actuator", f"u2_{name}"): value}


# condition -> settings; "saturation xK" rows are filled in from the nominal run
CONDITIONS = {
    "nominal": {},
    "sensor noise 0.01": {("sensor", "noise_std"): 0.01},
    "noise 0.01 + saturation x2.5": {("sensor", "noise_std"): 0.01, "saturation": 2.5},
    "saturation x1.0": {"saturation": 1.0},
    "saturation x0.8": {"saturation": 0.8},
    "quantisation 0.001": {("sensor", "quantum"): 1e-3},
    "sensor delay 0.1 ms": {("sensor", "delay"): 1e-4},
    "sensor delay 1 ms": {("sensor", "delay"): 1e-3},
    "sensor delay 5 ms": {("sensor", "delay"): 5e-3},
    "actuator lag 5 ms": both("time_constant", 5e-3),
    "actuator lag 20 ms": both("time_constant", 2e-2),
    "rate limit 20 /s2": both("rate_limit", 20.0),
    "disturbance x2": {("plant", "disturbance_scale"): 2.0},
    "disturbance x4": {("plant", "disturbance_scale"): 4.0},
    "f linear coefficient -1.3": {("plant", "f_linear"): -1.3},
    "f linear coefficient -0.7": {("plant", "f_linear"): -0.7},
}


def case(controller, condition, settings, stop, engine=engine_choice.DEFAULT):
    """The Case of a controller under a condition ({(fmu, variable): value} settings), keyed
    'controller/condition' (with '@engine' off the master)."""
    return Case(engine_choice.keyed(f"{controller}/{condition}", engine),
                engine_choice.with_engine({
                    "controller": controller, "condition": condition, "stop": stop,
                    "settings": {f"{fmu}.{var}": value
                                 for (fmu, var), value in settings.items()}}, engine))


def run_case(params):
    """A case's summary dict (Case.params of :func:`case`); runs on a worker."""
    controller, condition, stop = params["controller"], params["condition"], params["stop"]
    settings = {split_name(k, "setting"): float(v) for k, v in params["settings"].items()}
    system = case_system(CONFIG, controller)
    row = {"controller": controller, "condition": condition, **engine_choice.named(params)}
    try:
        result = engine_choice.completed_run(system, params, stop, 1e-3, settings)
    except CosimError as exc:
        return {**row, "ended": f"error: {exc}", "tracks": False}
    t = result.time
    x3d_rate = np.abs(np.gradient(result["controller.x3d"], t))[late_window(t, stop)].max()
    return {**row, "ended": "completed", **tracking_summary(result, BOUND),
            "peak_u1": float(np.abs(result["actuator.u1"]).max()),
            "peak_u2": float(np.abs(result["actuator.u2"]).max()),
            "delay_times_x3d_rate": float(x3d_rate * settings.get(("sensor", "delay"), 0.0)),
            "wall_s": result.wall_s}


def resolve(settings, nominal):
    """Turn a 'saturation' multiple into the actuator limits of that multiple of the
    nominal run's peak |u|."""
    out = {k: v for k, v in settings.items() if k != "saturation"}
    if "saturation" in settings:
        out[("actuator", "u1_limit")] = settings["saturation"] * nominal["peak_u1"]
        out[("actuator", "u2_limit")] = settings["saturation"] * nominal["peak_u2"]
    return out


def systems():
    """The grid's systems: the sensor-actuator loop with each controller (nothing built)."""
    return (case_system(CONFIG, c) for c in controllers())


def run_grid(stop=20.0, cluster=Cluster(), folder=None, engine=engine_choice.DEFAULT):
    """Every controller's nominal run first (the saturation rows need its peaks), then all
    other runs, on the cluster on `engine` (logged in folder/robustness_cases.csv); rows in
    controller, condition order."""
    ensure_built()
    names = controllers()

    def run(cases):
        return [outcome(row) for row in run_study(run_case, cases, cluster, folder,
                                                  "robustness_cases")]

    nominal = dict(zip(names, run([case(c, "nominal", {}, stop, engine) for c in names])))
    rows, cases = {}, []
    for c in names:
        for name, settings in CONDITIONS.items():
            if name == "nominal":
                continue
            if "saturation" in settings and nominal[c]["ended"] != "completed":
                rows[(c, name)] = {"controller": c, "condition": name, "tracks": False,
                                   "ended": f"not run: its nominal run {nominal[c]['ended']}"}
            else:
                cases.append(case(c, name, resolve(settings, nominal[c]), stop, engine))
    rows.update({(r["controller"], r["condition"]): r for r in run(cases)})
    return [row for c in names for row in [nominal[c]] + [rows[(c, name)] for name in CONDITIONS
                                                           if name != "nominal"]]


def table(rows):
    """The grid's rows as a Markdown table."""
    lines = ["| controller | condition | x1e | x2e | x3e | max abs e after 10 s | x3d' x delay "
             "| peak u1 | peak u2 | tracks |", "|" + " --- |" * 10]
    for r in rows:
        if r["ended"] != "completed":
            lines.append(f"| {r['controller']} | {r['condition']} |" + " |" * 7
                         + f" no: {r['ended']} |")
            continue
        rm = r["rmse"]
        delay = f"{r['delay_times_x3d_rate']:.3g}" if r["delay_times_x3d_rate"] else ""
        lines.append(f"| {r['controller']} | {r['condition']} | {rm['x1e']:.4f} | {rm['x2e']:.4f}"
                     f" | {rm['x3e']:.4f} | {r['late_max_abs_e']:.3g} | {delay} | "
                     f"{r['peak_u1']:.2f} | {r['peak_u2']:.2f} | "
                     f"{'yes' if r['tracks'] else '**no**'} |")
    return "\n".join(lines)


def plot(rows, path):
    """The late error of every controller and condition as bars, as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["controller"] for r in rows))
    height = 0.8 / len(names)               # the bars of one condition share its row
    fig, ax = plt.subplots(figsize=(9, 2 + 0.45 * len(CONDITIONS)))
    for i, controller in enumerate(names):
        mine = [r for r in rows if r["controller"] == controller]
        values = [r.get("late_max_abs_e", np.nan) for r in mine]
        offset = (i - (len(names) - 1) / 2) * height
        ax.barh(np.arange(len(mine)) + offset, values, height=height, label=controller)
        ax.set_yticks(np.arange(len(mine)), [r["condition"] for r in mine], fontsize=8)
    ax.axvline(BOUND, color="k", linestyle="--", label=f"bound {BOUND}")
    ax.set_xscale("log")
    ax.set_xlabel("max |e_i| after 10 s [-]")
    ax.set_title("Robustness grid: tracking error by condition (20 s, 1 ms, Gauss-Seidel)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(rows, out):
    """DIR/robustness.json, .csv and .png of the grid's rows; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.json").write_text(json.dumps(rows, indent=2) + "\n")
    with open(out / "robustness.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", "condition", "x1e", "x2e", "x3e", "late_max_abs_e",
                    "delay_times_x3d_rate", "peak_u1", "peak_u2", "tracks", "ended"])
        for r in rows:
            rm = r.get("rmse", {})
            w.writerow([r["controller"], r["condition"], rm.get("x1e"), rm.get("x2e"),
                        rm.get("x3e"), r.get("late_max_abs_e"), r.get("delay_times_x3d_rate"),
                        r.get("peak_u1"), r.get("peak_u2"), r["tracks"], r["ended"]])
    plot(rows, out / "robustness.png")
    return [out / name for name in ("robustness.json", "robustness.csv", "robustness.png")]


def main(argv=None):
    """The command line: run the grid, print its table, write its files; returns the exit
    code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    dask_cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = dask_cluster.cluster_of(ap, args, args.out, LOG)
    engine_choice.refuse(ap, args.engine, systems())
    rows = run_grid(args.stop, where, args.out, args.engine)
    print(table(rows))
    paths = write(rows, args.out)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    run_and_exit(main)
