"""harness/core/metrics.py: every figure of a run as a pure function of its Result: the one
late window (from 10 s, or the second half of a run shorter than 20 s), the one RMSE, the
tracking summary and whether a run tracks, a t3nwr.simulate result's summary, and a wheeled
robot's errors in the reference's frame and its late metrics, on synthetic runs whose
figures are known."""
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from harness.core.metrics import (SIMULATE_TRACKING, T_LATE, late_start, late_window,
                                  measured_rmse, rmse, robot_errors, robot_metrics,
                                  run_metrics, simulate_summary, tracking_errors,
                                  tracking_rmse, tracking_summary)
from harness.core.result import Result, RunStart
from harness.core.system import RobotView
from harness.core.tracking import Tracked

TRACKING = [Tracked("ae", "p.a", "c.ad"), Tracked("be", "p.b", "c.bd", "c.e")]


def result_of(time, columns, stop, tracking=(), robot=None, ended="completed"):
    """A Result of a run to `stop` [s] that recorded `columns` at `time`."""
    system = SimpleNamespace(tracking=list(tracking), robot=robot)
    time = np.asarray(time, float)
    start = RunStart(system, "master", "gauss-seidel", tuple(columns), stop,
                     float(time[1] - time[0]) if len(time) > 1 else 1.0, max(len(time) - 1, 0))
    return Result(time, {k: np.asarray(v, float) for k, v in columns.items()}, ended, start)


# --- the late window ------------------------------------------------------------------------
def test_the_late_window_starts_at_10_s_or_halfway_through_a_short_run():
    assert T_LATE == 10.0
    assert late_start(20.0) == 10.0 and late_start(40.0) == 10.0
    assert late_start(12.0) == 6.0 and late_start(6.0) == 3.0 and late_start(19.0) == 9.5
    t = np.arange(0, 21) * 1.0
    assert np.flatnonzero(late_window(t, 20.0))[0] == 10 and late_window(t, 20.0).sum() == 11
    assert np.array_equal(late_window(t, 40.0), late_window(t, 20.0))
    assert np.flatnonzero(late_window(t, 6.0))[0] == 3
    assert late_window([9.999, 10.0], 20.0).tolist() == [False, True]     # from 10 s on


# --- the RMSE ---------------------------------------------------------------------------------
def test_rmse_of_a_known_signal():
    t = np.arange(1000) * 2 * math.pi / 1000                  # whole periods of a sine
    got = rmse(np.stack([3.0 * np.sin(t), np.full_like(t, -2.0)], axis=1))
    assert got[0] == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)
    assert got[1] == 2.0
    assert rmse(np.array([3.0, -4.0, 0.0, 1.0, -2.0])) == pytest.approx(math.sqrt(6.0),
                                                                         rel=1e-15)
    assert rmse(np.array([[1.0, 1e200]]))[1] == math.inf                  # no exception
    assert np.isnan(rmse(np.empty((0, 2)))).all() and rmse(np.empty((0, 2))).shape == (2,)


# --- a tracked run ----------------------------------------------------------------------------
def known(stop=20.0, rows=5):
    """5 rows at t = 0, 5, 10, 15, 20; errors ae = (3, -4, 0, 1, -2), be = (0, 0, .5, -.5, .5);
    the measured error c.e is 99 throughout, which no true figure reads."""
    columns = {"p.a": np.array([3.0, -4.0, 0.0, 1.0, -2.0]) + 7.0, "c.ad": np.full(5, 7.0),
               "p.b": np.array([0.0, 0.0, 0.5, -0.5, 0.5]), "c.bd": np.zeros(5),
               "c.e": np.full(5, 99.0)}
    return result_of(np.arange(5)[:rows] * 5.0, {k: v[:rows] for k, v in columns.items()},
                     stop, TRACKING)


def test_the_tracking_figures_of_a_known_run():
    result = known()
    assert tracking_errors(result)[:, 0].tolist() == [3.0, -4.0, 0.0, 1.0, -2.0]
    summary = tracking_summary(result, bound=2.5)
    assert summary["rmse"] == pytest.approx({"ae": math.sqrt(30.0 / 5),
                                             "be": math.sqrt(0.75 / 5)}, rel=1e-15)
    assert summary["late_max_abs_e"] == 2.0            # t >= 10: |ae| reaches 2, not 4
    assert summary["tracks"] is True
    assert tracking_summary(result, bound=2.0)["tracks"] is False          # below, not at
    assert "tracks" not in tracking_summary(result)
    assert tracking_rmse(result) == summary["rmse"]
    assert measured_rmse(result) == {"be": 99.0}        # the controller's own, apart


