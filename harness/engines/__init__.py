"""The engines that run a system: one interface, whatever runs the FMUs.

    engine = make_engine("fmpy", system, stop=20.0, step=1e-3, master="gauss-seidel")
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

Engines: ``fmpy`` (our Jacobi and Gauss-Seidel masters, harness/engines/master.py),
``libcosim`` (the Open Simulation Platform's libcosim), ``ecos`` (the native ecos program of
ecospy, on an SSP), ``reference`` (the same mathematics in one process, no FMUs).
"""
ENGINES = ("fmpy", "reference", "libcosim", "ecos")
FMU_ENGINES = ("fmpy", "libcosim", "ecos")      # the engines that run the system's FMUs


def make_engine(name, system, stop, step, master="gauss-seidel", log_path=None):
    """The engine `name` for `system`, from 0 to `stop` in steps of `step` [s].

    Parameters
    ----------
    name : {"fmpy", "reference", "libcosim", "ecos"}
    system : harness.core.system.System
    stop, step : float
        Stop time and communication step [s].
    master : {"gauss-seidel", "jacobi"}
        The coupling of the fmpy engine (the others have their own).
    log_path : str or pathlib.Path, optional
        Where the ecos engine writes ecos's log.

    Raises
    ------
    harness.core.errors.CosimError
        For an unknown engine, a bad time grid or a system the engine cannot run.
    """
    from harness.core.errors import CosimError

    if name == "fmpy":
        from harness.engines.master import MasterEngine
        return MasterEngine(system, stop, step, master)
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
