"""PNG plots in the layout of the paper's Figures 5-8, from a results.csv."""
import csv
from pathlib import Path

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


# the units of the controller FMU's outputs (fmu_src/t3_controller_fmu.py)
SURFACE_UNITS = {"s": "-", "psi1": "-", "psi2": "1/s", "psi3": "1/s$^2$"}


def read_results(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], np.array(rows[1:], float) if len(rows) > 1 else np.empty((0, len(rows[0])))
    return {name: body[:, i] for i, name in enumerate(header)}


def _panels(t, series, ylabels, title, path):
    fig, axes = plt.subplots(len(series), 1, figsize=(8, 2.4 * len(series)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, lines, ylabel in zip(axes, series, ylabels):
        for label, y, style in lines:
            ax.plot(t, y, style, label=label, linewidth=1.2)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_all(results_csv, out_dir, controller="controller", plant="plant"):
    """Write fig5_trajectories.png ... fig8_surfaces.png; returns the paths written."""
    d = read_results(results_csv)
    t = d["time"]
    out = Path(out_dir)
    c, p = controller + ".", plant + "."
    written = []

    def save(name, series, ylabels, title):
        path = out / name
        _panels(t, series, ylabels, title, path)
        written.append(path)

    save("fig5_trajectories.png",
         [[(f"x{i}", d[f"{p}x{i}"], "-"), (f"x{i}d", d[f"{c}x{i}d"], "--")] for i in (1, 2, 3)],
         ["x1 [-]", "x2 [-]", "x3 [-]"], "Trajectories and reference (cf. paper Fig. 5)")
    # plant minus reference at one instant: the controller's e_i in our masters' rows, but
    # also right where an engine records e_i before its inputs move (libcosim) or a sensor
    # adds noise to them
    save("fig6_errors.png",
         [[(f"x{i}e", d[f"{p}x{i}"] - d[f"{c}x{i}d"], "-")] for i in (1, 2, 3)],
         ["x1e [-]", "x2e [-]", "x3e [-]"], "Tracking errors x_i - x_id (cf. paper Fig. 6)")
    save("fig7_controls.png", [[("u1", d[f"{c}u1"], "-")], [("u2", d[f"{c}u2"], "-")]],
         ["u1 [1/s]", "u2 [1/s]"], "Control inputs (cf. paper Fig. 7)")
    surfaces = [n for n in ("s", "psi1", "psi2", "psi3") if f"{c}{n}" in d]
    if surfaces:
        save("fig8_surfaces.png", [[(n, d[f"{c}{n}"], "-")] for n in surfaces],
             [f"{n} [{SURFACE_UNITS[n]}]" for n in surfaces], "Sliding surfaces (cf. paper Fig. 8)")
    return written