def test_a_short_run_has_its_second_half_as_late_window():
    """A run to 8 s counts from 4 s on: the rows at 5 s (|ae| = 4) and later are late."""
    result = known(stop=8.0)
    assert tracking_summary(result)["late_max_abs_e"] == 4.0
    assert tracking_summary(result, stop=20.0)["late_max_abs_e"] == 2.0   # stop given


def test_a_run_that_ended_before_the_late_window_has_no_late_error():
    summary = tracking_summary(known(rows=2), bound=1.0)
    assert math.isnan(summary["late_max_abs_e"]) and summary["tracks"] is False
    assert summary["rmse"]["ae"] == pytest.approx(math.sqrt(12.5))


def test_simulate_summary_of_a_reference_simulation():
    t = np.arange(5) * 5.0
    e1 = np.array([3.0, -4.0, 0.0, 1.0, -2.0])
    columns = {"x1": e1 + 1.0, "x1d": np.ones(5), "x2": np.zeros(5), "x2d": np.zeros(5),
               "x3": np.zeros(5), "x3d": np.zeros(5)}
    got = simulate_summary(SimpleNamespace(time=t, columns=columns, ok=True,
                                           message="completed"))
    assert got["ok"] is True and got["ended"] == "completed"
    assert got["rmse"]["x1e"] == pytest.approx(math.sqrt(30.0 / 5)) and got["rmse"]["x3e"] == 0.0
    assert got["late_max_abs_e"] == 2.0
    failed = simulate_summary(SimpleNamespace(time=t, columns=columns, ok=False,
                                              message="diverged at t = 15 s"))
    assert failed["ok"] is False and math.isnan(failed["late_max_abs_e"])
    assert failed["ended"] == "diverged at t = 15 s"


def test_simulate_tracking_is_state_minus_reference():
    assert [(x.error, x.actual, x.reference, x.measured) for x in SIMULATE_TRACKING] == [
        (f"x{i}e", f"x{i}", f"x{i}d", f"e{i}") for i in (1, 2, 3)]


# --- a wheeled robot ----------------------------------------------------------------------------
# The reference runs on a circle of radius 2, x_r = 2 cos(0.25 t), y_r = 2 sin(0.25 t),
# theta_r = pi/2 + 0.25 t (unwrapped: it passes pi at t = 2 pi), and the robot is put at a
# known offset (along, across, heading) in the reference's frame, its heading wrapped to
# (-pi, pi].
ROBOT = RobotView(pose=("plant.x", "plant.y", "plant.theta"),
                  reference=("trajectory.x_ref", "trajectory.y_ref", "trajectory.theta_ref"),
                  command=("controller.v", "controller.omega"))
RADIUS = 2.0


def circle_run(t_end, dt, offset, v=None, omega=None):
    """The time and columns of the robot at offset(t) = (along, across, heading)."""
    t = np.arange(round(t_end / dt) + 1) * dt
    along, across, heading = (np.array([offset(tk)[i] for tk in t]) for i in range(3))
    x_r, y_r = RADIUS * np.cos(0.25 * t), RADIUS * np.sin(0.25 * t)
    theta_r = math.pi / 2 + 0.25 * t
    c, s = np.cos(theta_r), np.sin(theta_r)
    columns = {"plant.x": x_r + c * along - s * across, "plant.y": y_r + s * along + c * across,
               "plant.theta": np.remainder(theta_r + heading + math.pi, 2 * math.pi) - math.pi,
               "trajectory.x_ref": x_r, "trajectory.y_ref": y_r, "trajectory.theta_ref": theta_r,
               "controller.v": np.full_like(t, 0.5) if v is None else np.asarray(v),
               "controller.omega": np.full_like(t, 0.25) if omega is None else np.asarray(omega)}
    return t, columns


def constant(tk):
    return 0.1, -0.05, 0.02


def decaying(tk):
    return 0.1 * math.exp(-tk), -0.05 * math.exp(-tk), 0.02 * math.exp(-tk)


