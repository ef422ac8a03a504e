"""The proposed controller on a wheeled robot's terms: pose and reference in, twist out.

The law is `t3nwr.controller.T3Law`, unchanged: the T3-FLS, the observer and the
terminal sliding-mode laws of eqs. 24-47, applied to the chained form of the unicycle
(t3nwr.frames):

    z1 = X,  z2 = tan(psi),  z3 = Y,   u1 = v cos(psi),  u2 = omega / cos(psi)^2,
    so  z1' = u1,  z2' = u2,  z3' = z2 u1   (eq. 53 with f = 0),

in the frame F of the reference's pose at each sample: origin at the reference's position, x
axis along its heading; (X, Y) the robot's position and psi = theta - theta_r its heading in
F.  At the sample the reference is z_d = 0, so the law's errors are the robot's pose error
and nothing else: x1e = e_along, x3e = e_cross, x2e = tan(e_theta).  The controller is the
same wherever the robot is in the world and however often it has turned.

Inside a step of length h the frame is held, the tracking error held (as in
`T3Law`'s sampled step), and the reference moves on from its sample with its twist's
Taylor expansion, v_r(t_k + d) = v_r + v_r' d, omega_r(t_k + d) = omega_r + omega_r' d +
omega_r'' d^2 / 2, and its heading in F, psi_r = integral of omega_r, so that

    u1d = v_r cos(psi_r),   u1d' = v_r' cos(psi_r) - v_r omega_r sin(psi_r),
    u2d = omega_r / cos(psi_r)^2,   u2d' = (omega_r' + 2 omega_r^2 tan(psi_r)) / cos(psi_r)^2.

Without the derivatives (0 when not connected) the reference's twist is held over the step
and the laws have no feed-forward of its rate (u1d' = u2d' = 0 at the sample): the terminal
laws take what is missing as a disturbance.

At the next sample the controller's states move to the new frame: the twist command is kept,
and u1, u2 are recomputed from it at the new heading error; the observer's eta and the
measurement filter keep their distance to the measurement, so that s = eta - z3 is carried
over; the T3-FLS keeps its weights.

Where the form degenerates:
- the reference stops: the cross-track channel's gain g_d = u1d = v_r passes zero, and the
  law hands the heading back to its own tracking (`t3nwr.channel`, threshold
  min_channel_gain [m/s]); the cross-track error is corrected once the reference moves again;
- the heading error nears a right angle (tan(psi) grows without bound; a robot that starts
  facing backwards): above `TurnInPlace.above` the controller turns the robot in place toward
  the reference's heading, v = 0, omega = omega_r - gain e_theta, and below `TurnInPlace.until`
  it starts the law again from the command it has (the T3-FLS's weights kept).
The command is held within a differential drive's limits (`TwistLimits`): the dynamic
extension u' = v is an integrator, and a robot whose wheels saturate would wind it up.
"""
from dataclasses import dataclass, replace
import math

import numpy as np

from .baselines import gain, validate
from .control import ControllerParams
from .controller import (ETA, REFERENCE, THETA, U1, U2, X1_HAT, X2D, X2_HAT, InitialState,
                         SampledStep, T3Law)
from .diffdrive import DiffDriveParams
from .frames import chained_coordinates
from .fuzzy import T3FLS, T3FLSConfig
from .model import ChainedModel
from .trajectory import ReferenceState

# Threshold g0 of the cross-track channel's regularised inverse, on u1d = v_r [m/s]
# (docs/paper-deviations.md, "The controller on a robot")
ROBOT_CHANNEL_THRESHOLD = 0.05
# The default command limits: the default DiffDrivePlant's (2 m/s, 13.3 rad/s)
DEFAULT_ROBOT_LIMITS = DiffDriveParams().twist_limits()
# The T3-FLS's inputs are z at the sample: along-track error [m], tan(e_theta), cross-track [m]
ROBOT_FUZZY_RANGES = ((-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0))


