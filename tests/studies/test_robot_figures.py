"""harness/studies/robot_figures.py: a wheeled robot's errors in the reference's frame, its
late metrics, PNG plots and an animated GIF, from small synthetic results.csv files.

The reference runs on a circle of radius 2, x_r = 2 cos(0.25 t), y_r = 2 sin(0.25 t),
theta_r = pi/2 + 0.25 t (unwrapped: it passes pi at t = 2 pi), and the robot is put at a
known offset (along, across, heading) in the reference's frame, its heading wrapped to
(-pi, pi].
"""
import csv
import json
import math

import numpy as np
import pytest
from PIL import Image

from harness.studies.figures import read_results
from harness.core.system import RobotView
from harness.studies.robot_figures import (
    animate_robot,
    late_robot_metrics,
    plot_robot,
    robot_errors,
)

ROBOT = RobotView(pose=("plant.x", "plant.y", "plant.theta"),
                  reference=("trajectory.x_ref", "trajectory.y_ref", "trajectory.theta_ref"),
                  command=("controller.v", "controller.omega"),
                  wheel_speeds=("plant.wheel_speed_right", "plant.wheel_speed_left"))
BARE = RobotView(ROBOT.pose, ROBOT.reference, ROBOT.command)  # no wheel speeds
HEADER = (["time"] + list(ROBOT.pose) + list(ROBOT.reference) + list(ROBOT.command)
          + list(ROBOT.wheel_speeds))
RADIUS = 2.0


def times(t_end, dt):
    """0, dt, ..., t_end, each written exactly as it reads (10.0, not 10.000000000000002)."""
    return [round(k * dt, 9) for k in range(round(t_end / dt) + 1)]


