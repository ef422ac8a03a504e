"""Co-simulate the paper's case study and print the RMSE table beside the paper's Table 2.

    python harness/cosim.py [--engine master|reference|libcosim|ecos] [--master gauss-seidel|jacobi]
                            [--config FILE.toml|FILE.ssp] [--controller MODEL] [--stop S]
                            [--step H] [--out DIR] [--fmus DIR] [--set-file FILE.toml]
                            [--set fmu.var=value ...] [--no-plots] [--export-ssp FILE.ssp]
    t3nwr cosim [the same options]                  (installed: docs/install.md)

engine master (default): the system's FMUs (the project's built first into --fmus DIR, dist/
by default, when missing or stale) co-simulated by our master on fmpy's FMI 2.0 API;
libcosim: the same FMUs under the Open Simulation Platform's libcosim; ecos: the same FMUs
run as an SSP by the native ecos program; reference: the same mathematics in one process,
integrated by RK4 with continuous coupling (harness/engines/).  --export-ssp writes the
system that would run (config, --controller, --set, --stop, --step) as an SSP 1.0 package
and exits without running it; --config FILE.ssp runs one.  --set-file takes a TOML file of
[parameters.<fmu>] tables (as a system file holds them; `t3nwr tune` writes one); --set
overrides it.  Results: docs/interface.md, "Result files".
"""
import argparse
import math
import signal
import sys
import tomllib
from pathlib import Path

from t3nwr.paper import TABLE2, TABLE2_PROPOSED

from harness.core import ssp
from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.algorithm import MASTERS
from harness.core.observers import CsvWriter, LiveMetrics, ProgressBar
from harness.core.process import run_and_exit
from harness.engines import ENGINES, FMU_ENGINES, RENAMED
from harness.engines.execution import DEFAULT_STEP, DEFAULT_STOP, experiment_of
from harness.engines.execution import run as harness_run
from harness.studies.catalog import build_needed, controllers, fmu_folder, prepared
from harness.studies.figures import plot_all
from harness.studies.robot_figures import animate_robot, plot_robot, wheel_limit


