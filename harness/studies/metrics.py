"""What the studies measure of a run, defined once: the true tracking error of the system's
tracked variables (harness/core/tracking.py), its RMSE, the largest error after the transient,
and whether the run tracks.

    errors, summary = tracking_summary(t, columns, tracking, stop, bound)
"""
import numpy as np

from harness.core.tracking import Tracked, rmse, true_errors

T_LATE = 10.0       # s: "after the transient" in every table of the project
# the columns of t3nwr.simulate's Result: the plant state and the controller's reference
SIMULATE_TRACKING = [Tracked(f"x{i}e", f"x{i}", f"x{i}d", f"e{i}") for i in (1, 2, 3)]


def late(t, stop=None):
    """The rows from T_LATE on (from stop / 2 in runs shorter than 2 T_LATE)."""
    start = T_LATE if stop is None else min(T_LATE, stop / 2)
    return np.asarray(t) >= start


def tracking_summary(t, columns, tracking, stop=None, bound=None):
    """The true errors of a run and their figures.

    Parameters
    ----------
    t : numpy.ndarray
        Time of each row [s].
    columns : dict of str to numpy.ndarray
    tracking : sequence of Tracked
    stop : float, optional
        The run's stop time [s] (sets the late window, `late`).
    bound : float, optional
        The late error a run that tracks stays below.

    Returns
    -------
    errors : numpy.ndarray, shape (rows, len(tracking))
    summary : dict
        ``rmse`` ({error: RMSE}), ``late_max_abs_e`` (the largest |e| of any tracked
        quantity in the late window, NaN if the run ended before it) and, with `bound`,
        ``tracks``.
    """
    e = true_errors(columns, tracking)
    window = late(t, stop)
    with np.errstate(invalid="ignore"):
        late_max = float(np.abs(e[window]).max()) if window.any() else float("nan")
    summary = {"rmse": dict(zip((x.error for x in tracking), rmse(e).tolist())),
               "late_max_abs_e": late_max}
    if bound is not None:
        summary["tracks"] = bool(late_max < bound)
    return e, summary


def result_summary(result):
    """The figures of a t3nwr.simulate Result, with how it ended: {ok, ended, rmse,
    late_max_abs_e}."""
    _, summary = tracking_summary(result.time, result.columns, SIMULATE_TRACKING)
    if not result.ok:
        summary["late_max_abs_e"] = float("nan")
    return {"ok": result.ok, "ended": result.message, **summary}
