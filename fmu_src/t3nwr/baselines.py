"""The baselines of the paper's Table 2 as sampled-data controllers: a sliding-mode controller
(SMC, after Cen and Singh [7]) and a type-3 fuzzy controller without the observer (T3-FLC
[40]); the predictive controller [39] is in mpc.py.  docs/baselines.md gives the designs,
their gains and how the gains were tuned (the defaults are the result of that tuning).

Every baseline samples the tracking error e_k = x(t_k) - xd(t_k) at a control step, computes
u_k from it and holds u_k until the next sample (zero-order hold).  Between samples its
continuous states (the reference xd of eq. 54, integrators, adaptive weights) are integrated
with e_k and u_k held, so measurement and reference stay at the same instant
(docs/paper-deviations.md, defect 7).  Like the proposed controller, a baseline knows the
chained structure x1' = u1, x2' = u2, x3' = f + x2 u1 + phi and the reference model of eq. 54
(with its f), not the plant's own f and not phi.

A law provides: initial_state(xd0) -> z with z[:3] = xd;
control(t, z, e) -> (u1, u2, outputs); derivatives(t, z, e, u) -> dz.

The x3 channel: near the reference, x3e' ~ g_d x2e + phi with g_d = u1d + df/dx2(xd).  Along
the paper's path g_d <= -9, but its sign changes on a reference through x1d = 1.155, where the
printed surface's assumption fails (docs/paper-deviations.md, defect 1).  Both baselines make
x2e the virtual control of x3e through a surface that divides x3e by g_d, as the proposed one
does, and divide through the same regularised inverse n(g_d) (`t3nwr.channel`): 1/g_d where
|g_d| is at least the threshold, and going smoothly to 0 where g_d passes zero, so that there
the surface reduces to x2e.
"""
from dataclasses import dataclass, field, fields
import math

import numpy as np

from . import channel as gain_inverse
from .fuzzy import T3FLS
from .model import Reference

CHANNEL_THRESHOLD = gain_inverse.DEFAULT_THRESHOLD


def gain(default, unit, doc, check="positive"):
    """A parameter field of a baseline's dataclass, with what its FMU says about it.

    Parameters
    ----------
    default : float or int
        The default value.
    unit : str
        The unit, for the FMU's model description.
    doc : str
        The description, for the FMU's model description.
    check : {"positive", "nonnegative", None}
        The range `validate` checks.

    Returns
    -------
    dataclasses.Field
        The field, with unit, doc and check in its metadata.
    """
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


def validate(params):
    """Check the parameters of a baseline's dataclass against their fields' checks.

    Parameters
    ----------
    params : dataclass instance
        Fields made with `gain`.

    Returns
    -------
    dataclass instance
        params, unchanged.

    Raises
    ------
    ValueError
        Naming the first parameter that is not a finite number or out of its range.
    """
    for f in fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool):
            continue
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"parameter {f.name} = {v!r} is not a finite number")
        check = f.metadata.get("check")
        if check == "positive" and v <= 0:
            raise ValueError(f"parameter {f.name} = {v} must be > 0")
        if check == "nonnegative" and v < 0:
            raise ValueError(f"parameter {f.name} = {v} must be >= 0")
    return params


def sat(z):
    """The boundary-layer saturation of a sliding-mode switching term.

    Parameters
    ----------
    z : float
        The surface over its boundary layer.

    Returns
    -------
    float
        z clipped to [-1, 1].
    """
    return max(-1.0, min(1.0, z))


@dataclass
class Channel:
    """The reference inputs and the x3 channel's gain along the reference at (t, xd).

    Parameters
    ----------
    u1d, du1d, u2d, du2d : float
        The reference inputs of eq. 56 [1/s] and their rates [1/s2].
    fx1, fx2 : float
        df/dx1 and df/dx2 of the reference model at xd [1/s].
    g : float
        g_d = u1d + df/dx2(xd) [1/s].
    dg : float
        g_d' [1/s2].
    inverse : float
        n(g_d) [s], the regularised inverse of g_d (`t3nwr.channel`).
    inverse_rate : float
        n(g_d)' = n'(g_d) g_d' [1].
    threshold : float
        The threshold g0 of n [1/s].
    """
    u1d: float
    du1d: float
    u2d: float
    du2d: float
    fx1: float          # df/dx1 at xd (reference model)
    fx2: float          # df/dx2 at xd
    g: float            # g_d = u1d + df/dx2(xd)
    dg: float           # g_d'
    inverse: float      # n(g_d)
    inverse_rate: float     # n(g_d)'
    threshold: float    # g0

    @property
    def free(self):
        """F(g_d) = 1 - g_d n(g_d), the weight of x2e's own tracking (0 where |g_d| is at
        least the threshold)."""
        return gain_inverse.free_weight(self.g, self.threshold)


