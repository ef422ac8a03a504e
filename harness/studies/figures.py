"""PNG plots in the layout of the paper's Figures 5-8, of a run (a Result) or of its
results.csv."""
import csv
from pathlib import Path

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 -- after the backend is chosen

# the units of the controller FMU's outputs (fmu_src/t3_controller_fmu.py)
SURFACE_UNITS = {"s": "-", "psi1": "-", "psi2": "1/s", "psi3": "1/s$^2$"}


def read_results(path):
    """The columns of a results.csv by name, as arrays."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    body = np.array(rows[1:], float) if len(rows) > 1 else np.empty((0, len(header)))
    return {name: body[:, i] for i, name in enumerate(header)}


def columns_of(run):
    """{name: array} with ``time`` of a run: a harness Result, or the path of a
    results.csv, read back."""
    if isinstance(run, (str, Path)):
        return read_results(run)
    return {"time": run.time, **run.columns}


def stacked_panels(t, panels, title, path):
    """Panels of lines against time, one above the other, saved to path.

    Each panel is (lines, ylabel, log, hlines): lines as (label, y, style), log whether its
    y axis is logarithmic, hlines the horizontal lines (such as limits) as (label or None,
    y, style).
    """
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (lines, ylabel, log, hlines) in zip(axes, panels, strict=True):
        for label, y, style in lines:
            ax.plot(t, y, style, label=label, linewidth=1.2)
        for label, y, style in hlines:
            ax.axhline(y, linestyle=style, color="0.4", linewidth=1.0, label=label)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_all(run, out_dir, tracking):
    """Write fig5_trajectories.png ... fig8_surfaces.png of a run; returns the paths.

    Parameters
    ----------
    run : harness.core.result.Result, or str or pathlib.Path
        The run, or its results.csv.
    out_dir : str or pathlib.Path
    tracking : sequence of harness.core.tracking.Tracked
        The system's tracked quantities: Fig. 5 shows each actual against its reference,
        Fig. 6 their true errors; Figs. 7 and 8 show the controls u1, u2 and the sliding
        surfaces of the FMU that outputs the references (the controller), where it has them.
    """
    d = columns_of(run)
    t = d["time"]
    out = Path(out_dir)
    written = []

    def save(name, series, ylabels, title):
        path = out / name
        stacked_panels(t, [(lines, ylabel, False, ()) for lines, ylabel in
                           zip(series, ylabels, strict=True)], title, path)
        written.append(path)

    if not tracking:
        return written
    save("fig5_trajectories.png",
         [[(x.actual, d[x.actual], "-"), (x.reference, d[x.reference], "--")] for x in tracking],
         [f"{x.actual} [-]" for x in tracking], "Trajectories and reference (cf. paper Fig. 5)")
    save("fig6_errors.png",
         [[(x.error, d[x.actual] - d[x.reference], "-")] for x in tracking],
         [f"{x.error} [-]" for x in tracking],
         "Tracking errors, actual minus reference (cf. paper Fig. 6)")
    c = tracking[0].reference.partition(".")[0] + "."
    controls = [n for n in ("u1", "u2") if f"{c}{n}" in d]
    if controls:
        save("fig7_controls.png", [[(n, d[f"{c}{n}"], "-")] for n in controls],
             [f"{n} [1/s]" for n in controls], "Control inputs (cf. paper Fig. 7)")
    surfaces = [n for n in ("s", "psi1", "psi2", "psi3") if f"{c}{n}" in d]
    if surfaces:
        save("fig8_surfaces.png", [[(n, d[f"{c}{n}"], "-")] for n in surfaces],
             [f"{n} [{SURFACE_UNITS[n]}]" for n in surfaces], "Sliding surfaces (cf. paper Fig. 8)")
    return written