def robot_params(**changes):
    """The controller's parameters for a robot: Table 1's gains, with the channel threshold
    on the speed, no measurement filter (f = 0: no model gradient amplifies noise), and the
    learning rate and observer filter that the robot study's tuning picks (``t3nwr robot
    --tune``, docs/baselines.md).

    Parameters
    ----------
    **changes
        Fields of ControllerParams to change.

    Returns
    -------
    ControllerParams
    """
    return replace(ControllerParams(min_channel_gain=ROBOT_CHANNEL_THRESHOLD,
                                    measurement_filter_rate=0.0, learning_rate=5.0,
                                    phi_filter_time=0.008), **changes)


def robot_fuzzy(sets_per_input=3):
    """The T3-FLS over the robot's ranges (ROBOT_FUZZY_RANGES), sets_per_input ** 3 rules."""
    return T3FLS(T3FLSConfig(ranges=ROBOT_FUZZY_RANGES, sets_per_input=sets_per_input))


@dataclass(frozen=True)
class TwistLimits:
    """The twists the controller commands, and where it starts.

    The command stays in |v| / max_speed + |omega| / max_turn_rate <= 1: what a
    differential drive whose wheels turn at most w_max realises, with max_speed = r w_max and
    max_turn_rate = 2 r w_max / b (the defaults: the default DiffDrivePlant's).  Where the law
    asks for more, the turn rate keeps what it asks (up to max_turn_rate) and the speed gives
    way: the heading is what keeps the robot on its path.

    Parameters
    ----------
    max_speed : float
        The largest |v|, turning at zero [m/s].
    max_turn_rate : float
        The largest |omega|, at a standstill [rad/s].
    v_start, omega_start : float
        The command before the first sample [m/s, rad/s] (default: at rest), brought into
        the limits.
    """
    max_speed: float = gain(DEFAULT_ROBOT_LIMITS[0], "m/s",
                            "largest commanded speed |v| (at omega = 0)")
    max_turn_rate: float = gain(DEFAULT_ROBOT_LIMITS[1], "rad/s",
                                "largest commanded turn rate |omega| (at v = 0)")
    v_start: float = gain(0.0, "m/s", "commanded speed before the first step", check=None)
    omega_start: float = gain(0.0, "rad/s", "commanded turn rate before the first step",
                              check=None)

    def __post_init__(self):
        validate(self)

    def clip(self, v, omega):
        """The twist (v, omega) brought into the limits, the turn rate first."""
        omega = min(max(omega, -self.max_turn_rate), self.max_turn_rate)
        v_most = self.max_speed * (1.0 - abs(omega) / self.max_turn_rate)
        return min(max(v, -v_most), v_most), omega


@dataclass(frozen=True)
class TurnInPlace:
    """Where the controller turns the robot in place instead of running the law.

    Parameters
    ----------
    above : float
        |e_theta| [rad] above which it turns in place (below pi/2, where the form holds).
    until : float
        |e_theta| [rad] below which it runs the law again (< above: a hysteresis).
    gain : float
        omega = omega_r - gain e_theta while it turns [1/s].
    """
    above: float = gain(1.2, "rad", "heading error above which the robot turns in place")
    until: float = gain(0.6, "rad", "heading error below which the law runs again")
    gain: float = gain(2.0, "1/s", "turn-in-place gain: omega = omega_r - gain e_theta")

    def __post_init__(self):
        validate(self)
        if not self.until < self.above < math.pi / 2:
            raise ValueError(f"parameters turn_in_place_until = {self.until!r} < "
                             f"turn_in_place_above = {self.above!r} < pi/2 do not hold")