def parse_set(items):
    """['fmu.var=value', ...] -> {(fmu, var): float}; raises SystemExit with the bad item."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        fmu, dot, var = name.partition(".")
        if not sep or not dot or not fmu or not var:
            raise SystemExit(f"--set {item!r}: expected fmu.variable=value")
        try:
            number = float(value)
        except ValueError:
            raise SystemExit(f"--set {item!r}: value {value!r} is not a number") from None
        if not math.isfinite(number):
            raise SystemExit(f"--set {item!r}: value must be finite")
        out[(fmu, var)] = number
    return out


def read_set_file(path):
    """The [parameters.<fmu>] tables of a TOML file (the form a system file's parameters take,
    and the file `t3nwr tune` writes) -> {(fmu, var): float}; SystemExit naming the file
    and the bad entry."""
    where = f"--set-file {path}"
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SystemExit(f"{where}: {exc}") from None
    tables = data.get("parameters")
    if set(data) != {"parameters"} or not isinstance(tables, dict) or not tables:
        found = ", ".join(sorted(set(data) - {"parameters"})) or "no [parameters.<fmu>] table"
        raise SystemExit(f"{where}: expected only [parameters.<fmu>] tables, found {found}")
    out = {}
    for fmu, table in tables.items():
        if not isinstance(table, dict):
            raise SystemExit(f"{where}: parameters.{fmu} is not a table")
        for var, value in table.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SystemExit(f"{where}: {fmu}.{var} = {value!r} is not a number")
            if not math.isfinite(value):
                raise SystemExit(f"{where}: {fmu}.{var} = {value!r}: must be finite")
            out[(fmu, var)] = float(value)
    return out


def catch_ctrl_c():
    """From now on Ctrl-C only appends to the returned list, which the run reads between
    steps (a KeyboardInterrupt raised inside an FMU's Python code would fail its call); the
    returned function is the run's should_stop."""
    flag = []
    signal.signal(signal.SIGINT, lambda *_: flag.append("Ctrl-C"))
    return lambda: flag[-1] if flag else None


def experiment_defaults(args):
    """--stop and --step when not given: the .ssp's DefaultExperiment or the TOML's
    [experiment], else 20 s at 1e-3 s."""
    if Path(args.config).suffix.lower() == ".ssp":
        experiment = ssp.default_experiment(args.config)
    else:
        experiment = load_config(args.config).experiment
    args.stop, args.step = experiment_of(experiment, args.stop, args.step)


def export(args, settings):
    """--export-ssp: write the system that would run, say where, and run nothing."""
    if args.engine not in FMU_ENGINES:
        raise CosimError(f"--export-ssp needs an FMU engine ({', '.join(FMU_ENGINES)}), "
                         f"not --engine {args.engine}")
    system = prepared(args.config, args.controller, args.fmus)
    path = ssp.export_ssp(system, settings, args.export_ssp, args.stop, args.step)
    print(f"wrote {path} (SSP 1.0: {args.stop:g} s at {args.step:g} s; run it with "
          f"python harness/cosim.py --config {path})")
    return 0


def run_system(args, settings, info):
    """Run the system on the chosen engine with the result files and the progress bar as
    observers; returns (the Result, metrics.json's content).  Raises CosimError before any
    row."""
    if args.engine == "reference":          # its FMUs are not run: none to build
        system = load_config(args.config)
    else:
        system = prepared(args.config, args.controller, args.fmus)
    if not system.tracking:
        print("note: the system names no tracked variables ([[tracking]] tables in a TOML "
              "file, the org.t3nwr.tracking annotation in an SSP): the run has no RMSE and no "
              "figures", file=sys.stderr)
    metrics = LiveMetrics(args.out, {**info, "config": str(Path(args.config).resolve()),
                                     "fmus": {n: str(p) for n, p in system.fmus.items()}})
    observers = [CsvWriter(args.out, on_flush=metrics.flushed), metrics,
                 ProgressBar(sys.stderr.isatty() and not args.no_progress)]
    previous = signal.getsignal(signal.SIGINT)
    try:
        result = harness_run(system, args.engine, args.stop, args.step, master=args.master,
                             settings=settings, observers=observers,
                             should_stop=catch_ctrl_c(), log_path=Path(args.out) / "ecos.log")
    finally:
        signal.signal(signal.SIGINT, previous)
    return result, metrics.metrics


def parser():
    """The command line's options."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=ENGINES + tuple(RENAMED), default="master",
                    help="master: the FMUs under our master on fmpy's FMI API (default; "
                         "'fmpy' is its old name); libcosim: the FMUs under "
                         "libcosim's fixed-step algorithm; ecos: the native ecos program "
                         "(ecospy) runs the system as an SSP; reference: one process, RK4")
    ap.add_argument("--master", choices=MASTERS, default="gauss-seidel",
                    help="coupling of the master engine (default gauss-seidel)")
    ap.add_argument("--config", default=str(PAPER_CONFIG),
                    help="system file: FMUs, connections, order, parameters, tracked "
                         "variables, as TOML or an SSP package (default: the paper's loop)")
    ap.add_argument("--controller", metavar="MODEL",
                    help="swap in another controller FMU of the project by name: "
                         + ", ".join(controllers()))
    ap.add_argument("--stop", type=float,
                    help="stop time [s] (default: an .ssp's DefaultExperiment, else 20)")
    ap.add_argument("--step", type=float,
                    help="communication step [s] (default: an .ssp's DefaultExperiment, "
                         "else 1e-3)")
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--fmus", metavar="DIR", type=Path, default=fmu_folder(),
                    help="the folder of the project's FMUs, built there first when missing "
                         "or stale (default: $T3NWR_FMU_FOLDER, else dist/: the checkout's, "
                         "or the current folder's for an installed t3nwr)")
    ap.add_argument("--set-file", metavar="FILE.toml",
                    help="parameters from the [parameters.<fmu>] tables of a TOML file")
    ap.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                    help="set a parameter or start value, e.g. plant.disturbance_scale=2")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ap.add_argument("--animate", action="store_true",
                    help="a robot's system: also write DIR/robot.gif, the run animated")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--export-ssp", metavar="FILE.ssp",
                    help="write the system that would run as an SSP 1.0 package and exit "
                         "without running it")
    return ap


def main(argv=None):
    """Run the command; returns the exit code (1 when the run did not complete)."""
    ap = parser()
    args = ap.parse_args(argv)
    if args.engine in RENAMED:
        print(f"note: --engine {args.engine} is now --engine {RENAMED[args.engine]}; the old "
              "name will go", file=sys.stderr)
        args.engine = RENAMED[args.engine]
    try:
        experiment_defaults(args)
    except CosimError as exc:
        raise SystemExit(f"error: {exc}") from None
    if not (args.step > 0 and math.isfinite(args.step)):
        ap.error(f"--step {args.step}: must be a positive finite number")
    if not (args.stop > 0 and math.isfinite(args.stop)):
        ap.error(f"--stop {args.stop}: must be a positive finite number")
    settings = {**(read_set_file(args.set_file) if args.set_file else {}), **parse_set(args.set)}
    if args.controller and args.engine not in FMU_ENGINES:
        ap.error("--controller needs an FMU engine (the reference engine runs T3Controller)")
    # Ctrl-C before the run starts just ends the program, even where SIGINT was inherited
    # as ignored; during the run catch_ctrl_c() takes over and the files get finished.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    info = {"engine": args.engine, "master": args.master, "step": args.step, "stop": args.stop,
            "settings": {f"{f}.{v}": x for (f, v), x in settings.items()},
            "paper_rmse": TABLE2_PROPOSED}
    try:
        if args.engine in FMU_ENGINES:      # building is explicit, before the system loads
            build_needed(args.config, args.controller, args.fmus)
        if args.export_ssp:
            return export(args, settings)
        result, metrics = run_system(args, settings, info)
    except CosimError as exc:
        raise SystemExit(f"error: {exc}") from None
    system, robot, ended = result.system, result.system.robot, result.ended
    if result.start.not_recorded:
        print("note: String outputs are not recorded: " + ", ".join(result.start.not_recorded),
              file=sys.stderr)
    if robot is not None:
        print(robot_table(metrics["robot"]))
    elif system.tracking:
        print_paper_table(metrics, args)
    print(f"engine {result.start.engine}, master {result.start.algorithm}: {result.steps} "
          f"steps of {args.step} s, wall {result.wall_s:.2f} s, {ended}")
    if not result.completed:
        kept = ("no rows" if result.last_time is None
                else f"rows up to t = {result.last_time:.6g} s")
        print(f"run ended early: {ended}; results kept: {kept}", file=sys.stderr)
    csv_path = Path(args.out) / "results.csv"
    if not args.no_plots and result.rows > 1 and (robot is not None or system.tracking):
        write_figures(result, system, args.out,
                      wheel_limit(system, settings) if robot is not None else None)
    if args.animate and robot is not None and result.rows > 1:
        gif = animate_robot(result, Path(args.out) / "robot.gif", robot)
        print(f"wrote {gif}")
    print(f"wrote {csv_path} and {Path(args.out) / 'metrics.json'}")
    return 0 if result.completed else 1


def robot_table(figures):
    """The robot's late errors and peak commands as a few lines."""
    if not figures:
        return "no rows: no robot metrics"
    late = figures["late_max_position_error"]
    if late is None:
        return f"the run ends before t = {figures['t_late']:g} s: no late errors"
    return (f"after t = {figures['t_late']:g} s: max position error "
            f"{late:.4g} m, max heading error {figures['late_max_heading_error']:.4g} rad\n"
            f"peak |v| {figures['peak_v']:.4g} m/s, peak |omega| {figures['peak_omega']:.4g} "
            "rad/s")


def write_figures(result, system, out, max_wheel_speed=None):
    """The PNG figures of the run: a robot's (path, errors, commands), else the tracked
    pairs'."""
    if system.robot is not None:
        paths = plot_robot(result, out, system.robot, max_wheel_speed=max_wheel_speed)
    else:
        paths = plot_all(result, out, system.tracking)
    for path in paths:
        print(f"wrote {path}")


def print_paper_table(metrics, args):
    """The run's RMSE beside the paper's Table 2."""
    print(rmse_table(metrics["rmse"], {f"paper: {k}": v for k, v in TABLE2.items()}))
    if (args.stop, args.step) != (DEFAULT_STOP, DEFAULT_STEP):
        print(f"(the paper's rows are for 20 s at 1e-3 s; this run is {args.stop:g} s at "
              f"{args.step:g} s, so its RMSE is not comparable with them)")


def rmse_table(rmse, reference_rows):
    """The run's RMSE ({error: value}) beside reference rows ({label: (value, ...)}, in the
    order of `rmse`), as text."""
    names = list(rmse)
    lines = [f"{'controller':28s} " + " ".join(f"{name:>8s}" for name in names)]
    for label, values in reference_rows.items():
        lines.append(f"{label:28s} " + " ".join(f"{v:8.4f}" for v in values[:len(names)]))
    lines.append(f"{'this run':28s} " + " ".join(
        f"{rmse[k]:8.4f}" if rmse[k] is not None and math.isfinite(rmse[k]) else f"{'nan':>8s}"
        for k in names))
    return "\n".join(lines)


if __name__ == "__main__":
    run_and_exit(main)
