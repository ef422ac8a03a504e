"""The fmpy engine: our Jacobi and Gauss-Seidel masters (harness/core/master.py) behind the
engine interface, and `simulate_system`, a whole run in memory.

The project's controller FMUs declare the parameter ``input_sample_lead``: when the x set
before ``doStep(t, h)`` was measured (0: at t, the FMI convention; 1: at t + h).  A
Gauss-Seidel master that steps all of a controller's sources before it passes it the values
at t + h, which the FMU cannot tell from the calls; this engine sets the parameter from the
stepping order (docs/fmi-notes.md), and a setting of the user's overrides it.
"""
import sys

import numpy as np

from harness.core.experiment import steps_for
from harness.core.master import Master

SAMPLE_LEAD = "input_sample_lead"


def sample_leads(master):
    """{(fmu, 'input_sample_lead'): 0.0 or 1.0} for each FMU that declares the parameter and
    has inputs: 1 when all its sources step before it under Gauss-Seidel."""
    return {(name, SAMPLE_LEAD): 1.0 if master.inputs_from_ahead(name) else 0.0
            for name, fmu in master.fmus.items()
            if SAMPLE_LEAD in fmu.vars and master.wiring.by_destination[name]}


class MasterEngine:
    """Our master as an engine (harness/engines/__init__.py has the interface).

    Parameters
    ----------
    system : harness.core.system.System
    stop, step : float
        Stop time and communication step [s].
    algorithm : {"gauss-seidel", "jacobi"}
    echo : file or None
        Where the FMUs' warnings and errors are printed as they come.
    native : bool
        Let the iterations that repeat run in C.
    """
    name = "fmpy"

    def __init__(self, system, stop, step, algorithm="gauss-seidel", echo=sys.stderr,
                 native=True):
        steps_for(stop, step)
        self.stop, self.step, self.algorithm = stop, step, algorithm
        self.master = Master(system, algorithm, echo=echo, native=native)
        self.system = system
        self.columns = self.master.columns
        # the outputs a row cannot hold (String), as every engine leaves them out
        self.not_recorded = self.master.not_recorded
        self.info = {"not_recorded": self.not_recorded} if self.not_recorded else {}

    def initialise(self, settings):
        """The sample leads, the system's parameters, then `settings` ({(fmu, var): value}):
        each overrides the one before."""
        self.master.initialise(self.stop, {**sample_leads(self.master),
                                           **self.system.parameters, **settings})

    def run(self, on_row, progress=None, should_stop=None):
        """Step from 0 to stop (harness/engines/__init__.py); returns wall_s."""
        return self.master.run(self.stop, self.step, on_row, progress, should_stop)

    @property
    def wall_s(self):
        """The stepping loop's wall time of the last run [s]."""
        return self.master.wall_s

    @property
    def interrupted(self):
        """Whether the last run stopped because should_stop said so."""
        return self.master.interrupted

    @property
    def fmus(self):
        """{name: FmuInstance} (their step counts and times after a run)."""
        return self.master.fmus

    def free(self):
        """Free the FMU instances."""
        self.master.free()


def simulate_system(system, algorithm="gauss-seidel", stop=20.0, step=1e-3, settings=None,
                    step_us=None, native=True):
    """Run a system to the end in memory under our master.

    Parameters
    ----------
    system : harness.core.system.System
    algorithm : {"gauss-seidel", "jacobi"}
    stop, step : float
        Stop time and communication step [s].
    settings : dict, optional
        ``{(fmu, variable): value}`` on top of the system's parameters.
    step_us : dict, optional
        Receives each FMU's mean fmi2DoStep time [us].
    native : bool
        Let the iterations that repeat run in C.

    Returns
    -------
    time : numpy.ndarray
    columns : dict of str to numpy.ndarray
        Every output of every FMU, by ``fmu.variable``.
    wall_s : float
        The stepping loop's wall time [s].

    Raises
    ------
    CosimError
        After the FMUs are freed, for a failure of the run.
    """
    n = steps_for(stop, step)
    engine = MasterEngine(system, stop, step, algorithm, echo=None, native=native)
    data = np.full((n + 1, 1 + len(engine.columns)), np.nan)
    rows = [0]

    def keep(t, values):
        data[rows[0], 0], data[rows[0], 1:] = t, values
        rows[0] += 1

    try:
        engine.initialise(settings or {})
        engine.run(keep)
    finally:
        if step_us is not None:
            step_us.update({name: 1e6 * fmu.step_s / max(fmu.steps, 1)
                            for name, fmu in engine.fmus.items()})
        engine.free()
    data = data[:rows[0]]
    return (data[:, 0], {c: data[:, i + 1] for i, c in enumerate(engine.columns)},
            engine.wall_s)
