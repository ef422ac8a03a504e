"""t3nwr.kanayama and t3nwr.angles: the tracking errors, the wrap, and Kanayama et al.'s law
closing the loop on the differential-drive robot and the reference trajectories."""
import math

import pytest

from conftest import slow_except
from t3nwr.frames import wrap
from t3nwr.diffdrive import DiffDrive
from t3nwr.frames import reference_frame_error
from t3nwr.kanayama import KanayamaParams, kanayama_twist
from t3nwr.trajectory import Circle, FigureEight, Lane


def test_wrap_is_to_minus_pi_exclusive_pi_inclusive():
    assert wrap(math.pi) == math.pi and wrap(-math.pi) == math.pi
    assert wrap(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap(4 * math.pi + 0.3) == pytest.approx(0.3)


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5, math.pi])
def test_reference_frame_error_is_along_cross_and_heading(heading):
    ref = (1.0, -2.0, heading)
    c, s = math.cos(heading), math.sin(heading)
    # 0.3 m ahead of the reference, 0.2 m to its left, 0.2 rad to the left of its heading
    pose = (1.0 + 0.3 * c - 0.2 * s, -2.0 + 0.3 * s + 0.2 * c, heading + 0.2)
    assert reference_frame_error(pose, ref) == pytest.approx((0.3, 0.2, 0.2))


def test_heading_error_is_taken_across_the_wrap():
    assert reference_frame_error((0, 0, math.pi - 0.1), (0, 0, -math.pi + 0.1))[2] == \
        pytest.approx(-0.2)


def test_on_the_reference_the_law_is_the_reference_twist():
    assert kanayama_twist((1.0, 2.0, 0.7), (1.0, 2.0, 0.7 + 2 * math.pi), 0.5, -0.3) == \
        pytest.approx((0.5, -0.3))


def test_the_law_turns_toward_a_reference_to_the_left_and_speeds_up_behind_it():
    v, omega = kanayama_twist((0.0, 0.0, 0.0), (0.1, 0.2, 0.0), 0.5, 0.0)
    assert v > 0.5 and omega > 0.0


@pytest.mark.parametrize("trajectory", slow_except([Circle(), FigureEight(), Lane()], Circle()),
                         ids=repr)
def test_kanayama_tracks_every_shape_from_an_offset_start(trajectory):
    """0.3 m ahead, 0.2 m to the left and 0.2 rad off the reference's start; 40 s at 100 Hz,
    the command held over each step."""
    start = trajectory.state(0.0)
    c, s = math.cos(start.theta), math.sin(start.theta)
    robot = DiffDrive(pose=(start.x + 0.3 * c - 0.2 * s, start.y + 0.3 * s + 0.2 * c,
                            start.theta + 0.2))
    h, late = 0.01, 0.0
    for k in range(4000):
        t = k * h
        ref = trajectory.state(t)
        e = reference_frame_error(robot.pose(), (ref.x, ref.y, ref.theta))
        if t >= 10.0:
            late = max(late, math.hypot(e[0], e[1]))
        robot.step(t, h, *kanayama_twist(robot.pose(), (ref.x, ref.y, ref.theta), ref.v,
                                         ref.omega, KanayamaParams()))
    assert late < 0.01


def test_a_bad_gain_is_refused_by_name():
    with pytest.raises(ValueError, match="y_gain"):
        KanayamaParams(y_gain=0.0)
