"""A differential-drive robot: two driven wheels on one axle, commanded by a twist.

The twist command (v, omega) [m/s, rad/s] is split into wheel speeds,

    w_R = (v + omega b / 2) / r,   w_L = (v - omega b / 2) / r      [rad/s],

each clipped to |w| <= max_wheel_speed, and each wheel follows its command through a
first-order motor lag, w' = (w_cmd - w) / T (T = 0: at once).  A wheel rolls with a
longitudinal slip ratio s, so its ground speed is r w (1 - s), and the body moves with

    v_actual = (v_R + v_L) / 2,   omega_actual = (v_R - v_L) / b,
    x' = v_actual cos(theta) - v_skid sin(theta),
    y' = v_actual sin(theta) + v_skid cos(theta),   theta' = omega_actual,

with a lateral skid velocity v_skid = A_skid sin(w_skid t).  theta is integrated as it turns
(it grows past pi); `DiffDrive.pose` gives it wrapped to (-pi, pi], as odometry does.
"""
from dataclasses import dataclass
import math

import numpy as np

from .frames import wrap
from .baselines import gain, validate
from .integrate import rk4_over


@dataclass(frozen=True)
class DiffDriveParams:
    """The robot's geometry, actuators and ground contact.

    Parameters
    ----------
    wheel_radius : float
        r [m] (default 0.05).
    track_width : float
        b, the distance between the wheels [m] (default 0.3).
    max_wheel_speed : float
        The limit of each wheel's speed [rad/s] (default 40: 2 m/s at the rim).
    motor_time_constant : float
        T of the first-order wheel lag [s] (default 0: none).
    slip : float
        The longitudinal slip ratio s, in [0, 1) (default 0).
    skid_amplitude : float
        A_skid of the lateral skid velocity [m/s] (default 0).
    skid_frequency : float
        w_skid [rad/s] (default 1).
    """
    wheel_radius: float = gain(0.05, "m", "wheel radius r")
    track_width: float = gain(0.3, "m", "track width b, the distance between the wheels")
    max_wheel_speed: float = gain(40.0, "rad/s", "limit of each wheel's speed")
    motor_time_constant: float = gain(0.0, "s", "first-order wheel lag T (0: none)",
                                      "nonnegative")
    slip: float = gain(0.0, "1", "longitudinal slip ratio s, in [0, 1)", "nonnegative")
    skid_amplitude: float = gain(0.0, "m/s", "amplitude of the lateral skid velocity",
                                 "nonnegative")
    skid_frequency: float = gain(1.0, "rad/s", "frequency of the lateral skid velocity",
                                 "nonnegative")

    def __post_init__(self):
        validate(self)
        if self.slip >= 1:
            raise ValueError(f"parameter slip = {self.slip!r} must be in [0, 1)")

    def twist_limits(self):
        """(the largest speed at omega = 0 [m/s], the largest turn rate at v = 0 [rad/s])
        the wheels realise, before slip: r w_max and 2 r w_max / b.  Every twist within
        |v| / the first + |omega| / the second <= 1 is realised."""
        rim = self.wheel_radius * self.max_wheel_speed
        return rim, 2.0 * rim / self.track_width


class DiffDrive:
    """The robot's state and its step under a held twist command.

    State: x, y [m], theta [rad] (continuous), and the wheel speeds w_R, w_L [rad/s].

    Parameters
    ----------
    params : DiffDriveParams, optional
    pose : tuple of float
        The start (x, y, theta) [m, m, rad] (default: the origin heading along x); the
        wheels start at rest.
    """

    def __init__(self, params=None, pose=(0.0, 0.0, 0.0)):
        self.p = params or DiffDriveParams()
        self.state = np.array([*map(float, pose), 0.0, 0.0])

    def wheel_commands(self, v, omega):
        """The wheel speeds [rad/s] a twist asks for, each clipped to max_wheel_speed."""
        p, half = self.p, 0.5 * self.p.track_width * omega
        limit = p.max_wheel_speed
        return (min(max((v + half) / p.wheel_radius, -limit), limit),
                min(max((v - half) / p.wheel_radius, -limit), limit))

    def body_twist(self, w_right, w_left):
        """(v_actual, omega_actual) of the body for given wheel speeds, with the slip."""
        p = self.p
        ground = p.wheel_radius * (1.0 - p.slip)
        return (0.5 * ground * (w_right + w_left), ground * (w_right - w_left) / p.track_width)

    def derivatives(self, t, state, command):
        """The state's rates under a wheel command (w_R, w_L) [rad/s] held."""
        p = self.p
        _, _, theta, w_right, w_left = state
        v, omega = self.body_twist(w_right, w_left)
        skid = p.skid_amplitude * math.sin(p.skid_frequency * t) if p.skid_amplitude else 0.0
        c, s = math.cos(theta), math.sin(theta)
        if p.motor_time_constant > 0:
            lag = ((command[0] - w_right) / p.motor_time_constant,
                   (command[1] - w_left) / p.motor_time_constant)
        else:
            lag = (0.0, 0.0)
        return np.array([v * c - skid * s, v * s + skid * c, omega, *lag])

    def step(self, t, h, v, omega, max_step=1e-3):
        """Advance by h [s] with the twist command held (RK4, substeps of at most max_step).

        Without a motor lag the wheels take the command at once.
        """
        command = self.wheel_commands(v, omega)
        if self.p.motor_time_constant == 0:
            self.state[3:5] = command
        self.state = rk4_over(lambda tau, y: self.derivatives(tau, y, command), t, self.state,
                              h, max_step)

    def pose(self):
        """(x, y, theta) with theta wrapped to (-pi, pi]."""
        x, y, theta = self.state[:3].tolist()
        return x, y, wrap(theta)

    def twist(self):
        """(v_actual, omega_actual) of the body now."""
        return self.body_twist(*self.state[3:5].tolist())
