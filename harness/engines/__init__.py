"""The engines that run a system: one interface, whatever runs the FMUs.

    engine = make_engine("master", system, stop=20.0, step=1e-3, master="gauss-seidel")
    try:
        engine.initialise(settings)             # {(fmu, variable): value}
        engine.run(on_row, progress, should_stop)
    finally:
        engine.free()

Every engine has:

* ``name`` (as ``--engine`` says it), ``algorithm`` (its coupling), ``columns`` (the
  ``fmu.variable`` name of each value of a row), ``info`` (what it adds to metrics.json);
* ``initialise(settings)``: parameters and start values, on top of the system's own;
* ``run(on_row, progress=None, should_stop=None)``: ``on_row(t, values)`` gets every
  communication point in order, ``progress(k, n)`` the steps done, and ``should_stop()``
  is asked between steps (or batches of them); a failure raises ``CosimError`` after every
  row up to the last completed step has been passed on;
* after the run, ``wall_s`` (the stepping loop alone, without on_row) and ``interrupted``;
* ``free()``.

Most callers want ``harness.run`` (harness/engines/execution.py), which drives an engine
from start to end and returns the rows as a Result.

Engines: ``master`` (our Jacobi and Gauss-Seidel masters on fmpy's FMI API,
harness/engines/master.py; ``fmpy``, its old name, is accepted with a deprecation warning),
``libcosim`` (the Open Simulation Platform's libcosim), ``ecos`` (the native ecos program of
ecospy, on an SSP), ``reference`` (the same mathematics in one process, no FMUs).
"""
import sys
import warnings

ENGINES = ("master", "reference", "libcosim", "ecos")
FMU_ENGINES = ("master", "libcosim", "ecos")      # the engines that run the system's FMUs
# old names, still accepted: {old: new}
RENAMED = {"fmpy": "master"}


def canonical_engine(name):
    """The engine's name, its old name replaced by the new one with a DeprecationWarning."""
    if name in RENAMED:
        warnings.warn(f"engine {name!r} is now called {RENAMED[name]!r} (our master, which "
                      f"runs on fmpy's FMI API); the old name will go", DeprecationWarning,
                      stacklevel=3)
        return RENAMED[name]
    return name


def make_engine(name, system, stop, step, master="gauss-seidel", log_path=None,
                echo=sys.stderr, native=True):
    """The engine `name` for `system`, from 0 to `stop` in steps of `step` [s].

    Parameters
    ----------
    name : {"master", "reference", "libcosim", "ecos"}
    system : harness.core.system.System
    stop, step : float
        Stop time and communication step [s].
    master : {"gauss-seidel", "jacobi"}
        The coupling of our master (the others have their own).
    log_path : str or pathlib.Path, optional
        Where the ecos engine writes ecos's log.
    echo : file or None
        Where our master prints the FMUs' warnings and errors as they come.
    native : bool
        Let our master's repeating iterations run in C.

    Raises
    ------
    harness.core.errors.CosimError
        For an unknown engine, a bad time grid or a system the engine cannot run.
    """
    from harness.core.errors import CosimError

    name = canonical_engine(name)
    if name == "master":
        from harness.engines.master import MasterEngine
        return MasterEngine(system, stop, step, master, echo=echo, native=native)
    if name == "libcosim":
        from harness.engines.libcosim import LibcosimEngine
        return LibcosimEngine(system, stop, step)
    if name == "ecos":
        from harness.engines.ecos import EcosEngine
        return EcosEngine(system, stop, step, log_path)
    if name == "reference":
        from harness.engines.reference import ReferenceEngine
        return ReferenceEngine(system, stop, step)
    raise CosimError(f"unknown engine {name!r}; choose from {', '.join(ENGINES)}")
