"""Poses and their errors: one heading wrap, the error in the reference's frame, and the
chained-form coordinates of a pose seen from a frame.

The chained form of unicycle kinematics x' = v cos(theta), y' = v sin(theta),
theta' = omega, in a fixed frame F whose origin and x axis are a pose (x_F, y_F, theta_F):
with (X, Y) the robot's position in F and psi = theta - theta_F its heading there,

    z1 = X,  z2 = tan(psi),  z3 = Y,   u1 = v cos(psi),  u2 = omega / cos(psi)^2,

gives z1' = u1, z2' = u2, z3' = z2 u1: eq. 53 with f = 0.  It holds where |psi| < pi/2, and
so in the frame of the reference's pose (t3nwr.unicycle) it holds while the heading error is
below a right angle.  It puts each error where a robot corrects it: the along-track error
through the speed, the cross-track error through the heading, the heading through the turn
rate; and the gain of the cross-track channel is u1 = v cos(psi), the speed, which vanishes
only where the reference stops.  (The other classical choice, z = (theta, x cos(theta) +
y sin(theta), x sin(theta) - y cos(theta)) with u1 = omega, holds for every heading but corrects
the cross-track error only while the robot turns: its channel gain is the turn rate, zero on
every straight stretch, and a lateral skid needs an along-track offset of v_skid / omega to
be held off.)
"""
import math

import numpy as np


def wrap(angle):
    """An angle wrapped to (-pi, pi] [rad]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def reference_frame_error(pose, reference):
    """The tracking error in the reference robot's frame.

    Parameters
    ----------
    pose, reference : tuple of float
        (x, y, theta) of the robot and of the reference [m, m, rad].

    Returns
    -------
    e_along, e_cross, e_theta : float
        The robot's position relative to the reference, along and to the left of the
        reference's heading [m], and the heading error theta - theta_r wrapped to (-pi, pi].
    """
    dx, dy = pose[0] - reference[0], pose[1] - reference[1]
    c, s = math.cos(reference[2]), math.sin(reference[2])
    return c * dx + s * dy, -s * dx + c * dy, wrap(pose[2] - reference[2])


def wrap_angles(angles):
    """`wrap`, elementwise over an array [rad] (-pi itself maps to +pi)."""
    r = np.remainder(np.asarray(angles, float), 2.0 * math.pi)    # in [0, 2 pi]
    return np.where(r > math.pi, r - 2.0 * math.pi, r)            # exact there (Sterbenz)


def reference_frame_errors(pose, reference):
    """`reference_frame_error` elementwise: poses and references as three arrays each.

    Parameters
    ----------
    pose, reference : tuple of numpy.ndarray
        (x, y, theta) of the robot and of the reference at each row [m, m, rad].

    Returns
    -------
    e_along, e_cross, e_theta : numpy.ndarray
    """
    dx = np.asarray(pose[0], float) - reference[0]
    dy = np.asarray(pose[1], float) - reference[1]
    c, s = np.cos(reference[2]), np.sin(reference[2])
    return c * dx + s * dy, -s * dx + c * dy, wrap_angles(np.asarray(pose[2]) - reference[2])


def chained_coordinates(pose, frame):
    """The chained-form coordinates (z1, z2, z3) of a pose in the frame of another.

    Parameters
    ----------
    pose, frame : tuple of float
        (x, y, theta) of the robot and of the frame's origin and x axis [m, m, rad].

    Returns
    -------
    z : tuple of float
        X [m], tan(psi) and Y [m] (module docstring); z2 is infinite where psi = +-pi/2.
    psi : float
        The heading in the frame, wrapped to (-pi, pi] [rad].
    """
    big_x, big_y, psi = reference_frame_error(pose, frame)
    return (big_x, math.tan(psi), big_y), psi
