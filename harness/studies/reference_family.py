"""Every controller FMU on a family of references it was not tuned for, where the x3
channel's gain passes zero.

    t3nwr reference-family [--out DIR] [--controller MODEL ...]
                           [--part start|sine ...] [--start X ...] [--stop S]
                           [--engine master|libcosim|ecos|reference]
                           [--scheduler ADDRESS | --workers N] [--resume]
        writes DIR/reference_family.json, DIR/reference_family.png and the runs as they end,
        DIR/reference_family_cases.csv (and .parquet)

The family moves the reference where the x3 channel's gain g_d = u1d + df/dx2(xd) passes
zero (docs/paper-deviations.md, "The channel gain passes zero"):

* start: the reference model started at x1d(0) from -3 to 3 in steps of 0.1 (x2d(0) =
  x3d(0) = 0), the plant at x(0) = xd(0) + (0.5, 0.5, 0.5), the paper's offset, and at
  x(0) = xd(0), none;
* sine: the paper's start and offset, u1d = 1 - exp(-2 t) + A sin(w t) with A from 0.5 to 2
  and w from 0.3 to 2 rad/s.

Each member runs 20 s at 1 ms under our master with default parameters, on a Dask cluster
(harness/studies/cluster.py): the scheduler at ADDRESS, or a local one of N workers (default:
one per core).  A run's figures are those of `harness.studies.runs.run_case`: the RMSE of
the true errors, the largest |e| after 10 s and the largest |u1|, |u2| over every step.
TARGETS are what the proposed controller has to meet on every member; the exit code is 1
when it misses a target on a member it ran (docs/results.md).  --engine runs the members on
libcosim, ecos or, for T3Controller alone (--controller T3Controller), the reference engine
(harness/studies/engine_choice.py).
"""
import argparse
from dataclasses import dataclass
import json
from pathlib import Path

from t3nwr.paper import PLANT_X0, REFERENCE_X0

from harness.core.config import PAPER_CONFIG
from harness.core.process import run_and_exit
from harness.studies import cluster as dask_cluster, engine_choice
from harness.studies.catalog import case_system, controllers, ensure_built
from harness.studies.cluster import Cluster, outcome, run_study
from harness.studies.engine_choice import DEFAULT as DEFAULT_ENGINE
from harness.studies.runs import case, run_case

LOG = "reference_family_cases"     # the runs' log: DIR/reference_family_cases.csv

OFFSET = tuple(x - xd for x, xd in zip(PLANT_X0, REFERENCE_X0))      # (0.5, 0.5, 0.5)
STARTS = tuple(round(-3.0 + 0.1 * i, 1) for i in range(61))
SINE_AMPLITUDES = (0.5, 1.0, 1.5, 2.0)
SINE_FREQUENCIES = (0.3, 0.6, 1.0, 1.5, 2.0)
# on every member: |u1|, |u2| at most U_BOUND at every step, the late max |e| below
# LATE_BOUND, the x3e RMSE at most RMSE_FACTOR times the MPC's
U_BOUND, LATE_BOUND, RMSE_FACTOR = 50.0, 0.05, 2.0
TARGET_CONTROLLER, YARDSTICK = "T3Controller", "MPCController"


