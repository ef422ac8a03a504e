"""Kanayama et al.'s kinematic tracking law for a wheeled robot (Kanayama, Kimura, Miyazaki,
Noguchi, "A stable tracking control method for an autonomous mobile robot", ICRA 1990).

With the reference pose's error seen from the robot,

    [x_e, y_e] = R(theta)^T [x_r - x, y_r - y],   theta_e = wrap(theta_r - theta),

the law is

    v = v_r cos(theta_e) + K_x x_e,
    omega = omega_r + v_r (K_y y_e + K_theta sin(theta_e)),

asymptotically stable for v_r > 0 with positive gains (a Lyapunov function
V = (x_e^2 + y_e^2) / 2 + (1 - cos theta_e) / K_y).  It needs the reference twist, not its
derivatives.
"""
from dataclasses import dataclass
import math

from .frames import wrap
from .baselines import gain, validate


@dataclass(frozen=True)
class KanayamaParams:
    """The law's gains.

    Parameters
    ----------
    x_gain : float
        K_x [1/s] (default 25).
    y_gain : float
        K_y [1/m2] (default 25.6).
    theta_gain : float
        K_theta [1/m] (default 2 sqrt(K_y) = 10.12, critical damping of the linearised
        heading).

    The defaults are the winners of the robot study's tuning procedure (``t3nwr robot
    --tune``, docs/baselines.md), from Kanayama et al.'s K_x = 10, K_y = 64 as the first cut.
    """
    x_gain: float = gain(25.0, "1/s", "K_x: v = v_r cos(theta_e) + K_x x_e")
    y_gain: float = gain(25.6, "1/m2",
                         "K_y: omega = omega_r + v_r (K_y y_e + K_theta sin(theta_e))")
    theta_gain: float = gain(2.0 * math.sqrt(25.6), "1/m", "K_theta of the turn-rate law")

    def __post_init__(self):
        validate(self)


def kanayama_twist(pose, reference, v_ref, omega_ref, params=None):
    """The twist command of Kanayama et al.'s law.

    Parameters
    ----------
    pose, reference : tuple of float
        (x, y, theta) of the robot and of the reference [m, m, rad].
    v_ref, omega_ref : float
        The reference twist [m/s, rad/s].
    params : KanayamaParams, optional

    Returns
    -------
    v, omega : float
        [m/s, rad/s].
    """
    p = params or KanayamaParams()
    dx, dy = reference[0] - pose[0], reference[1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    x_e, y_e = c * dx + s * dy, -s * dx + c * dy
    theta_e = wrap(reference[2] - pose[2])
    return (v_ref * math.cos(theta_e) + p.x_gain * x_e,
            omega_ref + v_ref * (p.y_gain * y_e + p.theta_gain * math.sin(theta_e)))
