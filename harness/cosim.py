"""Co-simulate the paper's case study and print the RMSE table beside the paper's Table 2.

    python harness/cosim.py [--engine fmpy|reference|libcosim|ecos] [--master gauss-seidel|jacobi]
                            [--config FILE.toml|FILE.ssp] [--controller MODEL] [--stop S]
                            [--step H] [--out DIR] [--set fmu.var=value ...] [--no-plots]
                            [--export-ssp FILE.ssp]

engine fmpy (default): the controller and plant FMUs (built into dist/ when missing or stale)
co-simulated by our master on fmpy's FMI 2.0 API; engine libcosim: the same FMUs co-simulated
by the Open Simulation Platform's libcosim (harness/libcosim_engine.py); engine ecos: the same
FMUs run as an SSP by the native ecos program (harness/ecos_engine.py); engine reference: the
same mathematics in one process, integrated by RK4 with continuous coupling.  --export-ssp
writes the system that would run (config, --controller, --set, --stop, --step) as an SSP 1.0
package and exits without running it; --config FILE.ssp runs one.
"""
import argparse
import math
import signal
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness import ecos_engine, plots, reference_engine  # noqa: E402
from harness.config import DIST, PAPER_CONFIG, build_own_fmus, load_config  # noqa: E402
from harness.master import MASTERS, CosimError, Master, run_and_exit, steps_for  # noqa: E402
from harness.results import ResultWriter, rmse_table  # noqa: E402
from t3nwr.simulate import PAPER_TABLE2  # noqa: E402

ENGINES = ("fmpy", "reference", "libcosim", "ecos")
FMU_ENGINES = ("fmpy", "libcosim", "ecos")      # the engines that run the system's FMUs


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


class Progress:
    """A one-line progress bar on stderr, redrawn at most 5 times a second (terminals only)."""

    def __init__(self, stop, enabled):
        self.stop, self.enabled, self.last = stop, enabled, 0.0

    def __call__(self, k, n):
        now = time.monotonic()
        if not self.enabled or (now - self.last < 0.2 and k < n):
            return
        self.last = now
        done = int(30 * k / n)
        sys.stderr.write(f"\r[{'#' * done}{'.' * (30 - done)}] {100 * k / n:5.1f} %  "
                         f"t = {self.stop * k / n:7.3f} s")
        if k == n:
            sys.stderr.write("\n")
        sys.stderr.flush()


def error_columns(columns):
    """The e1..e3 outputs of the first FMU that has all three (the controller's)."""
    for name in columns:
        prefix = name[: -len("e1")]
        if name.endswith(".e1") and all(f"{prefix}e{i}" in columns for i in (2, 3)):
            return [f"{prefix}e{i}" for i in (1, 2, 3)]
    return []


def catch_ctrl_c():
    """From now on Ctrl-C only appends to the returned list, which the run reads between
    steps: a KeyboardInterrupt raised inside an FMU's Python code would be fmi2Fatal."""
    flag = []
    signal.signal(signal.SIGINT, lambda *_: flag.append(True))
    return flag


def run_reference(args, settings, info):
    try:
        built = reference_engine.build(settings)
        steps_for(args.stop, args.step)
    except (ValueError, CosimError) as exc:
        raise SystemExit(f"error: {exc}") from None
    columns = reference_engine.column_names()
    writer = ResultWriter(args.out, columns, error_columns(columns),
                          {**info, "master": "monolithic-rk4"})
    interrupt = catch_ctrl_c()

    def on_row(t, values):
        writer.append(t, values)
        if interrupt:           # stop between rows, never inside one
            raise KeyboardInterrupt

    result, ended = None, "completed"
    try:
        result = reference_engine.run(built, args.stop, args.step, on_row)
        ended = "completed" if result.ok else result.message
    except ValueError as exc:
        ended = f"error: {exc}"
    except KeyboardInterrupt:
        ended = f"interrupted (Ctrl-C) at t = {writer.last_time:.6g} s"
    return writer, {"master": "monolithic-rk4", "wall_s": result.wall_s if result else None,
                    "ended": ended}


def controller_fmu(model, system):
    """The FMU of a controller of this project by model name, in place of the system's."""
    from harness.robustness import controllers

    names = controllers()
    if model not in names:
        raise CosimError(f"--controller {model!r}: not one of {', '.join(names)}")
    if "controller" not in system.fmus:
        raise CosimError("--controller: the system has no FMU named 'controller' to replace")
    path = DIST / f"{model}.fmu"
    build_own_fmus([path], DIST)
    return path


def fmu_system(args):
    """The system the FMU engines run: the config's, with --controller swapped in."""
    system = load_config(args.config)
    if args.controller:
        system.fmus["controller"] = controller_fmu(args.controller, system)
    return system


def run_fmus(args, settings, info):
    """The system's FMUs under our master (engine fmpy) or libcosim (engine libcosim)."""
    try:
        steps_for(args.stop, args.step)
        system = fmu_system(args)
        if args.engine == "libcosim":
            from harness.libcosim_engine import LibcosimEngine

            master = LibcosimEngine(system, args.step, args.stop)
        else:
            master = Master(system, args.master)
    except CosimError as exc:
        raise SystemExit(f"error: {exc}") from None
    ended, algorithm = "completed", getattr(master, "algorithm", args.master)
    try:
        master.initialise(args.stop, {**system.parameters, **settings})
        # an engine that measures the tracking errors itself (libcosim) gives the RMSE
        tracking = getattr(master, "measures_tracking", False)
        errors = [] if tracking else error_columns(master.columns)
        writer = ResultWriter(args.out, master.columns, errors,
                              {**info, "master": algorithm,
                               "config": str(Path(args.config).resolve()),
                               "fmus": {n: str(p) for n, p in system.fmus.items()}})
        interrupt = catch_ctrl_c()
        try:
            master.run(args.stop, args.step, writer.append,
                       Progress(args.stop, sys.stderr.isatty() and not args.no_progress),
                       should_stop=lambda: bool(interrupt))
            if master.interrupted:
                ended = f"interrupted (Ctrl-C) at t = {writer.last_time:.6g} s"
        except CosimError as exc:
            ended = f"error: {exc}"
    except CosimError as exc:
        raise SystemExit(f"error: {exc}") from None
    finally:
        master.free()
    result = {"master": algorithm, "wall_s": master.wall_s, "ended": ended}
    if tracking:
        result.update(master.tracking_rmse())
    return writer, result