@dataclass(frozen=True)
class Member:
    """One reference of the family.

    Parameters
    ----------
    x1d_start : float
        x1d(0) (x2d(0) = x3d(0) = 0).
    offset : bool
        The plant starts at xd(0) + (0.5, 0.5, 0.5) (True) or at xd(0).
    sine_amplitude, sine_frequency : float
        A [1/s] and w [rad/s] of the sine added to u1d (A = 0: none).
    """
    x1d_start: float
    offset: bool = True
    sine_amplitude: float = 0.0
    sine_frequency: float = 1.0

    @property
    def name(self):
        """A label such as ``x1d(0)=0.8 offset`` or ``sine A=2 w=0.3``."""
        if self.sine_amplitude:
            return f"sine A={self.sine_amplitude:g} w={self.sine_frequency:g}"
        return f"x1d(0)={self.x1d_start:g} {'offset' if self.offset else 'no offset'}"

    def settings(self):
        """The member as parameters of the controller and plant FMUs."""
        xd0 = (self.x1d_start, 0.0, 0.0)
        plant = {("plant", f"x{i + 1}_start"): xd0[i] + (OFFSET[i] if self.offset else 0.0)
                 for i in range(3)}
        return {("controller", "x1d_start"): self.x1d_start,
                ("controller", "x2d_start"): 0.0, ("controller", "x3d_start"): 0.0,
                ("controller", "u1d_sine_amplitude"): self.sine_amplitude,
                ("controller", "u1d_sine_frequency"): self.sine_frequency, **plant}


def members():
    """The family: the starts with and without the offset, then the sines."""
    starts = [Member(x, offset) for offset in (True, False) for x in STARTS]
    sines = [Member(REFERENCE_X0[0], True, a, w)
             for a in SINE_AMPLITUDES for w in SINE_FREQUENCIES]
    return starts + sines


def run(names, family, stop=20.0, master="gauss-seidel", cluster=Cluster(), folder=None,
        engine=DEFAULT_ENGINE):
    """Every controller on every member, on the cluster on `engine` (logged in
    folder/reference_family_cases.csv); one row per run (with the member's fields beside
    run_case's)."""
    cases = [case(name, m.name, m.settings(), stop, master, engine=engine)
             for m in family for name in names]
    rows = [outcome(row) for row in run_study(run_case, cases, cluster, folder,
                                              "reference_family_cases")]
    by_name = {m.name: m for m in family}
    for row in rows:
        m = by_name[row["case"]]
        row.update(x1d_start=m.x1d_start, offset=m.offset, sine_amplitude=m.sine_amplitude,
                   sine_frequency=m.sine_frequency)
    return rows


def verdicts(rows):
    """Whether each run of TARGET_CONTROLLER meets TARGETS, by member name.

    Returns
    -------
    dict
        member name -> {"finite", "u_bound", "late_bound", "rmse_vs_mpc", "ok"}; the x3e
        check is None where the MPC has no completed run of the member.
    """
    mpc = {r["case"]: r for r in rows if r["controller"] == YARDSTICK
           and r["ended"] == "completed"}
    out = {}
    for r in rows:
        if r["controller"] != TARGET_CONTROLLER:
            continue
        done = r["ended"] == "completed"
        v = {"finite": done,
             "u_bound": done and max(r["peak_u"]) <= U_BOUND,
             "late_bound": done and r["late_max_abs_e"] < LATE_BOUND,
             "rmse_vs_mpc": None}
        if r["case"] in mpc:
            v["rmse_vs_mpc"] = done and (r["rmse"]["x3e"]
                                         <= RMSE_FACTOR * mpc[r["case"]]["rmse"]["x3e"])
        v["ok"] = all(x is not False for x in v.values())
        out[r["case"]] = v
    return out


def table(rows):
    """Per controller over the family: members completed, the worst late error, the largest
    |u|, and the worst x3e RMSE, as a Markdown table."""
    lines = ["| controller | family | completed | worst late max abs e | largest abs u | "
             "worst x3e RMSE | members with late max abs e < 0.05 |", "|" + " --- |" * 7]
    for name in sorted({r["controller"] for r in rows}):
        for part, pick in (("start, offset", lambda r: not r["sine_amplitude"] and r["offset"]),
                           ("start, no offset",
                            lambda r: not r["sine_amplitude"] and not r["offset"]),
                           ("sine", lambda r: bool(r["sine_amplitude"]))):
            sel = [r for r in rows if r["controller"] == name and pick(r)]
            done = [r for r in sel if r["ended"] == "completed"]
            if not sel:
                continue
            good = sum(r["late_max_abs_e"] < LATE_BOUND for r in done)
            lines.append(f"| {name} | {part} | {len(done)}/{len(sel)} | "
                         f"{_largest(done, lambda r: r['late_max_abs_e']):.3g} | "
                         f"{_largest(done, lambda r: max(r['peak_u'])):.3g} | "
                         f"{_largest(done, lambda r: r['rmse']['x3e']):.3g} | "
                         f"{good}/{len(sel)} |")
    return "\n".join(lines)


