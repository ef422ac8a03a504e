"""t3nwr.frames: the heading wrap, the error in the reference's frame and the chained-form
coordinates, against the unicycle's kinematics, rigid motions of the world and full turns."""
import math

import numpy as np
import pytest

from t3nwr.frames import (chained_coordinates, reference_frame_error, reference_frame_errors,
                          wrap, wrap_angles)

# (pose, frame): poses at heading errors of either sign up to 1.3 rad, frames anywhere
CASES = [((0.4, -0.3, 0.2), (0.0, 0.0, 0.0)),
         ((2.0, 1.0, 2.9), (1.5, 1.2, 2.4)),
         ((-3.0, 4.0, -2.8), (-2.0, 3.5, 2.9)),          # across the wrap at +-pi
         ((10.0, -7.0, 1.3 + 0.5), (9.0, -8.0, 0.5)),
         ((0.0, 0.0, -1.0 - 1.3), (0.3, -0.1, -1.0))]
CASE_IDS = ["origin", "turned-frame", "across-wrap", "psi-1.3", "psi--1.3"]


def unicycle(pose, v, omega, t):
    """The unicycle's pose after t [s] at a constant twist (the closed-form solution)."""
    x, y, th = pose
    if omega == 0:
        return x + v * t * math.cos(th), y + v * t * math.sin(th), th
    r = v / omega
    return (x + r * (math.sin(th + omega * t) - math.sin(th)),
            y - r * (math.cos(th + omega * t) - math.cos(th)), th + omega * t)


