"""harness/studies/robot_figures.py: a wheeled robot's PNG plots and an animated GIF, from
small synthetic results.csv files (its errors and metrics: tests/core/test_metrics.py).

The reference runs on a circle of radius 2, x_r = 2 cos(0.25 t), y_r = 2 sin(0.25 t),
theta_r = pi/2 + 0.25 t (unwrapped: it passes pi at t = 2 pi), and the robot is put at a
known offset (along, across, heading) in the reference's frame, its heading wrapped to
(-pi, pi].
"""
import csv
import math

import pytest
from PIL import Image

from harness.core.system import RobotView
from harness.studies.robot_figures import animate_robot, plot_robot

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