def _largest(rows, key):
    """max of key(row) over rows (NaN for none)."""
    return max((key(r) for r in rows), default=float("nan"))


def plot(rows, path):
    """Late max |e| and max |u| against x1d(0), per controller, with and without the
    offset, as a PNG (runs that did not complete are left out)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(11, 7))
    for col, offset in enumerate((True, False)):
        for name in sorted({r["controller"] for r in rows}):
            sel = sorted((r for r in rows if r["controller"] == name and r["offset"] == offset
                          and not r["sine_amplitude"] and r["ended"] == "completed"),
                         key=lambda r: r["x1d_start"])
            x = [r["x1d_start"] for r in sel]
            axes[0, col].plot(x, [r["late_max_abs_e"] for r in sel], ".-", label=name)
            axes[1, col].plot(x, [max(r["peak_u"]) for r in sel], ".-", label=name)
        axes[0, col].axhline(LATE_BOUND, color="k", linestyle=":", linewidth=0.8)
        axes[1, col].axhline(U_BOUND, color="k", linestyle=":", linewidth=0.8)
        axes[0, col].set_title(f"x(0) = xd(0){' + (0.5, 0.5, 0.5)' if offset else ''}")
        axes[1, col].set_xlabel("x1d(0)")
        for ax in axes[:, col]:
            ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("max |e_i| after 10 s")
    axes[1, 0].set_ylabel("max |u1|, |u2| over the run")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("The reference family: every controller, default parameters, 20 s at 1 ms")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(rows, out):
    """DIR/reference_family.json and reference_family.png; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"targets": {"controller": TARGET_CONTROLLER, "u_bound": U_BOUND,
                           "late_bound": LATE_BOUND, "x3e_rmse_factor_of_mpc": RMSE_FACTOR},
               "verdicts": verdicts(rows), "runs": rows}
    (out / "reference_family.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(rows, out / "reference_family.png")
    return [out / "reference_family.json", out / "reference_family.png"]


def main(argv=None):
    """The command line: run the family, print its table, write its files; returns the exit
    code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--controller", action="append", choices=controllers(),
                    help="a controller to run (repeatable; default: all)")
    ap.add_argument("--part", action="append", choices=("start", "sine"),
                    help="a part of the family (repeatable; default: both)")
    ap.add_argument("--start", action="append", type=float,
                    help="only the start members with this x1d(0) (repeatable)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    dask_cluster.add_arguments(ap, LOG)
    args = ap.parse_args(argv)
    where = dask_cluster.cluster_of(ap, args, args.out, LOG)
    parts = set(args.part or ("start", "sine"))
    chosen = [m for m in members()
              if ("sine" if m.sine_amplitude else "start") in parts
              and (args.start is None or m.sine_amplitude or m.x1d_start in args.start)]
    names = list(dict.fromkeys(args.controller or controllers()))      # each once
    engine_choice.refuse(ap, args.engine, (case_system(PAPER_CONFIG, n) for n in names))
    ensure_built()
    rows = run(names, chosen, args.stop, cluster=where, folder=args.out, engine=args.engine)
    print(table(rows))
    verdict = verdicts(rows)
    missed = [name for name, v in verdict.items() if not v["ok"]]
    print(f"{TARGET_CONTROLLER}: targets met on {len(verdict) - len(missed)} of "
          f"{len(verdict)} members" + (f"; missed on {', '.join(missed)}" if missed else ""))
    for path in write(rows, args.out):
        print(f"wrote {path}")
    return 1 if missed else 0


if __name__ == "__main__":
    run_and_exit(main)