class FrameReference:
    """The reference's chained-form inputs over a step, in the frame of its pose at the
    sample (module docstring); what `T3Law` takes as its reference."""

    def __init__(self):
        self.model = ChainedModel(0.0, 0.0)
        self.t0, self.sample = 0.0, ReferenceState(*[0.0] * 8)
        self._inputs_at = (None, None)

    def set_sample(self, t, reference):
        """Take the reference (a ReferenceState: its twist and the twist's derivatives are
        used) at the sample time t [s]."""
        self.t0, self.sample = float(t), reference
        self._inputs_at = (None, None)

    def inputs(self, t):
        """((u1d, u1d', nan), (u2d, u2d', nan)) at t in the sample's frame (the law uses
        no second derivatives)."""
        if t == self._inputs_at[0]:     # RK4 asks more than once at a stage's time
            return self._inputs_at[1]
        self._inputs_at = (t, self._inputs(t))
        return self._inputs_at[1]

    def _inputs(self, t):
        r = self.sample
        v, w, dv, dw, ddw = r.v, r.omega, r.dv, r.domega, r.ddomega
        d = t - self.t0
        v_r, w_r, dw_r = v + dv * d, w + (dw + 0.5 * ddw * d) * d, dw + ddw * d
        psi_r = (w + (0.5 * dw + ddw * d / 6.0) * d) * d
        c, sn = math.cos(psi_r), math.sin(psi_r)
        sec2 = 1.0 / (c * c)
        return ((v_r * c, dv * c - v_r * w_r * sn, math.nan),
                (w_r * sec2, (dw_r + 2.0 * w_r * w_r * sn / c) * sec2, math.nan))

    def derivatives(self, t, xd):
        """The reference's chained-form rates (u1d, u2d, x2d u1d) (eq. 54 with f = 0)."""
        (u1d, _, _), (u2d, _, _) = self.inputs(t)
        return np.array([u1d, u2d, xd[1] * u1d])


