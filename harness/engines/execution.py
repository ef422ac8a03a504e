"""One way to run a system, whatever runs it: ``run`` (exported as ``harness.run``).

    from harness import run, load_system
    result = run(load_system("harness/configs/paper.toml", "dist"), stop=2.0, step=1e-3)
    result["plant.x1"], result.ended, result.wall_s

The engine is chosen by name (harness/engines/__init__.py); observers (harness/core/
observers.py) see every row as it comes; the Result holds every row as columns.  The command
line (harness/cosim.py), every study and the bench run systems through it.
"""
import sys
from pathlib import Path

from harness.core.config import load_config
from harness.core.errors import CosimError
from harness.core.experiment import steps_for
from harness.core.result import COMPLETED, Result, RowBuffer, RunStart
from harness.core.tracking import missing_columns
from harness.engines import FMU_ENGINES, canonical_engine, make_engine

DEFAULT_STOP, DEFAULT_STEP = 20.0, 1e-3


def experiment_of(experiment, stop=None, step=None):
    """(stop, step) [s]: those given, else the system's `experiment` ((stop, step) with
    either None, or None), else 20 s at 1e-3 s."""
    default_stop, default_step = experiment or (None, None)
    stop = stop if stop is not None else default_stop if default_stop is not None \
        else DEFAULT_STOP
    step = step if step is not None else default_step if default_step is not None \
        else DEFAULT_STEP
    return stop, step


def run(system, engine="master", stop=None, step=None, *, master="gauss-seidel",
        settings=None, observers=(), should_stop=None, echo=sys.stderr, native=True,
        log_path=None):
    """Run a system from 0 to `stop` with a fixed communication step.

    Parameters
    ----------
    system : harness.core.system.System or str or pathlib.Path
        The system, or a system file (TOML or SSP) whose FMUs are built.
    engine : {"master", "libcosim", "ecos", "reference"}
        Who runs it: our Jacobi/Gauss-Seidel master on fmpy's FMI API (``"fmpy"``, its old
        name, is accepted with a deprecation warning), the OSP's libcosim, the native ecos
        program, or the paper's loop in one process (no FMUs).
    stop, step : float, optional
        Stop time and communication step [s]; default: the system's experiment, else 20 s
        at 1e-3 s.
    master : {"gauss-seidel", "jacobi"}
        The coupling of our master.
    settings : dict, optional
        ``{(fmu, variable): value}``: parameters and start values on top of the system's.
    observers : sequence of harness.core.observers.Observer
        Told of the start, every row and the end, in this order.
    should_stop : callable, optional
        Asked between steps (or batches of them); a true answer ends the run early, and a
        string answer says why (``"Ctrl-C"``).
    echo : file or None
        Where our master prints the FMUs' warnings and errors as they come.
    native : bool
        Let our master's repeating iterations run in C.
    log_path : str or pathlib.Path, optional
        Where the ecos engine writes ecos's log.

    Returns
    -------
    harness.core.result.Result
        Every row recorded, however the run ended: ``ended`` says ``"completed"``,
        ``"interrupted (...) at t = ..."`` or ``"error: ..."`` naming the FMU, the FMI call
        and the time.

    Raises
    ------
    harness.core.errors.CosimError
        Before any row: an unknown engine, a bad time grid, a missing FMU, a system the
        engine cannot run, a setting the FMUs refuse.
    """
    if isinstance(system, (str, Path)):
        system = load_config(system)
    name = canonical_engine(engine)
    stop, step = experiment_of(system.experiment, stop, step)
    n = steps_for(stop, step)
    if name in FMU_ENGINES:
        system.check_files()
    runner = make_engine(name, system, stop, step, master, log_path=log_path, echo=echo,
                         native=native)
    try:
        runner.initialise(settings or {})
        missing = missing_columns(runner.columns, system.tracking)
        if missing:
            raise CosimError(f"the tracked column {missing[0]} is not an output of the system; "
                             f"its outputs are {', '.join(runner.columns)}")
        start = RunStart(system, name, runner.algorithm, tuple(runner.columns), stop, step, n,
                         RowBuffer(runner.columns, min(n + 1, 1 << 16)),
                         tuple(getattr(runner, "not_recorded", ())))
        return _stepped(runner, start, observers, should_stop)
    finally:
        runner.free()


def _stepped(runner, start, observers, should_stop):
    """Step the initialised engine, passing each row to the observers; the Result."""
    recorded = start.recorded

    def on_row(t, values):
        recorded.append(t, values)
        for observer in observers:
            observer.observed(t, values)

    reason = []

    def asked():
        answer = should_stop() if should_stop is not None else False
        if answer:
            reason.append(answer)
        return bool(answer)

    for observer in observers:
        observer.started(start)
    ended = COMPLETED
    try:
        runner.run(on_row, None, asked if should_stop is not None else None)
        if runner.interrupted:
            ended = _interrupted(reason, start.so_far().last_time)
    except CosimError as exc:
        ended = f"error: {exc}"
    finally:
        time, columns = recorded.arrays()
        result = Result(time, columns, ended, start, _float(runner.wall_s), _step_us(runner),
                        dict(runner.info))
        for observer in observers:
            observer.finished(result)
    return result


def _interrupted(reason, last_time):
    why = reason[-1] if reason and isinstance(reason[-1], str) else "should_stop"
    if last_time is None:
        return f"interrupted ({why}) before the first row"
    return f"interrupted ({why}) at t = {last_time:.6g} s"


def _float(value):
    return float("nan") if value is None else float(value)


def _step_us(runner):
    """Each FMU's mean fmi2DoStep time [us], where the engine keeps step counts."""
    fmus = getattr(runner, "fmus", None) or {}
    return {name: 1e6 * fmu.step_s / max(fmu.steps, 1) for name, fmu in fmus.items()}