def moved(pose, angle, shift, turns=0):
    """A pose under the rigid motion (rotation by angle, then shift), heading + 2 pi turns."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, th = pose
    return (shift[0] + c * x - s * y, shift[1] + s * x + c * y, th + angle + 2 * math.pi * turns)


# --- wrap ---------------------------------------------------------------------------------
@pytest.mark.parametrize("angle", [math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 5 * math.pi],
                         ids=["pi", "-pi", "3pi", "-3pi", "5pi"])
def test_wrap_of_an_odd_multiple_of_pi_is_plus_pi(angle):
    """The half-turn is always +pi: the interval (-pi, pi] excludes -pi."""
    assert wrap(angle) == math.pi


def test_wrap_is_in_its_interval_and_differs_by_whole_turns():
    """For angles of every size, wrap(a) is in (-pi, pi] and a - wrap(a) is k 2 pi."""
    rng = np.random.default_rng(7)
    angles = np.concatenate([rng.uniform(-50, 50, 500), [0.0, -0.0, 1e-300, -1e-300,
                                                         math.pi - 1e-15, -math.pi + 1e-15]])
    for a in angles.tolist():
        w = wrap(a)
        assert -math.pi < w <= math.pi
        turns = (a - w) / (2 * math.pi)
        assert turns == pytest.approx(round(turns), abs=1e-12)
    assert wrap(-math.pi + 1e-12) == -math.pi + 1e-12       # just inside stays as it is
    assert wrap(0.3) == 0.3


# --- reference_frame_error ----------------------------------------------------------------
def test_the_error_at_the_reference_is_zero_and_opposite_is_plus_pi():
    assert reference_frame_error((1.0, 2.0, 0.4), (1.0, 2.0, 0.4 + 4 * math.pi)) == \
        pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    # facing exactly backwards (-pi/2 - pi/2 = -pi in floats): the heading error is +pi
    assert reference_frame_error((0.0, 0.0, -math.pi / 2), (0.0, 0.0, math.pi / 2))[2] == \
        math.pi


@pytest.mark.parametrize("pose, frame", CASES, ids=CASE_IDS)
def test_the_error_seen_from_the_other_side_is_rotated_and_negated(pose, frame):
    """e' = -R(-e_theta) e and e_theta' = -e_theta: the reference seen from the robot."""
    e_along, e_cross, e_theta = reference_frame_error(pose, frame)
    back = reference_frame_error(frame, pose)
    c, s = math.cos(e_theta), math.sin(e_theta)
    assert back == pytest.approx((-(c * e_along + s * e_cross), -(-s * e_along + c * e_cross),
                                  -e_theta), abs=1e-12)
    # the distance is the same either way
    assert math.hypot(*back[:2]) == pytest.approx(math.dist(pose[:2], frame[:2]), rel=1e-12)


# --- chained_coordinates ------------------------------------------------------------------
@pytest.mark.parametrize("pose, frame", CASES, ids=CASE_IDS)
def test_chained_coordinates_are_the_pose_in_the_frame(pose, frame):
    """z = (X, tan psi, Y) with (X, Y, psi) the pose in the frame."""
    z, psi = chained_coordinates(pose, frame)
    big_x, big_y, e_theta = reference_frame_error(pose, frame)
    assert psi == e_theta
    assert z == pytest.approx((big_x, math.tan(psi), big_y), rel=1e-15, abs=1e-15)


@pytest.mark.parametrize("v, omega", [(0.7, 0.0), (0.5, 1.3), (-0.4, -2.0), (0.0, 0.8)],
                         ids=["straight", "left", "back-right", "in-place"])
@pytest.mark.parametrize("pose, frame", CASES, ids=CASE_IDS)
def test_chained_coordinates_follow_the_chained_ode(pose, frame, v, omega):
    """Along the unicycle x' = v cos th, y' = v sin th, th' = omega, the central difference
    of z is z1' = u1, z2' = u2, z3' = z2 u1 with u1 = v cos psi, u2 = omega / cos(psi)^2.

    Step 1e-5 s: truncation (h^2 / 6) |z'''| <= 1e-9 for |psi| <= 1.3, rounding eps |z| / h
    about 1e-9; so 1e-7 relative to the rate's size.
    """
    h = 1e-5
    (z, psi) = chained_coordinates(pose, frame)
    ahead = chained_coordinates(unicycle(pose, v, omega, h), frame)[0]
    back = chained_coordinates(unicycle(pose, v, omega, -h), frame)[0]
    rate = [(a - b) / (2 * h) for a, b in zip(ahead, back, strict=True)]
    u1, u2 = v * math.cos(psi), omega / math.cos(psi) ** 2
    expected = (u1, u2, z[1] * u1)
    scale = 1.0 + max(abs(e) for e in expected)
    assert rate == pytest.approx(expected, rel=0, abs=1e-7 * scale)


@pytest.mark.parametrize("frame", [f for _, f in CASES], ids=CASE_IDS)
def test_the_frame_itself_is_the_origin(frame):
    z, psi = chained_coordinates(frame, frame)
    assert z == (0.0, 0.0, 0.0) and psi == 0.0


@pytest.mark.parametrize("angle, shift", [(0.0, (3.0, -4.0)), (1.1, (0.0, 0.0)),
                                          (-2.7, (-25.0, 40.0)), (math.pi, (1e3, 1e3))],
                         ids=["shift", "turn", "both", "half-turn-far"])
@pytest.mark.parametrize("pose, frame", CASES, ids=CASE_IDS)
def test_a_rigid_motion_of_pose_and_frame_together_leaves_z(pose, frame, angle, shift):
    z, psi = chained_coordinates(pose, frame)
    z_moved, psi_moved = chained_coordinates(moved(pose, angle, shift), moved(frame, angle, shift))
    assert z_moved == pytest.approx(z, rel=1e-9, abs=1e-9)
    assert psi_moved == pytest.approx(psi, abs=1e-12)


@pytest.mark.parametrize("pose_turns, frame_turns", [(1, 0), (0, -1), (3, -5), (-7, 7)])
@pytest.mark.parametrize("pose, frame", CASES, ids=CASE_IDS)
def test_whole_turns_of_either_heading_leave_z(pose, frame, pose_turns, frame_turns):
    z, psi = chained_coordinates(pose, frame)
    turned = chained_coordinates(moved(pose, 0.0, (0.0, 0.0), pose_turns),
                                 moved(frame, 0.0, (0.0, 0.0), frame_turns))
    assert turned[0] == pytest.approx(z, rel=1e-12, abs=1e-12)
    assert turned[1] == pytest.approx(psi, abs=1e-12)


def test_the_elementwise_errors_are_the_scalar_ones_row_by_row():
    rng = np.random.default_rng(7)
    pose = [rng.uniform(-5, 5, 200), rng.uniform(-5, 5, 200), rng.uniform(-20, 20, 200)]
    ref = [rng.uniform(-5, 5, 200), rng.uniform(-5, 5, 200), rng.uniform(-20, 20, 200)]
    pose[2][:3] = ref[2][:3] + np.array([math.pi, -math.pi, 3 * math.pi])    # the wrap's edge
    rows = np.array([reference_frame_error(p, r) for p, r in zip(zip(*pose), zip(*ref))])
    np.testing.assert_allclose(np.stack(reference_frame_errors(pose, ref), axis=1), rows,
                               rtol=0, atol=1e-12)
    assert np.array_equal(wrap_angles([-math.pi, math.pi, 0.0]), [math.pi, math.pi, 0.0])
