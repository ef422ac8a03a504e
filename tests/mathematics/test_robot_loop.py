"""t3nwr.robot_loop: the sampled closed loop of a controller and the differential-drive robot, its
record, and the offset start pose."""
import math

import numpy as np
import pytest

from t3nwr.diffdrive import DiffDrive
from t3nwr.frames import reference_frame_error, wrap
from t3nwr.kanayama import kanayama_twist
from t3nwr.robot_loop import COLUMNS, KanayamaTracker, offset_pose, simulate_robot
from t3nwr.trajectory import Circle, FigureEight
from t3nwr.unicycle import UnicycleT3

STOP, STEP = 15.0, 0.01
CIRCLE = Circle()


@pytest.fixture(scope="module", params=["kanayama", "t3"])
def loop(request):
    """(controller name, the robot after the run, its RobotRun): 15 s on the circle from the
    robot configs' offset start, 0.3 m ahead, 0.2 m left and 0.2 rad off."""
    controller = KanayamaTracker() if request.param == "kanayama" else UnicycleT3()
    robot = DiffDrive(pose=offset_pose(CIRCLE.state(0.0)))
    return request.param, robot, simulate_robot(controller, robot, CIRCLE, stop=STOP, step=STEP)


@pytest.mark.slow
def test_both_controllers_track_the_circle_from_the_offset_start(loop):
    """From 0.36 m and 0.2 rad off at the start to below 1 % of that from 10 s on."""
    _, _, run = loop
    c = run.columns
    assert (c["e_along"][0], c["e_cross"][0], c["e_theta"][0]) == pytest.approx((0.3, 0.2, 0.2))
    position, heading = run.late_max(10.0)
    assert position < 0.0036 and heading < 0.002
    assert run.late_max(0.0)[0] >= math.hypot(0.3, 0.2) - 1e-12     # the run includes t = 0


@pytest.mark.parametrize("t_late", [0.0, 5.0, 10.0, 12.345, STOP])
@pytest.mark.slow
def test_late_max_is_the_largest_distance_and_heading_error_from_t_late(loop, t_late):
    """Against the world columns: |p - p_ref| and |wrap(theta - theta_ref)| from t_late on."""
    _, _, run = loop
    c = run.columns
    late = [k for k, t in enumerate(run.time.tolist()) if t >= t_late]
    distance = max(math.hypot(c["x"][k] - c["x_ref"][k], c["y"][k] - c["y_ref"][k])
                   for k in late)
    heading = max(abs(wrap(c["theta"][k] - c["theta_ref"][k])) for k in late)
    assert run.late_max(t_late) == pytest.approx((distance, heading), rel=1e-9, abs=1e-15)


@pytest.mark.slow
def test_the_record_has_every_column_at_every_communication_point(loop):
    name, robot, run = loop
    n = round(STOP / STEP) + 1
    assert list(run.columns) == list(COLUMNS)
    assert all(column.shape == (n,) for column in run.columns.values())
    assert run.time == pytest.approx(np.arange(n) * STEP, abs=1e-12)
    assert run.time[0] == 0.0 and run.time[-1] == pytest.approx(STOP)
    assert run.wall_s > 0
    c = run.columns
    # the first pose is the start, the last is where the robot is after the run
    assert (c["x"][0], c["y"][0], c["theta"][0]) == pytest.approx(offset_pose(CIRCLE.state(0.0)))
    assert (c["x"][-1], c["y"][-1], c["theta"][-1]) == pytest.approx(robot.pose(), abs=1e-15)
    for k in range(0, n, 97):
        t = run.time[k]
        ref = CIRCLE.state(t)
        assert (c["x_ref"][k], c["y_ref"][k], c["theta_ref"][k]) == \
            pytest.approx((ref.x, ref.y, ref.theta), abs=1e-12)
        pose = (c["x"][k], c["y"][k], c["theta"][k])
        assert (c["e_along"][k], c["e_cross"][k], c["e_theta"][k]) == \
            pytest.approx(reference_frame_error(pose, (ref.x, ref.y, ref.theta)), abs=1e-15)
        assert -math.pi < c["theta"][k] <= math.pi
        if name == "kanayama":   # the command is the law at the sampled pose and reference
            assert (c["v"][k], c["omega"][k]) == pytest.approx(
                kanayama_twist(pose, (ref.x, ref.y, ref.theta), ref.v, ref.omega), abs=1e-12)
    if name == "t3":            # before its first step the controller commands its start
        assert (c["v"][0], c["omega"][0]) == (0.0, 0.0)


def test_the_robot_moves_with_the_commands_held_over_each_step():
    """A controller that commands a constant twist: the recorded poses are the robot's exact
    circular motion (zero-order hold, DiffDrive's RK4 exact for it)."""

    class Constant:
        def twist(self, t, pose, reference):
            return 0.4, 0.5

        def step(self, t, h, pose, reference, max_step=1e-3):
            pass

    run = simulate_robot(Constant(), DiffDrive(), FigureEight(), stop=2.0, step=0.05)
    t = run.time
    assert run.columns["x"] == pytest.approx(0.8 * np.sin(0.5 * t), abs=1e-9)
    assert run.columns["y"] == pytest.approx(0.8 * (1 - np.cos(0.5 * t)), abs=1e-9)
    assert run.columns["theta"] == pytest.approx(0.5 * t, abs=1e-9)
    assert t.size == 41


@pytest.mark.parametrize("along, left, heading", [(0.3, 0.2, 0.2), (-1.0, 0.5, -2.0),
                                                  (0.0, -0.7, 4.0), (2.0, 0.0, 0.0)])
@pytest.mark.parametrize("t", [0.0, 3.3, 17.0])
def test_offset_pose_is_along_ahead_and_left_to_the_left(t, along, left, heading):
    """Its error in the reference's frame is (along, left, heading wrapped)."""
    ref = FigureEight().state(t)
    pose = offset_pose(ref, along, left, heading)
    assert reference_frame_error(pose, (ref.x, ref.y, ref.theta)) == \
        pytest.approx((along, left, wrap(heading)), abs=1e-12)


def test_offset_pose_defaults_are_the_robot_configs_start():
    ref = CIRCLE.state(0.0)          # at (2, 0) heading up: ahead is +y, left is -x
    assert offset_pose(ref) == pytest.approx((2.0 - 0.2, 0.3, math.pi / 2 + 0.2), abs=1e-12)


def test_a_stop_that_is_not_a_whole_number_of_steps_is_refused():
    circle = Circle()
    with pytest.raises(ValueError, match="whole number"):
        simulate_robot(KanayamaTracker(), DiffDrive(pose=offset_pose(circle.state(0.0))),
                       circle, stop=0.105, step=0.01)
