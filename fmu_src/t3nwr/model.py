"""The chained-form robot (paper eq. 53) and its reference (eqs. 54, 56).

x1' = u1,  x2' = u2,  x3' = f(x) + x2 u1 + phi(t) + unmodelled(x, t)
f(x) = a x1 + b x2 (1 - x1^2)           (paper: a = -1, b = 3)
phi(t) = cos(0.2 pi t) + 2 cos(0.4 sqrt(t + 1))

SCENARIO.md: section 5 writes u1 x2 inside f, eqs. 27, 34, 54 add x2 u1 separately; we treat
x2 u1 as the known chained structure and f as unknown to the controller.
"""
from dataclasses import dataclass
import math

import numpy as np

from .integrate import substeps


@dataclass
class ChainedModel:
    """f of eq. 53 with its coefficients as parameters, and its gradient."""
    linear: float = -1.0       # the -1 of f
    coupling: float = 3.0      # the 3 of f

    def f(self, x1, x2):
        return self.linear * x1 + self.coupling * x2 * (1.0 - x1 * x1)

    def grad(self, x1, x2):
        """(df/dx1, df/dx2); f does not depend on x3."""
        return self.linear - 2.0 * self.coupling * x1 * x2, self.coupling * (1.0 - x1 * x1)

    def grad_x2_rate(self, x1, dx1):
        """d/dt of df/dx2 along a path with x1' = dx1 (df/dx2 depends on x1 alone)."""
        return -2.0 * self.coupling * x1 * dx1


def paper_disturbance(t):
    """phi(t) of eq. 53."""
    return math.cos(0.2 * math.pi * t) + 2.0 * math.cos(0.4 * math.sqrt(t + 1.0))


def paper_plus_sine(scale=1.0, amplitude=0.0, frequency=0.0, phase=0.0):
    """phi(t) of eq. 53 times scale, plus A sin(w t + phase): the disturbances of the unseen
    plant cases, as one callable (the FMU and the reference engine build it the same way)."""
    def disturbance(t):
        return scale * paper_disturbance(t) + amplitude * math.sin(frequency * t + phase)
    return disturbance


@dataclass
class Plant:
    """Eq. 53 with a scalable disturbance and an optional bounded unmodelled term in x3'."""
    model: ChainedModel = None
    disturbance_scale: float = 1.0
    unmodelled_amplitude: float = 0.0      # adds A sin(x1 + x2) tanh(x3 / 10) to x3'
    disturbance: object = paper_disturbance

    def __post_init__(self):
        self.model = self.model or ChainedModel()

    def derivatives(self, t, x, u1, u2):
        x1, x2, x3 = x
        return np.array([u1, u2, self.x3_rate(x1, x2, x3, u1, self.disturbance(t))])

    def x3_rate(self, x1, x2, x3, u1, phi):
        """x3' of eq. 53 for the disturbance phi(t) before scaling."""
        dx3 = self.model.f(x1, x2) + x2 * u1 + self.disturbance_scale * phi
        if self.unmodelled_amplitude:
            dx3 += self.unmodelled_amplitude * math.sin(x1 + x2) * math.tanh(x3 / 10.0)
        return dx3

    def step(self, t, x, u1, u2, h, max_step):
        """x(t + h) with u held, by equal RK4 substeps of at most max_step, in plain floats:
        the plant FMU's doStep (harness/bench.py).  Under the held u, x1 and x2 are linear in
        time, which RK4 integrates exactly, so only x3 needs the four stages; the
        disturbance is evaluated once per distinct stage time."""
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


@dataclass
class Reference:
    """Reference inputs (eq. 56) u1d = 1 - exp(-c1 t) + A sin(w t), u2d = 1 - exp(-c2 t)
    (A = 0 in the paper; the sine makes a harder case, docs/baselines.md), and the reference
    model x1d' = u1d, x2d' = u2d, x3d' = f(xd) + x2d u1d (eq. 54)."""
    model: ChainedModel = None
    rate1: float = 2.0
    rate2: float = 4.0
    u1_sine_amplitude: float = 0.0
    u1_sine_frequency: float = 1.0

    def __post_init__(self):
        self.model = self.model or ChainedModel()
        self._inputs_at = (None, None)

    def inputs(self, t):
        """(u1d, u1d', u1d''), (u2d, u2d', u2d'')."""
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
        """x1d, x2d, u1d, u2d at the times t + tau (an array), exactly: x1d' = u1d and
        x2d' = u2d do not depend on the state."""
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
        (u1d, _, _), (u2d, _, _) = self.inputs(t)
        return np.array([u1d, u2d, self.model.f(xd[0], xd[1]) + xd[1] * u1d])