def channel(ref, t, xd, threshold):
    """The reference inputs and the x3 channel's gain at (t, xd).

    Parameters
    ----------
    ref : Reference
        The reference (eqs. 54, 56).
    t : float
        Time [s].
    xd : sequence of float
        The reference state.
    threshold : float
        The channel gain g0 [1/s] at and above which n(g_d) = 1/g_d (`t3nwr.channel`).

    Returns
    -------
    Channel
    """
    (u1d, du1d, _), (u2d, du2d, _) = ref.inputs(t)
    fx1, fx2 = ref.model.grad(xd[0], xd[1])
    g = u1d + fx2
    dg = du1d + ref.model.grad_x2_rate(xd[0], u1d)
    return Channel(u1d, du1d, u2d, du2d, fx1, fx2, g, dg, gain_inverse.inverse(g, threshold),
                   gain_inverse.inverse_slope(g, threshold) * dg, threshold)


def e3_rate_model(e, xd, u1, c):
    """The model of x3e' (eq. 28 without phi) from the known structure and the reference
    model's first-order expansion.

    Parameters
    ----------
    e : sequence of float
        The tracking error x - xd.
    xd : sequence of float
        The reference state.
    u1 : float
        The input u1 [1/s].
    c : Channel
        The reference inputs and gradients at xd.

    Returns
    -------
    float
        x2 u1 - x2d u1d + df/dx1 e1 + df/dx2 e2 [1/s].
    """
    return (xd[1] + e[1]) * u1 - xd[1] * c.u1d + c.fx1 * e[0] + c.fx2 * e[1]


class ReferenceAndIntegral:
    """The state z = [x1d, x2d, x3d, I] of a law with integral action on x3e (the SMC, the
    MPC): the reference of eq. 54 and I' = x3e.  A subclass sets ``self.ref``."""

    def initial_state(self, xd0):
        """The law's state at the start, z(0) = [xd(0), 0].

        Parameters
        ----------
        xd0 : sequence of float
            The reference state xd(0).

        Returns
        -------
        numpy.ndarray
        """
        return np.array([*xd0, 0.0])

    def derivatives(self, t, z, e, u):
        """The law's state rates with the sampled error and the inputs held.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The law's state.
        e : sequence of float
            The sampled tracking error.
        u : tuple of float
            The inputs applied (not used).

        Returns
        -------
        numpy.ndarray
            (xd' of eq. 54, I' = x3e).
        """
        return np.array([*self.ref.derivatives(t, z[:3]), e[2]])


# --- SMC ------------------------------------------------------------------------------------
@dataclass
class SMCParams:
    """The SMC baseline's gains (tuned, docs/baselines.md); each field's description is
    that of its FMU parameter.

    Parameters
    ----------
    x1_gain, x1_switching_gain, x1_boundary_layer : float
        k1 [1/s], K1 [1/s] and phi1 of the x1 channel.
    surface_gain, surface_integral_gain : float
        lambda [1/s] and lambda_i [1/s2] of the x2/x3 surface s2.
    reaching_gain, switching_gain, boundary_layer : float
        k2 [1/s], K2 [1/s] and phi2 of the x2/x3 reaching law.
    min_channel_gain : float
        The threshold g0 of the regularised inverse of g_d [1/s] (`t3nwr.channel`).
    """
    x1_gain: float = gain(5.0, "1/s", "x1 channel: linear gain k1 on the surface s1 = x1e")
    x1_switching_gain: float = gain(0.5, "1/s", "x1 channel: switching gain K1")
    x1_boundary_layer: float = gain(0.05, "1", "x1 channel: boundary layer of sat(s1/phi1)")
    surface_gain: float = gain(25.0, "1/s", "x3 surface gain lambda: s2 = x2e + n(g_d) "
                               "(lambda x3e + lambda_i int x3e)")
    surface_integral_gain: float = gain(25.0, "1/s2", "x3 surface integral gain lambda_i",
                                        "nonnegative")
    reaching_gain: float = gain(25.0, "1/s", "linear reaching gain k2 on s2")
    switching_gain: float = gain(1.0, "1/s", "switching gain K2 on s2")
    boundary_layer: float = gain(0.05, "1", "boundary layer of sat(s2/phi2)")
    min_channel_gain: float = gain(
        CHANNEL_THRESHOLD, "1/s", "channel gain g0 below which the surface's 1/g_d is "
        "regularised, going to 0 at g_d = 0")


