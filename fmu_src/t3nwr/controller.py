"""The proposed controller as one ODE: dynamic extension, reference, observer and T3-FLS.

State z = [u1, u2, eta, x1d, x2d, x3d, phi_lag, x1_hat, x2_hat, theta...]:
    u1' = v1 (eq. 29, law 31),  u2' = v2 (law 46, repaired),  eta' (eq. 34),
    xd' (eqs. 54, 56),  phi_lag' = (phi_hat - phi_lag) / tau: a first-order filter whose
    output (phi_hat - phi_lag) / tau estimates phi_hat' for the x3e'' model,  theta' = learning_rate * Omega * (y - f_hat) with y = f_hat + phi_hat
    (eq. 24 in continuous time; its Euler step of size h is eq. 24 with epsilon = rate * h),
    x1_hat' = u1 + l (x1 - x1_hat),  x2_hat' = u2 + l (x2 - x2_hat): a kinematic filter of the
    measured x1, x2 on the known structure x1' = u1, x2' = u2 of eq. 53, l =
    measurement_filter_rate (0: the law uses the raw measurement, as the paper).  The law's
    model terms multiply x1, x2 by gradients of f that reach 1e3 along the reference, so
    unfiltered measurement noise would enter x3' a thousandfold (docs/paper-deviations.md).

The T3-FLS estimates f.  By default it learns on top of the reference model's first-order
expansion about the reference state (`f_prior = "reference"`):
    f_hat(x) = f(xd) + grad f(xd) . (x - xd) + T3(x)
which uses only the reference model of eq. 54, never the plant's f (docs/paper-deviations.md).
"""
from dataclasses import dataclass
import math

import numpy as np

from .control import ControllerParams, x1_law, x23_law, printed_x23_law
from .fuzzy import T3FLS
from .model import Reference
from . import observer

N_FIXED = 9


@dataclass
class InitialState:
    """Section 5: u1(0) = 3, u2(0) = -2, eta(0) = 0.6; SCENARIO.md: xd(0) = (2, 0, 0)."""
    u1: float = 3.0
    u2: float = -2.0
    eta: float = 0.6
    xd: tuple = (2.0, 0.0, 0.0)


class T3Controller:
    """Evaluate the controller's ODE right-hand side and its outputs; state lives outside."""

    OUTPUTS = ("u1", "u2", "x1d", "x2d", "x3d", "e1", "e2", "e3", "s", "psi1", "psi2",
               "psi3", "f_hat", "phi_hat", "v1", "v2")

    def __init__(self, params=None, fuzzy=None, reference=None, f_prior="reference"):
        self.p = params or ControllerParams()
        self.p.validate()
        if f_prior not in ("reference", "none"):
            raise ValueError(f"f_prior must be 'reference' or 'none', not {f_prior!r}")
        self.f_prior = f_prior
        self.fls = fuzzy or T3FLS()
        self.ref = reference or Reference()
        self.n_state = N_FIXED + self.fls.n_params

    def initial_state(self, init=None, x0=None):
        """z(0); the filter starts at the first measurement x0 (at xd(0) without one)."""
        init = init or InitialState()
        x0 = init.xd if x0 is None else x0
        z = np.zeros(self.n_state)
        z[:N_FIXED] = (init.u1, init.u2, init.eta, *init.xd, 0.0, x0[0], x0[1])
        return z

    def evaluate(self, t, z, x):
        """Return (dz/dt, outputs dict) at time t for measured plant state x."""
        p = self.p
        u1, u2, eta = z[0], z[1], z[2]
        xd = z[3:6]
        theta = z[N_FIXED:]
        (u1d, du1d, _), (u2d, du2d, _) = self.ref.inputs(t)
        measured = x
        if p.measurement_filter_rate > 0:
            x = np.array([z[7], z[8], x[2]])
        e1, e2, e3 = x[0] - xd[0], x[1] - xd[1], x[2] - xd[2]
        w1, w2 = u1 - u1d, u2 - u2d
        model = self.ref.model
        f_d = model.f(xd[0], xd[1])
        fx1_d, fx2_d = model.grad(xd[0], xd[1])

        # T3-FLS estimate of f (section 3) and the observer (eqs. 33-35)
        if p.use_fuzzy:
            t3, om = self.fls.output(theta, x)
        else:
            t3, om = 0.0, None
        prior = f_d + fx1_d * e1 + fx2_d * e2 if self.f_prior == "reference" else 0.0
        f_hat = prior + t3
        s = eta - x[2]
        phi_hat = observer.disturbance_estimate(s, p)
        d_eta = observer.eta_rate(s, f_hat, x[1], u1, p)

        v1 = x1_law(e1, w1, du1d, p)
        lumped = f_hat + (phi_hat if p.feedforward_observer else 0.0)
        e3_dot = x[1] * u1 - xd[1] * u1d + lumped - f_d                      # eq. 28
        g_u = u1 + fx2_d
        e3_ddot = g_u * w2 + (u2d + fx1_d) * w1 + x[1] * (v1 - du1d) + e2 * du1d
        phi_rate = (phi_hat - z[6]) / p.phi_filter_time
        if p.feedforward_observer:
            e3_ddot += phi_rate
        if p.printed_surface:
            v2, psi = printed_x23_law(e2, e3, w2, e3_dot, e3_ddot, du2d, p)
        else:
            # The x3 channel's gain along the reference; where a reference makes it cross 0
            # the channel is uncontrollable, and the floor keeps the law finite there.
            g_d = u1d + fx2_d
            g_d = math.copysign(max(abs(g_d), p.min_channel_gain), g_d)
            v2, psi = x23_law(e3 / g_d, e3_dot / g_d, e3_ddot / g_d, g_u / g_d, du2d, s, p)

        dz = np.empty_like(z)
        dz[0], dz[1], dz[2] = v1, v2, d_eta
        dz[3:6] = (u1d, u2d, f_d + xd[1] * u1d)                               # eq. 54
        dz[6] = phi_rate
        if p.measurement_filter_rate > 0:      # the chained structure x1' = u1, x2' = u2 (eq. 53)
            dz[7] = u1 + p.measurement_filter_rate * (measured[0] - z[7])
            dz[8] = u2 + p.measurement_filter_rate * (measured[1] - z[8])
        else:
            dz[7] = dz[8] = 0.0
        if om is not None:
            d_theta = p.learning_rate * phi_hat * om                          # eq. 24
            # projection: a weight at the bound does not grow past it (bounded T3-FLS)
            d_theta[(np.abs(theta) >= p.fuzzy_parameter_bound) & (d_theta * theta > 0)] = 0.0
            dz[N_FIXED:] = d_theta
        else:
            dz[N_FIXED:] = 0.0
        out = {"u1": u1, "u2": u2, "x1d": xd[0], "x2d": xd[1], "x3d": xd[2],
               "e1": measured[0] - xd[0], "e2": measured[1] - xd[1], "e3": e3, "s": s, "psi1": psi[0], "psi2": psi[1],
               "psi3": psi[2], "f_hat": f_hat, "phi_hat": phi_hat, "v1": v1, "v2": v2}
        return dz, out
