"""What the project measures of a run, defined once, as pure functions of a result: the true
tracking error's RMSE, the late window and the largest error in it, whether a run tracks, and
a wheeled robot's errors in the reference's frame and its peak commands.  The command line,
every study, the bench and the tests take their figures from here.

A result is a ``harness.core.result.Result`` (what ``harness.run`` returns); the functions
read only its ``time`` and ``columns``, the system's ``tracking`` or ``robot`` view, and its
stop time, so a ``t3nwr.simulate`` result serves too, with ``tracking`` given
(SIMULATE_TRACKING; its stop is its last row's time unless ``stop`` is given).

    summary = tracking_summary(result, bound=0.2)   # {"rmse": {...}, "late_max_abs_e": ...}
"""
import math

import numpy as np

from t3nwr.frames import reference_frame_errors

from harness.core.tracking import Tracked, measured_errors, true_errors

T_LATE = 10.0       # s: "after the transient" in every table of the project
# the columns of t3nwr.simulate's Result: the plant state and the controller's reference
SIMULATE_TRACKING = (Tracked("x1e", "x1", "x1d", "e1"), Tracked("x2e", "x2", "x2d", "e2"),
                     Tracked("x3e", "x3", "x3d", "e3"))


def rmse(errors):
    """Root mean square of each column of `errors` (rows, k): inf, not an exception, when it
    overflows; NaN for no rows."""
    errors = np.asarray(errors, float)
    if len(errors) == 0:
        return np.full(errors.shape[1:], math.nan)
    with np.errstate(over="ignore"):
        return np.sqrt(np.mean(np.square(errors), axis=0))


def late_start(stop):
    """The time the late window starts [s]: T_LATE, or stop / 2 in runs shorter than 2 T_LATE
    (so that a short run has a late half)."""
    return min(T_LATE, stop / 2)


def late_window(time, stop):
    """The rows of `time` in the late window of a run to `stop` [s] (a boolean mask)."""
    return np.asarray(time) >= late_start(stop)


def _stop_of(result, stop):
    if stop is not None:
        return stop
    start = getattr(result, "start", None)
    return start.stop if start is not None else float(result.time[-1])


def _tracking_of(result, tracking):
    return result.system.tracking if tracking is None else tracking


def tracking_errors(result, tracking=None):
    """The true tracking errors, actual minus reference, shape (rows, len(tracking));
    tracking defaults to the system's."""
    return true_errors(result.columns, _tracking_of(result, tracking))


def tracking_rmse(result, tracking=None):
    """{error: RMSE} of the true tracking errors over every row (NaN without rows)."""
    tracking = _tracking_of(result, tracking)
    if not tracking:
        return {}
    values = rmse(tracking_errors(result, tracking))
    return {t.error: float(v) for t, v in zip(tracking, values)}


def measured_rmse(result, tracking=None):
    """{error: RMSE} of the controller's measured errors, for the tracked quantities that
    name one."""
    tracking = _tracking_of(result, tracking)
    measured = measured_errors(result.columns, tracking)
    if measured is None:
        return {}
    names = [t.error for t in tracking if t.measured]
    return {name: float(v) for name, v in zip(names, rmse(measured))}


def late_max_abs_error(errors, time, stop):
    """The largest |e| of any column of `errors` in the late window (NaN when the run ended
    before it)."""
    window = late_window(time, stop)
    with np.errstate(invalid="ignore"):
        return float(np.abs(errors[window]).max()) if window.any() else math.nan


def tracking_summary(result, bound=None, tracking=None, stop=None):
    """The figures of a run's tracking.

    Parameters
    ----------
    result : harness.core.result.Result or t3nwr.simulate.Result
    bound : float, optional
        The late error a run that tracks stays below.
    tracking : sequence of Tracked, optional
        Default: the system's.
    stop : float, optional
        The run's stop time [s], which sets the late window; default: the result's.

    Returns
    -------
    dict
        ``rmse`` ({error: RMSE}), ``late_max_abs_e`` (the largest |e| of any tracked
        quantity in the late window, NaN if the run ended before it) and, with `bound`,
        ``tracks``.
    """
    tracking = _tracking_of(result, tracking)
    e = tracking_errors(result, tracking)
    summary = {"rmse": dict(zip((t.error for t in tracking), rmse(e).tolist())),
               "late_max_abs_e": late_max_abs_error(e, result.time, _stop_of(result, stop))}
    if bound is not None:
        summary["tracks"] = bool(summary["late_max_abs_e"] < bound)
    return summary