class SMCController(ReferenceAndIntegral):
    """Conventional sliding-mode tracking control of the chained form (no estimator, no
    observer): linear surfaces, linear plus boundary-layer switching reaching laws.

        x1 channel:  s1 = x1e,  u1 = u1d - k1 s1 - K1 sat(s1 / phi1)
        x2/x3 channel: s2 = x2e + n(g_d) (lambda x3e + lambda_i I),  I' = x3e,
            u2 = u2d - n(g_d) (lambda x3e'_model + lambda_i x3e)
                 - n(g_d)' (lambda x3e + lambda_i I) - k2 s2 - K2 sat(s2 / phi2)
    with n(g_d) = 1/g_d where |g_d| >= min_channel_gain (`t3nwr.channel`).
    On s2 = 0, x3e' ~ -lambda x3e - lambda_i I + phi: the integral rejects the slow phi that
    a plain linear surface would leave as an offset phi / lambda.  The matched part
    lambda phi / g_d of s2' is up to 8 at the start, where |g_d| is smallest, and below the
    switching gain K2 = 1 after about 3.5 s; until then the linear term k2 s2 rejects it.

    z = [x1d, x2d, x3d, I].

    Parameters
    ----------
    params : SMCParams, optional
        The gains (default: the tuned ones).
    reference : Reference, optional
        The reference (default: the paper's).

    Raises
    ------
    ValueError
        If a gain is out of its range.
    """

    OUTPUTS = {"s1": ("1", "x1 sliding surface s1 = x1e"),
               "s2": ("1", "x2/x3 sliding surface s2")}

    def __init__(self, params=None, reference=None):
        self.p = validate(params or SMCParams())
        self.ref = reference or Reference()

    def control(self, t, z, e):
        """The inputs for a sampled error.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The law's state.
        e : sequence of float
            The sampled tracking error x - xd.

        Returns
        -------
        u1, u2 : float
            [1/s].
        outputs : dict
            The surfaces s1 and s2 (`OUTPUTS`).
        """
        p, xd, integral = self.p, z[:3], z[3]
        c = channel(self.ref, t, xd, p.min_channel_gain)
        s1 = e[0]
        u1 = c.u1d - p.x1_gain * s1 - p.x1_switching_gain * sat(s1 / p.x1_boundary_layer)
        lam, lam_i = p.surface_gain, p.surface_integral_gain
        surface = lam * e[2] + lam_i * integral
        s2 = e[1] + c.inverse * surface
        e3_dot = e3_rate_model(e, xd, u1, c)
        u2 = (c.u2d - c.inverse * (lam * e3_dot + lam_i * e[2]) - c.inverse_rate * surface
              - p.reaching_gain * s2 - p.switching_gain * sat(s2 / p.boundary_layer))
        return u1, u2, {"s1": s1, "s2": s2}


# --- T3-FLC ---------------------------------------------------------------------------------
@dataclass
class T3FLCParams:
    """The T3-FLC baseline's gains (tuned, docs/baselines.md); each field's description is
    that of its FMU parameter.

    Parameters
    ----------
    x1_gain : float
        k1 of the x1 channel [1/s].
    surface_gain : float
        lambda of the surface sigma [1/s].
    reaching_gain : float
        k2 [1/s].
    learning_rate : float
        gamma, the adaptation rate of the T3-FLS weights [1/s].
    fuzzy_parameter_bound : float
        The bound of each weight (projection).
    min_channel_gain : float
        The threshold g0 of the regularised inverse of g_d [1/s] (`t3nwr.channel`).
    """
    x1_gain: float = gain(5.0, "1/s", "x1 channel: u1 = u1d - k1 x1e")
    surface_gain: float = gain(10.0, "1/s", "x3 surface gain lambda: s = x2e + lambda n(g_d) x3e")
    reaching_gain: float = gain(25.0, "1/s", "linear reaching gain k2 on sigma")
    learning_rate: float = gain(125.0, "1/s", "adaptation rate gamma of the T3-FLS weights",
                                "nonnegative")
    fuzzy_parameter_bound: float = gain(100.0, "1/s", "bound of each T3-FLS weight (projection)")
    min_channel_gain: float = gain(
        CHANNEL_THRESHOLD, "1/s", "channel gain g0 below which the surface's 1/g_d is "
        "regularised, going to 0 at g_d = 0")


