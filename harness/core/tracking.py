"""The one definition of tracking error in the harness.

The tracking error of a tracked quantity is its actual value minus its reference, both
recorded at the same communication point: ``e = actual - reference`` (for the paper's loop,
``plant.x1 - controller.x1d``).  A system file names the columns (harness/core/system.py);
every engine, the result files and every study take the error from here.  A controller's
own error outputs (``controller.e1``) are what it *measures*; they differ from the true error
when a sensor adds noise, or when an engine records them before the new inputs are set, and
are reported beside it, under their own name (docs/interface.md, "Result files").
"""
from dataclasses import dataclass
import numpy as np


@dataclass(frozen=True)
class Tracked:
    """One tracked quantity of a system.

    Parameters
    ----------
    error : str
        The name of its error in tables and metrics.json, e.g. ``"x1e"``.
    actual : str
        The column of the actual value, ``fmu.variable`` (e.g. ``"plant.x1"``).
    reference : str
        The column of the reference it tracks (e.g. ``"controller.x1d"``).
    measured : str or None
        The column of the controller's own measured error, when it has one (e.g.
        ``"controller.e1"``).
    """
    error: str
    actual: str
    reference: str
    measured: str | None = None

    def describe(self):
        """What metrics.json says of it: {"actual": ..., "reference": ..., "measured": ...}."""
        out = {"actual": self.actual, "reference": self.reference}
        if self.measured:
            out["measured"] = self.measured
        return out


def true_errors(columns, tracking):
    """The true errors, one column per tracked quantity.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        Recorded columns by name.
    tracking : sequence of Tracked

    Returns
    -------
    numpy.ndarray, shape (rows, len(tracking))
        ``columns[actual] - columns[reference]`` for each tracked quantity.
    """
    return np.stack([np.asarray(columns[t.actual]) - np.asarray(columns[t.reference])
                     for t in tracking], axis=1)


def measured_errors(columns, tracking):
    """The controller's measured errors, one column per tracked quantity that names one
    (shape (rows, k)); None when none does."""
    named = [t.measured for t in tracking if t.measured]
    if not named:
        return None
    return np.stack([np.asarray(columns[name]) for name in named], axis=1)


def missing_columns(columns, tracking):
    """The columns the tracking needs that `columns` (names) lacks, in order."""
    have = set(columns)
    need = [name for t in tracking for name in (t.actual, t.reference, t.measured) if name]
    return [name for name in need if name not in have]
