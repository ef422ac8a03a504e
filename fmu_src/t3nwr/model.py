"""The chained-form robot (paper eq. 53) and its reference (eqs. 54, 56).

x1' = u1,  x2' = u2,  x3' = f(x) + x2 u1 + phi(t) + unmodelled(x, t)
f(x) = a x1 + b x2 (1 - x1^2)           (paper: a = -1, b = 3)
phi(t) = cos(0.2 pi t) + 2 cos(0.4 sqrt(t + 1))

Section 5 writes u1 x2 inside f, eqs. 27, 34, 54 add x2 u1 separately; we treat x2 u1 as the
known chained structure and f as unknown to the controller (docs/paper-deviations.md).
"""
from dataclasses import dataclass
import math

import numpy as np

from .integrate import substeps


@dataclass
class ChainedModel:
    """f(x) = a x1 + b x2 (1 - x1^2) of eq. 53, with its gradient.

    Parameters
    ----------
    linear : float
        a [1/s] (the paper: -1).
    coupling : float
        b [1/s] (the paper: 3).
    """
    linear: float = -1.0       # the -1 of f
    coupling: float = 3.0      # the 3 of f

    def f(self, x1, x2):
        """f of eq. 53 (it does not depend on x3).

        Parameters
        ----------
        x1, x2 : float or numpy.ndarray
            The chained-form states.

        Returns
        -------
        float or numpy.ndarray
            f [1/s].
        """
        return self.linear * x1 + self.coupling * x2 * (1.0 - x1 * x1)

    def grad(self, x1, x2):
        """The gradient of f (the controller's model terms, eqs. 28, 54).

        Parameters
        ----------
        x1, x2 : float or numpy.ndarray
            The chained-form states.

        Returns
        -------
        df_dx1, df_dx2 : float or numpy.ndarray
            a - 2 b x1 x2 and b (1 - x1^2) [1/s]; df/dx3 = 0.
        """
        return self.linear - 2.0 * self.coupling * x1 * x2, self.coupling * (1.0 - x1 * x1)

    def grad_x2_rate(self, x1, dx1):
        """The time derivative of df/dx2 along a path (df/dx2 depends on x1 alone).

        Parameters
        ----------
        x1 : float
            The state x1 on the path.
        dx1 : float
            Its rate x1' [1/s].

        Returns
        -------
        float
            d/dt df/dx2 = -2 b x1 x1' [1/s2].
        """
        return -2.0 * self.coupling * x1 * dx1


def paper_disturbance(t):
    """The disturbance of eq. 53, phi(t) = cos(0.2 pi t) + 2 cos(0.4 sqrt(t + 1)).

    Parameters
    ----------
    t : float
        Time [s], >= -1.

    Returns
    -------
    float
        phi(t) [1/s], at most 3 in magnitude.
    """
    return math.cos(0.2 * math.pi * t) + 2.0 * math.cos(0.4 * math.sqrt(t + 1.0))


def paper_plus_sine(scale=1.0, amplitude=0.0, frequency=0.0, phase=0.0):
    """A disturbance scale phi(t) + A sin(w t + phase), phi of eq. 53.

    The disturbances of the robustness cases as one callable, so that the plant FMU and the
    in-process engines build them the same way.

    Parameters
    ----------
    scale : float
        The factor of phi (1: the paper, 0: none).
    amplitude : float
        A [1/s].
    frequency : float
        w [rad/s].
    phase : float
        The sine's phase [rad].

    Returns
    -------
    callable
        ``disturbance(t)`` [1/s].
    """
    def disturbance(t):
        return scale * paper_disturbance(t) + amplitude * math.sin(frequency * t + phase)
    return disturbance


@dataclass
class Plant:
    """The chained-form robot of eq. 53, x1' = u1, x2' = u2, x3' = f(x) + x2 u1 + phi(t).

    Parameters
    ----------
    model : ChainedModel, optional
        f (default: the paper's, ``ChainedModel()``).
    disturbance_scale : float
        The factor of the disturbance (1: the paper).
    unmodelled_amplitude : float
        A of an added bounded term A sin(x1 + x2) tanh(x3 / 10) in x3' [1/s] (0: none).
    disturbance : callable
        phi(t) (default: `paper_disturbance`).
    """
    model: ChainedModel = None
    disturbance_scale: float = 1.0
    unmodelled_amplitude: float = 0.0      # adds A sin(x1 + x2) tanh(x3 / 10) to x3'
    disturbance: object = paper_disturbance

    def __post_init__(self):
        self.model = self.model or ChainedModel()

    def derivatives(self, t, x, u1, u2):
        """The right-hand side of eq. 53.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            The state x1, x2, x3.
        u1, u2 : float
            The inputs [1/s].

        Returns
        -------
        numpy.ndarray
            (x1', x2', x3') [1/s].
        """
        x1, x2, x3 = x
        return np.array([u1, u2, self.x3_rate(x1, x2, x3, u1, self.disturbance(t))])

    def x3_rate(self, x1, x2, x3, u1, phi):
        """x3' of eq. 53 for a given disturbance value.

        Parameters
        ----------
        x1, x2, x3 : float
            The state.
        u1 : float
            The input u1 [1/s].
        phi : float
            The disturbance phi(t) before scaling [1/s].

        Returns
        -------
        float
            x3' [1/s].
        """
        dx3 = self.model.f(x1, x2) + x2 * u1 + self.disturbance_scale * phi
        if self.unmodelled_amplitude:
            dx3 += self.unmodelled_amplitude * math.sin(x1 + x2) * math.tanh(x3 / 10.0)
        return dx3

    def step(self, t, x, u1, u2, h, max_step):
        """The state after a step with u held: RK4 of `derivatives`, in plain floats.

        The plant FMU's doStep.  Under the held u, x1 and x2 are linear in time, which RK4
        integrates exactly, so only x3 needs the four stages; the disturbance is evaluated
        once per distinct stage time.  Equals ``rk4_over`` of `derivatives` to rounding.

        Parameters
        ----------
        t : float
            Start of the step [s].
        x : sequence of float
            The state at t.
        u1, u2 : float
            The inputs, held over the step [1/s].
        h : float
            The step [s].
        max_step : float
            The largest RK4 substep [s].

        Returns
        -------
        tuple of float
            (x1, x2, x3) at t + h.
        """
        n, dt = substeps(h, max_step)
        x1, x2, x3 = float(x[0]), float(x[1]), float(x[2])
        phi = self.disturbance(t)
        for i in range(n):
            t_i = t + i * dt
            phi_mid, phi_end = self.disturbance(t_i + 0.5 * dt), self.disturbance(t_i + dt)
            m1, m2 = x1 + 0.5 * dt * u1, x2 + 0.5 * dt * u2
            k1 = self.x3_rate(x1, x2, x3, u1, phi)
            k2 = self.x3_rate(m1, m2, x3 + 0.5 * dt * k1, u1, phi_mid)
            k3 = self.x3_rate(m1, m2, x3 + 0.5 * dt * k2, u1, phi_mid)
            x1, x2 = x1 + dt * u1, x2 + dt * u2
            k4 = self.x3_rate(x1, x2, x3 + dt * k3, u1, phi_end)
            x3 += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            phi = phi_end
        return x1, x2, x3