def export_ssp(args, settings):
    """--export-ssp: write the system that would run, say where, and run nothing."""
    from harness import ssp

    if args.engine not in FMU_ENGINES:
        raise SystemExit(f"error: --export-ssp needs an FMU engine ({', '.join(FMU_ENGINES)}), "
                         f"not --engine {args.engine}")
    try:
        steps_for(args.stop, args.step)
        path = ssp.export_ssp(fmu_system(args), settings, args.export_ssp, args.stop, args.step)
    except CosimError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"wrote {path} (SSP 1.0: {args.stop:g} s at {args.step:g} s; run it with "
          f"python harness/cosim.py --config {path})")
    return 0


def experiment_defaults(args):
    """--stop and --step when not given: the .ssp's DefaultExperiment, else 20 s at 1e-3 s."""
    stop = step = None
    if Path(args.config).suffix.lower() == ".ssp":
        from harness.ssp import default_experiment

        try:
            stop, step = default_experiment(args.config)
        except CosimError as exc:
            raise SystemExit(f"error: {exc}") from None
    if args.stop is None:
        args.stop = stop if stop is not None else 20.0
    if args.step is None:
        args.step = step if step is not None else 1e-3


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=ENGINES, default="fmpy",
                    help="fmpy: the FMUs under our master (default); libcosim: the FMUs under "
                         "libcosim's fixed-step algorithm; ecos: the native ecos program "
                         "(ecospy) runs the system as an SSP; reference: one process, RK4")
    ap.add_argument("--master", choices=MASTERS, default="gauss-seidel",
                    help="co-simulation master of the fmpy engine (default gauss-seidel)")
    ap.add_argument("--config", default=str(PAPER_CONFIG),
                    help="system file: FMUs, connections, order, parameters, as TOML or an SSP "
                         "package (default: the paper's loop)")
    ap.add_argument("--controller", metavar="MODEL",
                    help="swap in another controller FMU of the project by name: "
                         "T3Controller (default), SMCController, MPCController, T3FLCController")
    ap.add_argument("--stop", type=float,
                    help="stop time [s] (default: an .ssp's DefaultExperiment, else 20)")
    ap.add_argument("--step", type=float,
                    help="communication step [s] (default: an .ssp's DefaultExperiment, "
                         "else 1e-3)")
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                    help="set a parameter or start value, e.g. plant.disturbance_scale=2")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--export-ssp", metavar="FILE.ssp",
                    help="write the system that would run as an SSP 1.0 package and exit "
                         "without running it")
    args = ap.parse_args(argv)
    experiment_defaults(args)
    if not (args.step > 0 and math.isfinite(args.step)):
        ap.error(f"--step {args.step}: must be a positive finite number")
    if not (args.stop > 0 and math.isfinite(args.stop)):
        ap.error(f"--stop {args.stop}: must be a positive finite number")
    settings = parse_set(args.set)
    if args.controller and args.engine not in FMU_ENGINES:
        ap.error("--controller needs an FMU engine (the reference engine runs T3Controller)")
    if args.export_ssp:
        return export_ssp(args, settings)
    # Ctrl-C before the run starts just ends the program, even where SIGINT was inherited
    # as ignored; during the run catch_ctrl_c() takes over and the files get finished.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    run = run_fmus if args.engine in FMU_ENGINES else run_reference
    if args.engine == "ecos":
        run = lambda *a: ecos_engine.run(*a, fmu_system, error_columns)     # noqa: E731
    info = {"engine": args.engine, "master": args.master, "step": args.step, "stop": args.stop,
            "settings": {f"{f}.{v}": x for (f, v), x in settings.items()}}
    writer, result = run(args, settings, info)
    metrics = writer.close({**result, "steps": max(writer.rows - 1, 0)})
    ended = result["ended"]
    print(rmse_table(metrics["rmse"], PAPER_TABLE2))
    if (args.stop, args.step) != (20.0, 1e-3):
        print(f"(the paper's rows are for 20 s at 1e-3 s; this run is {args.stop:g} s at "
              f"{args.step:g} s, so its RMSE is not comparable with them)")
    print(f"engine {args.engine}, master {result['master']}: {metrics['steps']} steps of "
          f"{args.step} s, wall {metrics['wall_s'] or float('nan'):.2f} s, {ended}")
    if ended != "completed":
        kept = "no rows" if writer.last_time is None else f"rows up to t = {writer.last_time:.6g} s"
        print(f"run ended early: {ended}; results kept: {kept}", file=sys.stderr)
    if not args.no_plots and writer.rows > 1:
        for path in plots.plot_all(Path(args.out) / "results.csv", args.out):
            print(f"wrote {path}")
    print(f"wrote {Path(args.out) / 'results.csv'} and {Path(args.out) / 'metrics.json'}")
    return 0 if ended == "completed" else 1


if __name__ == "__main__":
    run_and_exit(main)
