"""A wheeled robot in closed loop in one process: the sampled loop of the robot FMUs.

At each t_k = k h the controller samples the robot's pose and the reference, the command it
gives is held over [t_k, t_k + h] (zero-order hold), and the robot (t3nwr.diffdrive) is
integrated over the step by RK4: the loop that our Gauss-Seidel master runs with the FMUs,
controller first (harness/configs/diffdrive_*.toml), for the tests and the studies.  The
proposed controller's command over [t_k, t_k + h] is the one its step from t_k computes (its
outputs are states, as in `T3Controller`, read by the master after the controller's step);
Kanayama's law gives its command from the pose at t_k.  A row records what the controller
outputs at t_k before its step, as results.csv does.
"""
from dataclasses import dataclass
import math
import time

import numpy as np

from .frames import reference_frame_error
from .kanayama import KanayamaParams, kanayama_twist

COLUMNS = ("x", "y", "theta", "x_ref", "y_ref", "theta_ref", "v", "omega", "e_along",
           "e_cross", "e_theta")


class KanayamaTracker:
    """Kanayama et al.'s law with the proposed controller's loop interface.

    Parameters
    ----------
    params : KanayamaParams, optional
    """

    def __init__(self, params=None):
        self.params = params or KanayamaParams()

    def twist(self, t, pose, reference):
        """The command from t on: the law at the pose and reference sampled at t."""
        return kanayama_twist(pose, (reference.x, reference.y, reference.theta), reference.v,
                              reference.omega, self.params)

    def step(self, t, h, pose, reference, max_step=1e-3):
        """The command over [t, t + h]: the law at the pose and reference sampled at t (it
        has no state to integrate)."""
        return self.twist(t, pose, reference)


@dataclass
class RobotRun:
    """A closed-loop run: the `COLUMNS` at every communication point.

    Parameters
    ----------
    time : numpy.ndarray
        [s].
    columns : dict of str to numpy.ndarray
    wall_s : float
        Wall time of the loop [s].
    """
    time: np.ndarray
    columns: dict
    wall_s: float

    def late_max(self, t_late):
        """(position error [m], |heading error| [rad]), their maxima from t_late [s] on (the
        harness's late window is harness.core.metrics.late_start)."""
        late = self.time >= t_late
        c = self.columns
        return (float(np.max(np.hypot(c["e_along"][late], c["e_cross"][late]))),
                float(np.max(np.abs(c["e_theta"][late]))))


def simulate_robot(controller, robot, trajectory, stop=40.0, step=0.01, max_step=1e-3):
    """Run a controller and a robot in the sampled loop (module docstring).

    Parameters
    ----------
    controller : UnicycleT3 or KanayamaTracker
        ``twist(t, pose, reference)`` gives what the controller outputs at t; ``step(t, h,
        pose, reference, max_step)`` advances it over the step and gives the command the
        robot holds over it (None: the step was not taken, the output at t is held).
    robot : DiffDrive
        The robot, at its start pose.
    trajectory : t3nwr.trajectory.Curve
        The reference.
    stop, step : float
        End time and communication step [s].
    max_step : float
        The largest RK4 substep of controller and robot [s].

    Returns
    -------
    RobotRun

    Raises
    ------
    ValueError
        If stop is not a whole number of steps.
    """
    n = int(round(stop / step))
    if n < 1 or not math.isclose(n * step, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"stop {stop} is not a whole number of steps {step}")
    data = np.empty((n + 1, len(COLUMNS)))
    start = time.perf_counter()
    for k in range(n + 1):
        t = k * step
        ref, pose = trajectory.state(t), robot.pose()
        v, omega = controller.twist(t, pose, ref)
        data[k] = (*pose, ref.x, ref.y, ref.theta, v, omega,
                   *reference_frame_error(pose, (ref.x, ref.y, ref.theta)))
        if k < n:
            applied = controller.step(t, step, pose, ref, max_step) or (v, omega)
            robot.step(t, step, *applied, max_step)
    wall = time.perf_counter() - start
    return RobotRun(np.arange(n + 1) * step, dict(zip(COLUMNS, data.T)), wall)


def offset_pose(reference, along=0.3, left=0.2, heading=0.2):
    """A pose offset from a reference's: `along` ahead, `left` to its left [m], `heading`
    [rad] more (the robot configs' start: 0.3 m, 0.2 m, 0.2 rad)."""
    c, s = math.cos(reference.theta), math.sin(reference.theta)
    return (reference.x + along * c - left * s, reference.y + along * s + left * c,
            reference.theta + heading)
