"""The one error type of the harness."""


class CosimError(Exception):
    """A failure the user can act on.

    Its message names what failed: the FMU, the FMI call or variable, and the simulated time
    where there is one.  Every part of the harness raises it for bad input and failed runs,
    and the command line prints it without a traceback.
    """