def write_run(path, t, offset, v=None, omega=None):
    """A results.csv of the robot at offset(t) = (along, across, heading) from the reference."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(HEADER)
        for k, tk in enumerate(t):
            a, b, h = offset(tk)
            x_r, y_r = RADIUS * math.cos(0.25 * tk), RADIUS * math.sin(0.25 * tk)
            theta_r = math.pi / 2 + 0.25 * tk
            c, s = math.cos(theta_r), math.sin(theta_r)
            theta = math.remainder(theta_r + h, 2 * math.pi)  # wrapped, as odometry gives it
            vk = 0.5 if v is None else v[k]
            wk = 0.25 if omega is None else omega[k]
            row = [tk, x_r + c * a - s * b, y_r + s * a + c * b, theta, x_r, y_r, theta_r,
                   vk, wk, (vk + 0.1 * wk) / 0.05, (vk - 0.1 * wk) / 0.05]
            w.writerow([repr(float(value)) for value in row])
    return path


def constant(tk):
    return 0.1, -0.05, 0.02


def decaying(tk):
    return 0.1 * math.exp(-tk), -0.05 * math.exp(-tk), 0.02 * math.exp(-tk)


def test_the_errors_are_the_offset_in_the_reference_frame_at_every_row(tmp_path):
    d = read_results(write_run(tmp_path / "r.csv", times(12.0, 0.05), constant))
    # the test covers both headings: the reference's unwrapped past pi, the robot's wrapped
    assert d["trajectory.theta_ref"].max() > 4.0
    assert np.all(np.abs(d["plant.theta"]) <= math.pi) and d["plant.theta"].min() < -1.0
    err = robot_errors(d, ROBOT)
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


def test_the_late_metrics_of_a_decaying_offset(tmp_path):
    t = times(12.0, 0.05)
    v = [0.5] * len(t)
    omega = [0.25 + 0.05 * math.sin(tk) for tk in t]
    v[37], omega[101] = -0.8, -0.6  # the peaks are of |command|
    d = read_results(write_run(tmp_path / "r.csv", t, decaying, v, omega))
    m = late_robot_metrics(d["time"], d, ROBOT, t_late=10.0)
    assert list(m) == ["late_max_position_error", "late_max_heading_error", "rmse_position",
                       "rmse_heading", "peak_v", "peak_omega", "t_late"]
    assert all(type(value) is float for value in m.values())
    json.dumps(m)
    # the offset decays, so its late maximum is its value at the first late row, t = 10.0;
    # the error is recovered from coordinates of size <= RADIUS + 0.1, and heading
    # differences of angles <= pi/2 + 3, each to a few ulps of those
    eps = np.finfo(float).eps
    tol_position = 16 * eps * (RADIUS + 0.1)
    tol_heading = 16 * eps * (math.pi / 2 + 3.0)
    assert m["late_max_position_error"] == pytest.approx(
        math.hypot(0.1, 0.05) * math.exp(-10.0), rel=0, abs=tol_position)
    assert m["late_max_heading_error"] == pytest.approx(0.02 * math.exp(-10.0), rel=0,
                                                        abs=tol_heading)
    # far below the value one row earlier (t = 9.95), which a "time > t_late" would miss
    assert m["late_max_position_error"] < math.hypot(0.1, 0.05) * math.exp(-9.96)
    decay = np.exp(-np.array(t))
    assert m["rmse_position"] == pytest.approx(
        math.hypot(0.1, 0.05) * math.sqrt(np.mean(decay ** 2)), rel=1e-9)
    assert m["rmse_heading"] == pytest.approx(0.02 * math.sqrt(np.mean(decay ** 2)), rel=1e-9)
    assert m["peak_v"] == 0.8 and m["peak_omega"] == 0.6 and m["t_late"] == 10.0


def test_no_late_metrics_for_a_run_shorter_than_t_late(tmp_path):
    d = read_results(write_run(tmp_path / "r.csv", times(4.0, 0.05), constant))
    m = late_robot_metrics(d["time"], d, ROBOT)
    assert m["t_late"] == 10.0
    assert m["late_max_position_error"] is None and m["late_max_heading_error"] is None
    assert m["rmse_position"] == pytest.approx(math.hypot(0.1, 0.05), abs=1e-12)
    assert m["rmse_heading"] == pytest.approx(0.02, abs=1e-12)
    json.dumps(m)
    later = late_robot_metrics(d["time"], d, ROBOT, t_late=4.0)  # the last row is late
    assert later["late_max_position_error"] == pytest.approx(math.hypot(0.1, 0.05), abs=1e-12)


@pytest.mark.slow
def test_plot_robot_writes_the_three_figures_with_and_without_wheel_speeds(tmp_path):
    csv_path = write_run(tmp_path / "results.csv", times(12.0, 0.1), decaying)
    written = plot_robot(csv_path, tmp_path / "with", ROBOT, every=3.0, max_wheel_speed=6.0)
    assert [p.name for p in written] == ["path.png", "robot_errors.png", "commands.png"]
    assert all(p.parent == tmp_path / "with" and p.stat().st_size > 10_000 for p in written)
    heights = {p.name: Image.open(p).size[1] for p in written}
    assert heights["robot_errors.png"] == heights["commands.png"]  # three panels each

    bare = plot_robot(csv_path, tmp_path / "bare", BARE)
    assert [p.name for p in bare] == ["path.png", "robot_errors.png", "commands.png"]
    assert all(p.stat().st_size > 10_000 for p in bare)
    # two command panels without the wheel speeds: 2/3 of the height of three
    assert Image.open(bare[2]).size[1] == pytest.approx(heights["commands.png"] * 2 / 3, abs=2)


def test_animate_robot_writes_a_gif_of_at_most_fps_times_duration_frames(tmp_path):
    csv_path = write_run(tmp_path / "results.csv", times(4.0, 0.05), decaying)
    gif = animate_robot(csv_path, tmp_path / "anim" / "robot.gif", ROBOT, fps=5, duration=2.0)
    assert gif == tmp_path / "anim" / "robot.gif" and gif.stat().st_size > 1_000
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.size == (300, 300)
        assert 5 <= im.n_frames <= 5 * 2.0
        assert im.info["duration"] == 200  # ms a frame at 5 fps


@pytest.mark.slow
def test_animate_robot_plays_a_run_in_real_time_up_to_40_s(tmp_path):
    short = animate_robot(write_run(tmp_path / "short.csv", times(4.0, 0.05), constant),
                          tmp_path / "short.gif", BARE, fps=3)
    with Image.open(short) as im:
        assert 1 < im.n_frames <= 3 * 4.0
    # a 100 s run plays in 40 s: 10 frames at 0.25 fps, not 25
    long = animate_robot(write_run(tmp_path / "long.csv", times(100.0, 0.5), constant),
                         tmp_path / "long.gif", BARE, fps=0.25)
    with Image.open(long) as im:
        assert 1 < im.n_frames <= 0.25 * 40.0
