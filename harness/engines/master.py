"""The master engine: our Jacobi and Gauss-Seidel masters (harness/core/algorithm.py) on fmpy's
FMI API, behind the engine interface.

The project's controller FMUs declare the parameter ``input_sample_lead``: when the x set
before ``doStep(t, h)`` was measured (0: at t, the FMI convention; 1: at t + h).  A
Gauss-Seidel master that steps all of a controller's sources before it passes it the values
at t + h, which the FMU cannot tell from the calls; this engine sets the parameter from the
stepping order (docs/fmi-notes.md), and a setting of the user's overrides it.
"""
import sys

from harness.core.experiment import steps_for
from harness.core.algorithm import Master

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
    name = "master"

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

