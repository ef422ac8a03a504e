"""Monte Carlo robustness: every controller FMU on the same random plants, on Dask
(harness/studies/cluster.py).  Command: harness/montecarlo.py.

Each sample draws, from its own seed, a plant of the paper's loop with a sensor
(harness/configs/sensor_actuator.toml, the actuator passing its command through), from
these distributions (uniform unless said):

========================  ==========================================================
f's -1 coefficient        -1 x U(0.7, 1.3) (within +-30 %)
disturbance scale         U(0.5, 2.5)
an added sine             amplitude U(0, 3), frequency U(0.2, 1.2) rad/s, phase U(0, 2 pi)
the unmodelled term       amplitude U(0, 0.5)
initial state offsets     U(-1, 1) added to each of x1(0), x2(0), x3(0)
sensor noise              sd U(0, 0.01), the sensor's seed drawn too
========================  ==========================================================

Every controller runs every sample: 20 s at 1 ms, Gauss-Seidel, on our master or the engine
the cases are given (harness/studies/engine_choice.py).  A run succeeds when it completes and
its largest true |e| after 10 s (harness/core/metrics.py's late window) stays below 0.1.  The report gives per
controller the success rate with its 95 % Wilson interval, quantiles of the late error and of
the RMSE, and an ECDF plot of the late error.  The robot's study
(harness/studies/robot_montecarlo.py) reports with the same functions, by its own
:class:`Measure`.
"""
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from t3nwr.paper import PLANT_X0

from harness.core.errors import CosimError
from harness.core.metrics import tracking_summary
from harness.studies import engine_choice
from harness.studies.catalog import SENSOR_ACTUATOR_CONFIG, case_system
from harness.studies.cluster import Case

BOUND = 0.1                 # the late error a run that succeeds stays below
QUANTILES = (0.05, 0.5, 0.95)
Z95 = 1.959963984540054     # the standard normal's 97.5 % quantile
ECDF_CLIP = 10.0            # the ECDF's right edge: larger errors and failed runs are drawn there


@dataclass(frozen=True)
class Measure:
    """What a Monte Carlo study's report reads of its results.

    Parameters
    ----------
    late : str
        The result's key of the late error a run that succeeds keeps below `bound`; the
        ECDF is of it.
    bound : float
        The success bound of `late`, drawn on the ECDF.
    quantiles : dict
        {summary name: result key}: the summary gives ``<name>_quantiles`` of each key, over
        the completed runs.
    label : str
        The ECDF's x-axis label.
    title : str
        The ECDF's title.
    """

    late: str
    bound: float
    quantiles: dict = field(default_factory=dict)
    label: str = ""
    title: str = "Monte Carlo robustness"


# the chained-form study's report
CHAINED = Measure(late="late_max_abs_e", bound=BOUND,
                  quantiles={"late_max_abs_e": "late_max_abs_e", "rmse": "rmse_max"},
                  label="late max |e| (after 10 s)")


def draw(seed):
    """The plant and sensor settings of one sample, as [fmu, variable, value] lists."""
    rng = np.random.default_rng(seed)
    plant = {"f_linear": -1.0 * rng.uniform(0.7, 1.3),
             "disturbance_scale": rng.uniform(0.5, 2.5),
             "sine_amplitude": rng.uniform(0.0, 3.0),
             "sine_frequency": rng.uniform(0.2, 1.2),
             "sine_phase": rng.uniform(0.0, 2 * math.pi),
             "unmodelled_amplitude": rng.uniform(0.0, 0.5)}
    for i, x0 in enumerate(PLANT_X0, start=1):
        plant[f"x{i}_start"] = x0 + rng.uniform(-1.0, 1.0)
    sensor = {"noise_std": rng.uniform(0.0, 0.01), "seed": int(rng.integers(1, 2**31 - 1))}
    return ([["plant", k, float(v)] for k, v in plant.items()]
            + [["sensor", k, v] for k, v in sensor.items()])


