"""Co-simulate the paper's case study and print the RMSE table beside the paper's Table 2.

    python harness/cosim.py [--engine reference] [--stop S] [--step H] [--out DIR]
                            [--set fmu.var=value ...]
"""
import argparse
import math
import signal
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness import plots, reference_engine  # noqa: E402
from harness.results import ResultWriter, rmse_table  # noqa: E402
from t3nwr.simulate import PAPER_TABLE2  # noqa: E402

ENGINES = ("reference",)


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=ENGINES, default="reference",
                    help="reference: plant and controller in one process, RK4")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time [s] (default 20)")
    ap.add_argument("--step", type=float, default=1e-3, help="step [s] (default 1e-3)")
    ap.add_argument("--out", default="out", help="output folder (default out/)")
    ap.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                    help="set a parameter or start value, e.g. plant.disturbance_scale=2")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    args = ap.parse_args(argv)
    if not (args.step > 0 and math.isfinite(args.step)):
        ap.error(f"--step {args.step}: must be a positive finite number")
    if not (args.stop > 0 and math.isfinite(args.stop)):
        ap.error(f"--stop {args.stop}: must be a positive finite number")
    settings = parse_set(args.set)
    try:
        built = reference_engine.build(settings)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None

    # Ctrl-C ends the run cleanly (files finished) even where SIGINT was inherited as ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    writer = ResultWriter(args.out, reference_engine.column_names(),
                          ["controller.e1", "controller.e2", "controller.e3"])
    result, ended = None, "completed"
    try:
        result = reference_engine.run(built, args.stop, args.step, writer.append)
        ended = "completed" if result.ok else result.message
    except ValueError as exc:
        ended = f"error: {exc}"
    except KeyboardInterrupt:
        ended = "interrupted (Ctrl-C)"
    metrics = writer.close({
        "engine": args.engine, "master": "monolithic-rk4", "step": args.step,
        "stop": args.stop, "steps": max(writer.rows - 1, 0),
        "wall_s": result.wall_s if result else None, "ended": ended,
        "settings": {f"{f}.{v}": x for (f, v), x in settings.items()}})
    print(rmse_table(metrics["rmse"], PAPER_TABLE2))
    print(f"engine {args.engine}: {metrics['steps']} steps of {args.step} s, "
          f"wall {metrics['wall_s'] or float('nan'):.2f} s, {ended}")
    if not args.no_plots and writer.rows > 1:
        for path in plots.plot_all(Path(args.out) / "results.csv", args.out):
            print(f"wrote {path}")
    print(f"wrote {Path(args.out) / 'results.csv'} and {Path(args.out) / 'metrics.json'}")
    return 0 if ended == "completed" else 1


if __name__ == "__main__":
    sys.exit(main())
