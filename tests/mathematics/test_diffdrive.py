"""t3nwr.diffdrive: the differential-drive robot against closed-form motions."""
import math

import pytest

from t3nwr.diffdrive import DiffDrive, DiffDriveParams


def drive(robot, v, omega, seconds, h=0.01, t0=0.0):
    for k in range(int(round(seconds / h))):
        robot.step(t0 + k * h, h, v, omega)
    return robot


def test_straight_and_circular_motion_are_exact():
    straight = drive(DiffDrive(pose=(1.0, -2.0, 0.0)), 0.8, 0.0, 2.5)
    assert straight.pose() == pytest.approx((3.0, -2.0, 0.0), abs=1e-12)
    t = 7.0
    turning = drive(DiffDrive(), 0.5, 0.25, t)     # radius 2 about (0, 2)
    x, y, theta = turning.pose()
    assert (x, y) == pytest.approx((2 * math.sin(0.25 * t), 2 * (1 - math.cos(0.25 * t))),
                                   abs=1e-9)
    assert theta == pytest.approx(0.25 * t)
    assert turning.twist() == pytest.approx((0.5, 0.25))


def test_heading_is_wrapped_while_the_state_keeps_turning():
    turned = round(4 * math.pi + 1.0, 3)                  # two turns and about 1 rad
    robot = drive(DiffDrive(), 0.0, 1.0, turned, h=0.001)
    assert robot.state[2] == pytest.approx(turned, abs=1e-9)
    assert robot.pose()[2] == pytest.approx(turned - 4 * math.pi, abs=1e-9)
    assert -math.pi < DiffDrive(pose=(0, 0, 3 * math.pi)).pose()[2] <= math.pi


def test_each_wheel_saturates_on_its_own():
    p = DiffDriveParams(max_wheel_speed=40.0)               # 2 m/s at the rim
    fast = DiffDrive(p)
    assert fast.wheel_commands(10.0, 0.0) == (40.0, 40.0)
    assert drive(fast, 10.0, 0.0, 1.0).twist() == pytest.approx((2.0, 0.0))
    # a turn on the spot asks 0.15 omega / 0.05 = 3 omega of each wheel
    assert DiffDrive(p).wheel_commands(0.0, 20.0) == (40.0, -40.0)
    # forward and turning: only the outer wheel is clipped, the robot turns less than asked
    w_right, w_left = DiffDrive(p).wheel_commands(1.9, 2.0)
    assert (w_right, w_left) == pytest.approx((40.0, 32.0))


def test_slip_scales_the_ground_speed():
    robot = drive(DiffDrive(DiffDriveParams(slip=0.05)), 1.0, 0.5, 1.0)
    assert robot.twist() == pytest.approx((0.95, 0.475))


def test_motor_lag_is_first_order():
    robot = DiffDrive(DiffDriveParams(motor_time_constant=0.05))
    drive(robot, 1.0, 0.0, 0.05, h=0.001)
    assert robot.twist()[0] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-6)
    drive(robot, 1.0, 0.0, 1.0, h=0.001, t0=0.05)
    assert robot.twist()[0] == pytest.approx(1.0, abs=1e-6)


def test_skid_moves_the_robot_sideways():
    p = DiffDriveParams(skid_amplitude=0.02, skid_frequency=2.0)
    t = 1.3
    robot = drive(DiffDrive(p, pose=(0.0, 0.0, math.pi / 2)), 0.0, 0.0, t, h=0.001)
    lateral = 0.02 * (1 - math.cos(2.0 * t)) / 2.0          # the integral of A sin(w t)
    assert robot.pose()[:2] == pytest.approx((-lateral, 0.0), abs=1e-12)   # left of heading


@pytest.mark.parametrize("bad, name", [(dict(wheel_radius=0.0), "wheel_radius"),
                                       (dict(slip=1.0), "slip"),
                                       (dict(motor_time_constant=-0.1), "motor_time_constant"),
                                       (dict(track_width=math.nan), "track_width")])
def test_a_bad_parameter_is_refused_by_name(bad, name):
    with pytest.raises(ValueError, match=name):
        DiffDriveParams(**bad)
