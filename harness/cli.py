"""The `t3nwr` command: one subcommand per command of the project, each the command module's
own `main` with its own options (``t3nwr SUBCOMMAND --help`` lists them).

    t3nwr build [--out DIR] ...        build_fmu.py: build and validate the FMUs
    t3nwr cosim [--out DIR] ...        harness/cosim.py: run a system, write its results
    t3nwr compare | robustness | tune | convergence | ablations | unseen-plants |
          reference-family | robot | montecarlo [OPTIONS]
                                       the study of harness/studies/<name>.py (unseen_plants.py
                                       for unseen-plants, ...)
    t3nwr bench [OPTIONS]              harness/bench.py: the speed benchmarks

From a checkout, ``python -m harness SUBCOMMAND ...`` runs the same command.

Installed (``pip install t3nwr``), it works from any folder and writes where it is told: the
results into --out (a folder of the current one by default), the FMUs into --out of `build`
or --fmus of `cosim`, by default dist/ of the current folder (build_fmu.default_out), never
into the installed package.  Each subcommand needs the extra its libraries come with
(docs/install.md); one that is missing is named with the pip command that installs it.
"""
import argparse
import contextlib
import importlib
import sys
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version

from harness.core.extras import MissingExtra
from harness.core.process import run_and_exit


@dataclass(frozen=True)
class Command:
    """A subcommand: the module whose `main(argv)` it runs, and a line of help."""
    module: str
    help: str


COMMANDS = {
    "build": Command("build_fmu", "build and validate the FMUs (into dist/ or --out DIR)"),
    "cosim": Command("harness.cosim", "co-simulate a system (default: the paper's case) and "
                                      "write its results, metrics and figures"),
    "compare": Command("harness.studies.compare", "Table 2 reproduced: every controller FMU, and "
                                          "harder cases [studies]"),
    "robustness": Command("harness.studies.robustness", "the Sensor and Actuator FMUs in the loop: "
                                                "the robustness grid [studies]"),
    "tune": Command("harness.studies.tune", "tune a controller's gains [studies]"),
    "convergence": Command("harness.studies.convergence", "convergence to the reference as the "
                                                  "communication step shrinks"),
    "ablations": Command("harness.studies.ablations", "what each part of the controller is worth "
                                              "[studies]"),
    "unseen-plants": Command("harness.studies.unseen_plants", "plants the controller was not tuned "
                                                      "for [studies]"),
    "reference-family": Command("harness.studies.reference_family", "references it was not tuned "
                                                            "for [studies]"),
    "robot": Command("harness.studies.robot", "the robot study: every robot controller on every "
                                      "path [studies]"),
    "montecarlo": Command("harness.studies.montecarlo", "Monte Carlo over uncertain plants "
                                                "[studies]"),
    "bench": Command("harness.bench", "speed of the controller FMU and of our co-simulation "
                                      "[engines, studies]"),
}


def package_version():
    """The installed t3nwr's version ("not installed" in a checkout that was not)."""
    try:
        return version("t3nwr")
    except PackageNotFoundError:
        return "not installed"


def parser():
    """The command's own options and the subcommands (whose options are their modules')."""
    ap = argparse.ArgumentParser(
        prog="t3nwr", description="t3nwr: the FMUs of an observer-based type-3 fuzzy "
        "tracking controller, their build and their co-simulation",
        epilog="`t3nwr SUBCOMMAND --help` gives the options of each; [extra]: what to "
               "install beside the core, pip install 't3nwr[extra]' (docs/install.md)")
    ap.add_argument("--version", action="version", version=f"t3nwr {package_version()}")
    sub = ap.add_subparsers(dest="command", metavar="SUBCOMMAND", required=True)
    for name, command in COMMANDS.items():
        # no options of its own: everything after the name goes to the module's main
        sub.add_parser(name, help=command.help, add_help=False)
    return ap


@contextlib.contextmanager
def program_name(name):
    """sys.argv[0] is `name` meanwhile: the modules' parsers name their program after it, so
    that their usage and errors say `t3nwr cosim`, not `t3nwr`."""
    before = sys.argv[0] if sys.argv else None
    if sys.argv:
        sys.argv[0] = name
    try:
        yield
    finally:
        if before is not None:
            sys.argv[0] = before


def dispatch(argv=None):
    """Run the subcommand of `argv` (default: the process's arguments); returns its exit
    code, or a message for a missing extra."""
    args, rest = parser().parse_known_args(argv)
    try:
        with program_name(f"t3nwr {args.command}"):
            module = importlib.import_module(COMMANDS[args.command].module)
            return module.main(rest)
    except MissingExtra as exc:
        return f"error: {exc}"


def main(argv=None):
    """The console script `t3nwr`: runs the subcommand and ends the process with its code."""
    run_and_exit(lambda: dispatch(argv))


if __name__ == "__main__":
    main()
