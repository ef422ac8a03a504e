"""The engine a study's cases run on (``--engine``): its place in a case's parameters and
key, which systems it can run, and the run itself.

    params = with_engine({"controller": "T3Controller", ...}, "libcosim")
    result = completed_run(system, params, stop=20.0, step=1e-3, settings=settings)

A case carries its engine in its params (``"engine"``), so that a Dask worker runs it there.
The master, the default, is left out of params and keys: the logs of studies run before
there was a choice resume as they are.  A case's run goes through ``harness.run``; one that
fails before its first row or ends before its stop time raises CosimError with the reason,
which each study turns into its error row (``"ended": "error: ..."``).
"""
import sys
from pathlib import Path

from harness.core.errors import CosimError
from harness.engines import ENGINES, FMU_ENGINES, RENAMED
from harness.engines.execution import run

DEFAULT = "master"
CHOICES = ENGINES + tuple(RENAMED)      # the option's choices: the old name is accepted
# the loop the reference engine runs (harness/engines/reference.py): {instance: the model
# of the project's FMU it computes}
REFERENCE_LOOP = {"plant": "NWRPlant", "controller": "T3Controller"}


def chosen(name, note=None):
    """The engine a command's ``--engine`` names: an old name replaced by its new one, with
    a note to `note` (default: standard error), as harness/cosim.py does."""
    if name in RENAMED:
        print(f"note: --engine {name} is now --engine {RENAMED[name]}; the old name will go",
              file=note or sys.stderr)
        return RENAMED[name]
    return name


def engine_of(params):
    """The engine a case's params name (the master when they name none)."""
    return params.get("engine", DEFAULT)


def with_engine(params, engine):
    """A case's params on `engine`: unchanged on the master, else with ``"engine"``."""
    return dict(params) if engine == DEFAULT else {**params, "engine": engine}


def keyed(key, engine):
    """A case's key on `engine`: the key itself on the master, else ``key@engine``."""
    return key if engine == DEFAULT else f"{key}@{engine}"


def named(params):
    """What a case's row says of its engine: ``{"engine": name}`` off the master, else
    nothing (rows of the master are as they were before there was a choice)."""
    engine = engine_of(params)
    return {} if engine == DEFAULT else {"engine": engine}


def refusal(engine, system):
    """Why `engine` cannot run `system`, or None when it can.

    The FMU engines run any system of FMUs; the reference engine computes the paper's loop
    of NWRPlant and T3Controller alone, so it runs a system of those two FMUs under their
    instance names and no other (it would run their mathematics whatever FMUs a system
    names).
    """
    if engine in FMU_ENGINES:
        return None
    if engine != "reference":
        return f"unknown engine {engine!r}; choose from {', '.join(ENGINES)}"
    if system.robot is not None:
        return ("the reference engine runs the paper's chained-form loop; a robot's system "
                f"runs on an FMU engine ({', '.join(FMU_ENGINES)})")
    models = {name: Path(path).stem for name, path in system.fmus.items()}
    if models != REFERENCE_LOOP:
        has = ", ".join(f"{name} ({model})" for name, model in models.items())
        return ("the reference engine runs the paper's loop alone, NWRPlant as plant and "
                f"T3Controller as controller; this system has {has}: run it on an FMU "
                f"engine ({', '.join(FMU_ENGINES)})")
    return None


def check(engine, systems):
    """Raise CosimError saying why, when `engine` cannot run one of `systems` (an iterable
    of System): what a study's command asks before it starts."""
    for system in systems:
        reason = refusal(engine, system)
        if reason:
            raise CosimError(f"--engine {engine}: {reason}")


def refuse(ap, engine, systems):
    """Stop a command (``ap.error``, exit 2) before anything runs when `engine` cannot run
    one of `systems`."""
    try:
        check(engine, systems)
    except CosimError as exc:
        ap.error(str(exc))


def completed_run(system, params, stop, step, settings=None, master="gauss-seidel"):
    """The Result of a case's system run to `stop` on the engine its params name.

    Parameters
    ----------
    system : harness.core.system.System
    params : dict
        The case's params (their ``"engine"``, the master by default).
    stop, step : float
        Stop time and communication step [s].
    settings : dict, optional
        ``{(fmu, variable): value}`` on top of the system's parameters.
    master : {"gauss-seidel", "jacobi"}
        The coupling of our master (the other engines have their own).

    Raises
    ------
    CosimError
        When the run fails, before its first row or after (the message says where): the
        study's error row.
    """
    return run(system, engine_of(params), stop, step, master=master, settings=settings or {},
               echo=None).check()
