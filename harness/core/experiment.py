"""The time grid of a fixed-step co-simulation."""
import math

from harness.core.errors import CosimError


def steps_for(stop, step):
    """The number of communication steps from 0 to `stop`.

    Parameters
    ----------
    stop : float
        Stop time [s].
    step : float
        Communication step [s].

    Returns
    -------
    int
        n with n * step == stop (to a relative 1e-9).

    Raises
    ------
    CosimError
        If `stop` is not a whole, positive number of steps.
    """
    n = int(round(stop / step))
    if n < 1 or not math.isclose(n * step, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise CosimError(f"stop {stop} s is not a whole number of steps of {step} s")
    return n