def cases(samples, seed, names, stop=20.0, engine=engine_choice.DEFAULT):
    """The study's cases: every controller in `names` on every sample's draw (sample i is
    drawn from the seed sequence of `seed`, its i-th child), on `engine`."""
    seeds = np.random.SeedSequence(seed).spawn(samples)
    draws = [draw(s) for s in seeds]
    return [Case(engine_choice.keyed(f"{name}/{i}", engine), engine_choice.with_engine(
                {"controller": name, "sample": i, "settings": draws[i], "stop": stop}, engine))
            for i in range(samples) for name in names]


def systems(names):
    """The study's systems: the sensor loop with each controller of `names` (nothing
    built)."""
    return (case_system(SENSOR_ACTUATOR_CONFIG, name) for name in names)


def run_draw(params):
    """One case (Case.params) -> its figures; runs on a worker."""
    system = case_system(SENSOR_ACTUATOR_CONFIG, params["controller"])
    settings = {(fmu, name): value for fmu, name, value in params["settings"]}
    try:
        result = engine_choice.completed_run(system, params, params["stop"], 1e-3, settings)
    except CosimError as exc:       # the FMU's message, with its name and time
        return {"ended": f"error: {exc}", "success": False}
    summary = tracking_summary(result, BOUND)
    rmse = summary["rmse"]
    return {"ended": "completed", "success": bool(summary["tracks"]),
            "late_max_abs_e": summary["late_max_abs_e"],
            "rmse_max": float(max(rmse.values())), "rmse": rmse, "wall_s": result.wall_s}


def wilson(successes, n):
    """The 95 % Wilson score interval of a success rate: (low, high)."""
    if n == 0:
        return (0.0, 1.0)
    p, z2 = successes / n, Z95 ** 2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(rows, names, measure=CHAINED):
    """Per controller: cases, successes (the results' ``success``), the rate and its
    interval, the quantiles of `measure` (of the completed runs), crashed and failed cases
    and the runs that ended in an FMU's error."""
    out = {}
    for name in names:
        mine = [r for r in rows if r["params"]["controller"] == name]
        done = [r for r in mine if r["status"] == "ok"]
        wins = sum(bool(r["result"].get("success")) for r in done)
        completed = [r["result"] for r in done if r["result"].get("ended") == "completed"]
        out[name] = {
            "cases": len(mine), "successes": wins,
            "success_rate": wins / len(mine) if mine else float("nan"),
            "success_rate_95": list(wilson(wins, len(mine))),
            **{f"{label}_quantiles": _quantiles(np.array([r[key] for r in completed], float))
               for label, key in measure.quantiles.items()},
            "crashed": sum(r["status"] == "crashed" for r in mine),
            "failed": sum(r["status"] == "failed" for r in mine),
            "run_errors": sum(r["result"].get("ended", "").startswith("error")
                              for r in done)}
    return out


def _quantiles(values):
    if not len(values):
        return {}
    return {f"{q:g}": float(np.nanquantile(values, q)) for q in QUANTILES}


def plot_ecdf(rows, names, path, measure=CHAINED):
    """The ECDF of each controller's late error (`measure.late`; runs that failed or did not
    complete at the right edge, ECDF_CLIP)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name in names:
        values = np.sort([_late(r, measure.late) for r in rows
                          if r["params"]["controller"] == name])
        if len(values):
            ax.step(np.minimum(values, ECDF_CLIP),
                    np.arange(1, len(values) + 1) / len(values), where="post", label=name)
    ax.axvline(measure.bound, color="grey", linestyle=":",
               label=f"success bound {measure.bound:g}")
    ax.set(xscale="log", xlabel=measure.label, ylabel="fraction of samples",
           title=measure.title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _late(row, key):
    """A logged case's late error, infinite when it did not complete (or has none)."""
    value = row["result"].get(key) if row["result"].get("ended") == "completed" else None
    return np.inf if value is None else value


def write_summary(folder, summary, settings):
    """summary.json in folder."""
    path = Path(folder) / "summary.json"
    path.write_text(json.dumps({"settings": settings, "controllers": summary}, indent=2) + "\n")
    return path