class T3FLCController:
    """Direct adaptive type-3 fuzzy control, no observer: the package's T3-FLS (fuzzy.py)
    learns the x3 channel's unknown part Delta = x3e' - x3e'_model (phi and the plant's
    departure from the reference model) online, by the Lyapunov rule of
    V = sigma^2 / 2 + |theta - theta*|^2 / (2 gamma), on the surface
        s = x2e + lambda n(g_d) x3e        (s = 0: x2e = -lambda x3e / g_d)
        u2 = u2d - lambda n(g_d) (x3e'_model + T3(x; theta)) - lambda n(g_d)' x3e
             - (k2 + g_d' n(g_d)) s
        theta' = gamma sigma Omega(x),  sigma = g_d s / lambda   (projected: |theta_i| <= bound)
    with n(g_d) = 1/g_d where |g_d| >= min_channel_gain (`t3nwr.channel`).  There
    sigma = x3e + g_d x2e / lambda, sigma' = -k2 sigma + Delta - T3 and
    V' = -k2 sigma^2 + approximation error.  Where g_d passes zero, s reduces to x2e and the
    learning signal sigma to 0: the weights hold while the channel has no authority.

    z = [x1d, x2d, x3d, theta...].

    Parameters
    ----------
    params : T3FLCParams, optional
        The gains (default: the tuned ones).
    fuzzy : T3FLS, optional
        The T3-FLS (default: ``T3FLS()``).
    reference : Reference, optional
        The reference (default: the paper's).

    Raises
    ------
    ValueError
        If a gain is out of its range.
    """

    OUTPUTS = {"sigma": ("1", "x2/x3 learning signal sigma = g_d s / lambda of the surface "
                              "s = x2e + lambda n(g_d) x3e"),
               "fuzzy_term": ("1/s", "the T3-FLS estimate of the unknown part of x3e'")}

    def __init__(self, params=None, fuzzy=None, reference=None):
        self.p = validate(params or T3FLCParams())
        self.fls = fuzzy or T3FLS()
        self.ref = reference or Reference()

    def initial_state(self, xd0):
        """The law's state at the start, z(0) = [xd(0), theta = 0].

        Parameters
        ----------
        xd0 : sequence of float
            The reference state xd(0).

        Returns
        -------
        numpy.ndarray
        """
        return np.concatenate([np.asarray(xd0, float), np.zeros(self.fls.n_params)])

    def _surface(self, t, z, e):
        """The channel, the surface s and the learning signal sigma at (t, z, e)."""
        c = channel(self.ref, t, z[:3], self.p.min_channel_gain)
        s = e[1] + self.p.surface_gain * c.inverse * e[2]
        return c, s, c.g * s / self.p.surface_gain

    def control(self, t, z, e):
        """The inputs for a sampled error.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The law's state.
        e : sequence of float
            The sampled tracking error x - xd.

        Returns
        -------
        u1, u2 : float
            [1/s].
        outputs : dict
            The surface sigma and the T3-FLS term [1/s] (`OUTPUTS`).
        """
        p, xd = self.p, z[:3]
        c, s, sigma = self._surface(t, z, e)
        u1 = c.u1d - p.x1_gain * e[0]
        fuzzy_term = self.fls.output(z[3:], xd + e)[0]
        lam = p.surface_gain
        u2 = (c.u2d - lam * c.inverse * (e3_rate_model(e, xd, u1, c) + fuzzy_term)
              - lam * c.inverse_rate * e[2] - (p.reaching_gain + c.dg * c.inverse) * s)
        return u1, u2, {"sigma": sigma, "fuzzy_term": fuzzy_term}

    def derivatives(self, t, z, e, u):
        """The law's state rates with the sampled error and the inputs held.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The law's state.
        e : sequence of float
            The sampled tracking error.
        u : tuple of float
            The inputs applied (not used).

        Returns
        -------
        numpy.ndarray
            (xd' of eq. 54, theta' = gamma sigma Omega, projected).
        """
        p, theta = self.p, z[3:]
        sigma = self._surface(t, z, e)[2]
        d_theta = p.learning_rate * sigma * self.fls.omega(z[:3] + e)
        d_theta[(np.abs(theta) >= p.fuzzy_parameter_bound) & (d_theta * theta > 0)] = 0.0
        return np.concatenate([self.ref.derivatives(t, z[:3]), d_theta])