def test_the_robot_errors_are_the_offset_in_the_reference_frame_at_every_row():
    _, columns = circle_run(12.0, 0.05, constant)
    # both headings are covered: the reference's unwrapped past pi, the robot's wrapped
    assert columns["trajectory.theta_ref"].max() > 4.0 and columns["plant.theta"].min() < -1.0
    err = robot_errors(columns, ROBOT)
    assert set(err) == {"e_along", "e_cross", "e_theta", "position"}
    assert all(err[k].shape == (241,) for k in err)
    np.testing.assert_allclose(err["e_along"], 0.1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(err["e_cross"], -0.05, rtol=0, atol=1e-12)
    np.testing.assert_allclose(err["e_theta"], 0.02, rtol=0, atol=1e-12)
    np.testing.assert_allclose(err["position"], math.hypot(0.1, 0.05), rtol=0, atol=1e-12)


def test_the_heading_error_is_wrapped_to_minus_pi_exclusive_pi_inclusive():
    pi = math.pi
    theta = np.array([0.0, -pi, pi, 0.3, 0.0, 0.0, 1.0])
    theta_r = np.array([pi, 0.0, -pi, 0.3 + 6 * pi, pi - 0.1, -pi + 0.1, 1.0 - 5 * pi / 2])
    zeros = np.zeros_like(theta)
    columns = {"plant.x": zeros, "plant.y": zeros, "plant.theta": theta,
               "trajectory.x_ref": zeros, "trajectory.y_ref": zeros,
               "trajectory.theta_ref": theta_r}
    e_theta = robot_errors(columns, ROBOT)["e_theta"]
    assert e_theta[0] == pi and e_theta[1] == pi  # exactly -pi maps to +pi
    np.testing.assert_allclose(e_theta[2:], [0.0, 0.0, -pi + 0.1, pi - 0.1, pi / 2],
                               rtol=0, atol=1e-12)
    assert np.all((e_theta > -pi) & (e_theta <= pi))


def test_the_robot_metrics_of_a_decaying_offset_over_a_long_run():
    """A 24 s run: late from 10 s, where the decaying offset is largest at the first late
    row; the peaks are of |command|."""
    t, _ = circle_run(24.0, 0.05, decaying)
    v = np.full_like(t, 0.5)
    omega = 0.25 + 0.05 * np.sin(t)
    v[37], omega[101] = -0.8, -0.6
    t, columns = circle_run(24.0, 0.05, decaying, v, omega)
    m = robot_metrics(result_of(t, columns, 24.0, robot=ROBOT))
    assert list(m) == ["late_max_position_error", "late_max_heading_error", "rmse_position",
                       "rmse_heading", "peak_v", "peak_omega", "t_late"]
    assert all(type(value) is float for value in m.values())
    json.dumps(m)
    assert m["t_late"] == 10.0
    eps = np.finfo(float).eps
    assert m["late_max_position_error"] == pytest.approx(
        math.hypot(0.1, 0.05) * math.exp(-10.0), rel=0, abs=16 * eps * (RADIUS + 0.1))
    assert m["late_max_heading_error"] == pytest.approx(
        0.02 * math.exp(-10.0), rel=0, abs=16 * eps * (math.pi / 2 + 6.0))
    # far below the value one row earlier (t = 9.95), which a "time > t_late" would miss
    assert m["late_max_position_error"] < math.hypot(0.1, 0.05) * math.exp(-9.96)
    decay = np.exp(-t)
    assert m["rmse_position"] == pytest.approx(
        math.hypot(0.1, 0.05) * math.sqrt(np.mean(decay ** 2)), rel=1e-9)
    assert m["rmse_heading"] == pytest.approx(0.02 * math.sqrt(np.mean(decay ** 2)), rel=1e-9)
    assert m["peak_v"] == 0.8 and m["peak_omega"] == 0.6


def test_a_short_robot_run_counts_its_second_half_as_late():
    """A 12 s run is late from 6 s on (the late window of every figure), not from 10 s."""
    t, columns = circle_run(12.0, 0.05, decaying)
    m = robot_metrics(result_of(t, columns, 12.0, robot=ROBOT))
    assert m["t_late"] == 6.0
    assert m["late_max_position_error"] == pytest.approx(math.hypot(0.1, 0.05) * math.exp(-6.0),
                                                         rel=1e-9)
    assert robot_metrics(result_of(t, columns, 12.0, robot=ROBOT), stop=40.0)["t_late"] == 10.0


def test_no_late_robot_metrics_for_a_run_that_ended_before_its_late_window():
    """A run to 40 s that ended at 4 s: no late row, the RMS errors over the rows it has."""
    t, columns = circle_run(4.0, 0.05, constant)
    m = robot_metrics(result_of(t, columns, 40.0, robot=ROBOT, ended="error: at t = 4 s"))
    assert m["t_late"] == 10.0
    assert m["late_max_position_error"] is None and m["late_max_heading_error"] is None
    assert m["rmse_position"] == pytest.approx(math.hypot(0.1, 0.05), abs=1e-12)
    assert m["rmse_heading"] == pytest.approx(0.02, abs=1e-12)
    json.dumps(m)


def test_run_metrics_of_a_robot_hold_its_robot_figures():
    t, columns = circle_run(24.0, 0.05, decaying)
    result = result_of(t, columns, 24.0, robot=ROBOT)
    got = run_metrics(result)
    assert got["robot"] == robot_metrics(result) and got["rmse"] == {}
    assert (got["rows"], got["steps"], got["last_time"]) == (481, 480, pytest.approx(24.0))