def reference_x3_rate(f_d, x2d, u1d):
    """x3d' of the reference model, eq. 54: f(xd) + x2d u1d, given f_d = f(xd).

    The one place eq. 54's third row is written; x1d' = u1d and x2d' = u2d are the inputs
    themselves.
    """
    return f_d + x2d * u1d


@dataclass
class Reference:
    """The reference: its inputs (eq. 56) and its model (eq. 54).

    u1d = 1 - exp(-c1 t) + A sin(w t), u2d = 1 - exp(-c2 t) (A = 0 in the paper; the sine
    makes a harder case, docs/baselines.md), and x1d' = u1d, x2d' = u2d,
    x3d' = f(xd) + x2d u1d.

    Parameters
    ----------
    model : ChainedModel, optional
        The reference model's f (default: the paper's).
    rate1, rate2 : float
        c1, c2 [1/s] (the paper: 2, 4).
    u1_sine_amplitude : float
        A [1/s] (the paper: 0).
    u1_sine_frequency : float
        w [rad/s].
    """
    model: ChainedModel = None
    rate1: float = 2.0
    rate2: float = 4.0
    u1_sine_amplitude: float = 0.0
    u1_sine_frequency: float = 1.0

    def __post_init__(self):
        self.model = self.model or ChainedModel()
        self._inputs_at = (None, None)

    def inputs(self, t):
        """The reference inputs of eq. 56 and their first two derivatives.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        tuple
            ((u1d, u1d', u1d''), (u2d, u2d', u2d'')) [1/s, 1/s2, 1/s3].
        """
        if t == self._inputs_at[0]:     # RK4 asks twice at the half step
            return self._inputs_at[1]
        self._inputs_at = (t, self._inputs(t))
        return self._inputs_at[1]

    def _inputs(self, t):
        e1, e2 = math.exp(-self.rate1 * t), math.exp(-self.rate2 * t)
        a, w = self.u1_sine_amplitude, self.u1_sine_frequency
        sin, cos = (math.sin(w * t), math.cos(w * t)) if a else (0.0, 0.0)
        return ((1.0 - e1 + a * sin, self.rate1 * e1 + a * w * cos,
                 -self.rate1 ** 2 * e1 - a * w * w * sin),
                (1.0 - e2, self.rate2 * e2, -self.rate2 ** 2 * e2))

    def kinematics_ahead(self, t, x1d, x2d, tau):
        """x1d, x2d and the inputs ahead, exactly (x1d' = u1d, x2d' = u2d need no state).

        Parameters
        ----------
        t : float
            The present time [s].
        x1d, x2d : float
            The reference state at t.
        tau : array_like
            Times ahead of t [s].

        Returns
        -------
        x1d, x2d, u1d, u2d : numpy.ndarray
            At the times t + tau (eqs. 54, 56 integrated in closed form).
        """
        tau = np.asarray(tau, float)
        out = []
        for x0, c in ((x1d, self.rate1), (x2d, self.rate2)):
            decay = np.exp(-c * (t + tau))
            out.append([x0 + tau - (math.exp(-c * t) - decay) / c, 1.0 - decay])
        a, w = self.u1_sine_amplitude, self.u1_sine_frequency
        if a:
            out[0][0] = out[0][0] + a * (math.cos(w * t) - np.cos(w * (t + tau))) / w
            out[0][1] = out[0][1] + a * np.sin(w * (t + tau))
        (x1, u1), (x2, u2) = out
        return x1, x2, u1, u2

    def derivatives(self, t, xd):
        """The right-hand side of the reference model, eq. 54.

        Parameters
        ----------
        t : float
            Time [s].
        xd : sequence of float
            The reference state x1d, x2d, x3d.

        Returns
        -------
        numpy.ndarray
            (u1d, u2d, f(xd) + x2d u1d) [1/s].
        """
        (u1d, _, _), (u2d, _, _) = self.inputs(t)
        return np.array([u1d, u2d, reference_x3_rate(self.model.f(xd[0], xd[1]), xd[1], u1d)])