def simulate_summary(result):
    """The figures of a ``t3nwr.simulate`` result, with how it ended: ``ok``, ``ended``,
    ``rmse`` and ``late_max_abs_e`` (:func:`tracking_summary` of SIMULATE_TRACKING; the late
    error NaN for a run that diverged)."""
    summary = tracking_summary(result, tracking=SIMULATE_TRACKING)
    if not result.ok:
        summary["late_max_abs_e"] = math.nan
    return {"ok": result.ok, "ended": result.message, **summary}


def _column(columns, name):
    try:
        return np.asarray(columns[name], float)
    except KeyError:
        raise KeyError(f"no column {name!r} in the results; they are {sorted(columns)}") from None


def robot_errors(columns, robot):
    """A wheeled robot's tracking error in the reference's frame, at every row.

    With dx = x - x_r, dy = y - y_r, c = cos(theta_r), s = sin(theta_r):
    ``e_along = c dx + s dy``, ``e_cross = -s dx + c dy``, ``e_theta = wrap(theta -
    theta_r)`` to (-pi, pi] (t3nwr.frames).

    Parameters
    ----------
    columns : mapping of str to numpy.ndarray
        The run's columns by name.
    robot : harness.core.system.RobotView
        Which columns hold the pose and the reference.

    Returns
    -------
    dict of str to numpy.ndarray
        ``e_along``, ``e_cross`` [m], ``e_theta`` [rad] and ``position`` [m], hypot(e_along,
        e_cross).
    """
    e_along, e_cross, e_theta = reference_frame_errors(
        [_column(columns, n) for n in robot.pose], [_column(columns, n) for n in robot.reference])
    return {"e_along": e_along, "e_cross": e_cross, "e_theta": e_theta,
            "position": np.hypot(e_along, e_cross)}


def _max_abs(a):
    return float(np.max(np.abs(a))) if a.size else None


def _rms(a):
    return float(rmse(a)) if a.size else None


def robot_metrics(result, robot=None, stop=None):
    """A robot's late tracking error, its RMS error and its peak commands.

    Parameters
    ----------
    result : harness.core.result.Result
    robot : harness.core.system.RobotView, optional
        Default: the system's robot view.
    stop : float, optional
        The run's stop time [s] (the late window); default: the result's.

    Returns
    -------
    dict
        Plain floats: ``late_max_position_error`` [m] and ``late_max_heading_error`` [rad]
        (the largest position error and |e_theta| of the late rows; None if no row is
        late), ``rmse_position`` [m] and ``rmse_heading`` [rad] over the whole run,
        ``peak_v`` [m/s] and ``peak_omega`` [rad/s] (the largest |v| and |omega|; None, as
        are the RMS errors, for a run without rows) and ``t_late`` [s].
    """
    robot = robot or result.system.robot
    stop = _stop_of(result, stop)
    err = robot_errors(result.columns, robot)
    late = late_window(result.time, stop)
    v, omega = (_column(result.columns, n) for n in robot.command)
    return {
        "late_max_position_error": _max_abs(err["position"][late]),
        "late_max_heading_error": _max_abs(err["e_theta"][late]),
        "rmse_position": _rms(err["position"]),
        "rmse_heading": _rms(err["e_theta"]),
        "peak_v": _max_abs(v),
        "peak_omega": _max_abs(omega),
        "t_late": float(late_start(stop)),
    }


def run_metrics(result):
    """Everything metrics.json says of a run's figures: ``rmse``, ``tracking`` (which columns
    each error is made of), ``rmse_measured`` (when the tracking names measured errors),
    ``robot`` (a robot's system), ``rows``, ``last_time``, ``steps``."""
    system = result.system
    out = {"rmse": tracking_rmse(result),
           "tracking": {t.error: t.describe() for t in system.tracking}}
    measured = measured_rmse(result)
    if measured:
        out["rmse_measured"] = measured
    if system.robot is not None:
        out["robot"] = robot_metrics(result) if result.rows else None
    out.update(rows=result.rows, last_time=result.last_time, steps=result.steps)
    return out
