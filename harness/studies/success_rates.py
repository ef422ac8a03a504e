"""What a Monte Carlo study reports of its runs: per controller the success rate with its 95 %
Wilson interval, quantiles of its errors, and an ECDF plot of its late error, each by the
study's :class:`Measure` of its results.

The chained-form study (harness/studies/montecarlo.py) and the robot's
(harness/studies/robot_montecarlo.py) report with these functions, each by its own measure.
"""
import math
from dataclasses import dataclass, field

import numpy as np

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


def wilson(successes, n):
    """The 95 % Wilson score interval of a success rate: (low, high)."""
    if n == 0:
        return (0.0, 1.0)
    p, z2 = successes / n, Z95 ** 2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(rows, names, measure):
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


def plot_ecdf(rows, names, path, measure):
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