class UnicycleT3:
    """The proposed controller for a unicycle (module docstring): a pose and the reference
    in, a twist out, sampled every step.

    Parameters
    ----------
    params : ControllerParams, optional
        The law's gains (default `robot_params()`).
    fuzzy : T3FLS, optional
        The T3-FLS (default `robot_fuzzy()`, 27 rules).
    limits : TwistLimits, optional
        The command's bounds and start.
    turn : TurnInPlace, optional
        Where the robot turns in place.
    """

    def __init__(self, params=None, fuzzy=None, limits=None, turn=None):
        self.reference = FrameReference()
        self.law = T3Law(params or robot_params(), fuzzy=fuzzy or robot_fuzzy(),
                                reference=self.reference)
        self.limits, self.turn = limits or TwistLimits(), turn or TurnInPlace()
        self._step = SampledStep(self.law)
        self.z, self.frame = None, None     # the law's state (None: not running), its frame
        self.weights = None                 # the T3-FLS's, kept while the robot turns
        self.turned = None                  # the heading error while turning in place
        self.command = self.limits.clip(self.limits.v_start, self.limits.omega_start)
        self._next = np.empty(self.law.n_state)           # the step's result
        self._start_buffer = np.empty(self.law.n_state)   # the state moved into the frame

    def snapshot(self):
        """The controller's state as plain copies (what an FMU state saves; the law's step
        buffers are not part of it)."""
        return {"z": None if self.z is None else self.z.tolist(), "frame": self.frame,
                "weights": None if self.weights is None else self.weights.tolist(),
                "turned": self.turned, "command": self.command}

    def restore(self, snapshot):
        """Take back a state that `snapshot` gave."""
        self.z = None if snapshot["z"] is None else np.array(snapshot["z"], float)
        self.weights = None if snapshot["weights"] is None else np.array(snapshot["weights"])
        self.frame, self.turned = snapshot["frame"], snapshot["turned"]
        self.command = tuple(snapshot["command"])

    def twist(self, t, pose, reference):
        """The command from t on: the one the last step computed (`command`)."""
        return self.command

    def step(self, t, h, pose, reference, max_step=1e-3):
        """Sample the pose and the reference at t, and step the law to t + h.

        A step whose result is not finite is not taken: the controller stays as it was, and
        the command it returns is None.

        Parameters
        ----------
        t, h : float
            The sample time and the step [s].
        pose : tuple of float
            The measured (x, y, theta) [m, m, rad]; theta wrapped or not.
        reference : t3nwr.trajectory.ReferenceState
            The reference's pose, twist and derivatives at t.
        max_step : float
            The largest RK4 substep [s].

        Returns
        -------
        tuple of float or None
            The command (v, omega) [m/s, rad/s] from t + h on (also `command`).
        """
        frame = (reference.x, reference.y, reference.theta)
        seen, psi = chained_coordinates(pose, frame)
        turned = self._turned_after(psi)
        if turned is not None:
            return self._turn_in_place(turned, reference.omega)
        if self.z is None:
            z = self._start(seen, psi)
        else:
            z = self._into_frame(pose, seen, psi)
        self.reference.set_sample(t, reference)
        out = self._step.step(t, z, seen, h, max_step, 0, self._next)
        command = self._limited(out, seen)
        if not math.isfinite(out.sum() + command[0] + command[1]):
            return None
        # the buffers go round: the step's result is the state, the old state the next result
        spare = self.z if self.z is not None else np.empty_like(out)
        self.z, self._next, self._start_buffer = out, spare, z
        self.frame, self.command, self.turned = frame, command, None
        return command

    def _turned_after(self, psi):
        """The heading error the robot turns in place at, after this sample (with the
        hysteresis), or None when it runs the law.

        While it turns, the heading error is followed continuously from where the turn
        began (`turned`), so that a robot near e_theta = +-pi keeps the turn it began with
        instead of reversing it at each wrap."""
        if self.turned is None:
            return psi if abs(psi) > self.turn.above else None
        turned = self.turned + math.remainder(psi - self.turned, 2.0 * math.pi)
        return turned if abs(turned) >= self.turn.until else None

    def _turn_in_place(self, turned, omega_ref):
        """v = 0, omega = omega_r - gain e_theta (bounded); the law stops, its weights kept."""
        if self.z is not None:
            self.weights, self.z = self.z[THETA].copy(), None
        self.turned = turned
        self.command = self.limits.clip(0.0, omega_ref - self.turn.gain * turned)
        return self.command

    def _start(self, seen, psi):
        """The law's state where it starts: from the command as it is, z_d = 0."""
        v, omega = self.command
        c = math.cos(psi)
        init = InitialState(u1=v * c, u2=omega / (c * c), xd=(0.0, 0.0, 0.0))
        z = self.law.initial_state(init, seen)
        if self.weights is not None:
            z[THETA] = self.weights
        return z

    def _into_frame(self, pose, seen, psi):
        """The law's state moved from the last sample's frame to this one's (module
        docstring), in a buffer; `seen` is the pose in the new frame."""
        z, (was, _) = self._start_buffer, chained_coordinates(pose, self.frame)
        z[:] = self.z
        v, omega = self.command
        c = math.cos(psi)
        z[U1], z[U2] = v * c, omega / (c * c)
        z[ETA] += seen[2] - was[2]                      # s = eta - z3 carried over
        z[REFERENCE] = 0.0
        z[X1_HAT] += seen[0] - was[0]
        z[X2_HAT] += seen[1] - was[1]
        return z

    def _limited(self, z, seen):
        """(v, omega) at the step's end, within the limits; z's u1, u2 are held to them."""
        tan_psi = z[X2D] + seen[1]      # the law's z2 at t + h: x2d + the held error
        sec2 = 1.0 + tan_psi * tan_psi  # 1 / cos(psi)^2
        v, omega = self.limits.clip(z[U1] * math.sqrt(sec2), z[U2] / sec2)
        z[U1], z[U2] = v / math.sqrt(sec2), omega * sec2
        return float(v), float(omega)
