"""Controller parameters (Table 1 and the values the paper leaves out) and the control laws.

x1 channel, eq. 31 (repaired): surface sigma = w1 + c1 sig(e1)^p1 with w1 = u1 - u1d, and
    v1 = u1d' - c1 p1 |e1|^(p1-1) w1 - k1 sig(sigma)^p1
(the paper prints 2 for c1 p1 = 3 and a bare x1e^-0.4; powers are sign-preserving and guarded).

x2/x3 channel, eqs. 41-47 (repaired): the printed first surface psi1 = x2e + x3e has
unstable zero dynamics (docs/paper-deviations.md, defect 1).  We take x3e as the output of the
chain x3e -> x2e -> u2 -> v2 (relative degree 3) and normalise it by the channel gain
g_d = u1d + df/dx2(xd) of the reference model (eq. 54), whose sign follows the true gain g
along the path, through its regularised inverse n(g_d) (channel.py: 1/g_d where |g_d| >= g0 =
min_channel_gain, going smoothly to 0 where g_d passes zero) and its free weight
F = 1 - g_d n(g_d) (0 where |g_d| >= g0, 1 at g_d = 0):
    psi1 = n(g_d) x3e
    psi2 = psi1' + F x2e + rho1 sig(psi1)^(a1/b1)
    psi3 = psi2' + rho2 sig(psi2)^(a2/b2)  (+ s_weight * s; the paper's + s, off by default)
with g_d frozen in the rates, and v2 = u2' makes psi3' = -delta psi3 - zeta sig(psi3)^(a3/b3)
(eq. 47).  Where |g_d| >= g0 this is psi1 = x3e / g_d; where g_d = 0, psi2 = x2e: the x2
channel tracks x2 while the x3 channel has no authority.  The derivatives come from the
estimator and the model:
    x3e'  = x2 u1 - x2d u1d + f_hat + phi_hat - f(xd)                (eq. 28; T3-FLS + observer)
    x3e'' = (u1 + df/dx2) x2e' + (u2d + df/dx1) x1e' + x2 (v1 - u1d') + x2e u1d'
            + phi_hat'  (the reference model's gradient at xd; phi_hat' from a first-order
            filter of time constant phi_filter_time; the drift of f_hat neglected)
    x3e''' = (u1 + df/dx2)(v2 - u2d') + terms neglected (the law's robustness covers them).
"""
from dataclasses import dataclass, fields

from .channel import DEFAULT_THRESHOLD, divide
from .powers import sig_pow, sig_pow_value, DEFAULT_GUARD


@dataclass
class ControllerParams:
    """The proposed controller's parameters: Table 1, and the values the paper leaves out.

    Parameters
    ----------
    k, mu, epsilon : float
        Observer gains of eqs. 33-35 (Table 1: 10, 2, 3); mu in [1/s].
    a0, b0 : float
        The observer's terminal power a0/b0 < 1 (Table 1: 3, 5).
    a1, b1, a2, b2 : float
        The surfaces' powers a1/b1, a2/b2 < 1 (eq. 41; Table 1: a1 = 5, b1 = 9, b2 = 7;
        a2 = 5 is ours).
    a3, b3 : float
        The reaching law's power a3/b3 < 1 (eq. 46; not in Table 1: 3, 5 are ours).
    rho1, rho2 : float
        Surface gains of eq. 41 [1/s] (Table 1: 3, 2).
    delta, zeta : float
        Reaching-law gains of eq. 46 [1/s] (Table 1: 5, 1.5).
    x1_surface_gain, x1_reaching_gain, x1_power : float
        The x1 law's c1, k1 [1/s] and p1 < 1 of eq. 31 (5, 4, 0.6).
    learning_rate : float
        The T3-FLS's rate in theta' = learning_rate Omega (y - f_hat) [1/s] (eq. 24 in
        continuous time; tuned, docs/baselines.md).
    phi_filter_time : float
        Time constant of the filter that estimates phi_hat' for the x3e'' model [s].
    power_guard : float
        Radius of the guard of the sign-preserving powers (`t3nwr.powers`).
    s_weight : float
        Weight of the paper's "+ s" in psi3 (eq. 41); 0 removes it
        (docs/paper-deviations.md, defect 3).
    min_channel_gain : float
        The threshold g0 [1/s] of the regularised inverse n(g_d) that the x3 surfaces divide
        by (`t3nwr.channel`): 1/g_d where |g_d| >= g0, going to 0 at g_d = 0
        (|g_d| >= 9 along the paper's reference).
    min_gain_ratio : float
        The threshold of the regularised inverse of the gain ratio g_u / g_d that the law
        divides by (about 1 near the path; `t3nwr.channel`).
    fuzzy_parameter_bound : float
        Bound of each T3-FLS weight, the projection of eq. 24 (nominally |theta| < 2.5).
    measurement_filter_rate : float
        Rate l of the kinematic filter of the measured x1, x2 [1/s]; 0: none (the paper).
    observer_starts_at_measurement : bool
        The observer state starts at the first measured x3, s(0) = 0 (True), or at the
        initial value eta(0) given (False: the paper's 0.6, section 5).
    feedforward_observer, use_fuzzy, printed_surface : bool
        Ablations: feed the observer's estimate forward; use the T3-FLS; the printed surface
        psi1 = x2e + x3e of eq. 41 instead of ours.
    """
    # Observer (eqs. 33-35), Table 1
    k: float = 10.0
    mu: float = 2.0
    epsilon: float = 3.0
    a0: float = 3.0
    b0: float = 5.0
    # Recursive terminal surfaces (eq. 41) and law (eq. 46), Table 1; a2, a3, b3 missing there
    a1: float = 5.0
    b1: float = 9.0
    a2: float = 5.0
    b2: float = 7.0
    a3: float = 3.0
    b3: float = 5.0
    rho1: float = 3.0
    rho2: float = 2.0
    delta: float = 5.0
    zeta: float = 1.5
    # x1 law, eq. 31: surface e2 + 5 sig(x1e)^0.6, reaching gain 4
    x1_surface_gain: float = 5.0
    x1_reaching_gain: float = 4.0
    x1_power: float = 0.6
    # T3-FLS learning (eq. 24) as a continuous rate: theta' = learning_rate * Omega * (y - f_hat);
    # this and phi_filter_time by the tuning of docs/baselines.md
    learning_rate: float = 12.5
    # Time constant of the filter that estimates phi_hat' for the x3e'' model [s]
    phi_filter_time: float = 0.02
    # Guard radius of the sign-preserving powers (powers.py)
    power_guard: float = DEFAULT_GUARD
    # The paper's "+ s" in psi3 (eq. 41); 0 removes it (docs/paper-deviations.md, defect 3)
    s_weight: float = 0.0
    # Threshold g0 of the regularised inverse of g_d (channel.py; |g_d| >= 9 on the paper's path)
    min_channel_gain: float = DEFAULT_THRESHOLD
    # Threshold of the regularised inverse of the gain ratio g_u / g_d (~1 near the path)
    min_gain_ratio: float = 0.1
    # Bound of each T3-FLS weight (projection of eq. 24; nominal |theta| stays below 2.5)
    fuzzy_parameter_bound: float = 100.0
    # Rate [1/s] of the kinematic filter of the measured x1, x2 (controller.py); 0: none
    measurement_filter_rate: float = 10.0
    # eta(0) = the first measured x3 (s(0) = 0), or the eta(0) given (docs/paper-deviations.md)
    observer_starts_at_measurement: bool = True
    # Ablations: feed the observer's estimate forward, use the T3-FLS, the printed surface
    feedforward_observer: bool = True
    use_fuzzy: bool = True
    printed_surface: bool = False

    def validate(self):
        """Check every parameter's range.

        Raises
        ------
        ValueError
            Naming the first parameter that is not a finite number, not positive where it
            must be, negative, or a power that is not below 1.
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                continue
            if not isinstance(v, (int, float)) or v != v or v in (float("inf"), float("-inf")):
                raise ValueError(f"parameter {f.name} = {v!r} is not a finite number")
        positive = ("k", "mu", "epsilon", "a0", "b0", "a1", "b1", "a2", "b2", "a3", "b3",
                    "rho1", "rho2", "delta", "zeta", "x1_surface_gain", "x1_reaching_gain",
                    "x1_power", "power_guard", "min_gain_ratio", "phi_filter_time", "min_channel_gain",
                    "fuzzy_parameter_bound")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name} = {getattr(self, name)} must be > 0")
        for a, b in (("a0", "b0"), ("a1", "b1"), ("a2", "b2"), ("a3", "b3")):
            if getattr(self, a) >= getattr(self, b):
                raise ValueError(f"parameter {a} = {getattr(self, a)} must be < {b} = "
                                 f"{getattr(self, b)} (terminal power {a}/{b} < 1)")
        if self.x1_power >= 1:
            raise ValueError(f"parameter x1_power = {self.x1_power} must be < 1")
        for name in ("learning_rate", "s_weight", "measurement_filter_rate"):
            if getattr(self, name) < 0:
                raise ValueError(f"parameter {name} = {getattr(self, name)} must be >= 0")


def x1_law(e1, w1, u1d_dot, p):
    """The x1 channel's law, v1 = u1' of eq. 31 (repaired).

    On the surface sigma = w1 + c1 sig(e1)^p1, v1 = u1d' - c1 p1 |e1|^(p1-1) w1
    - k1 sig(sigma)^p1 makes sigma' = -k1 sig(sigma)^p1.

    Parameters
    ----------
    e1 : float
        The tracking error x1e = x1 - x1d.
    w1 : float
        u1 - u1d [1/s].
    u1d_dot : float
        u1d' [1/s2].
    p : ControllerParams
        c1, k1, p1 and the power guard.

    Returns
    -------
    float
        v1 [1/s2].
    """
    g, dg, _ = sig_pow(e1, p.x1_power, p.power_guard)
    sigma = w1 + p.x1_surface_gain * g
    return (u1d_dot - p.x1_surface_gain * dg * w1
            - p.x1_reaching_gain * sig_pow_value(sigma, p.x1_power, p.power_guard))


def x23_law(e3, d1, d2, gain_ratio, u2d_dot, s, p, free_e2=0.0, free_w2=0.0):
    """The x2/x3 channel's law: v2 = u2' from the recursive terminal surfaces (eqs. 41-47,
    repaired).

    v2 makes psi3' = -delta psi3 - zeta sig(psi3)^(a3/b3) (eq. 47) on the surfaces of the
    module docstring.

    Parameters
    ----------
    e3 : float
        psi1 = n(g_d) x3e, n the channel gain's regularised inverse (`t3nwr.channel`).
    d1, d2 : float
        Its model derivatives n(g_d) x3e' [1/s] and n(g_d) x3e'' [1/s2].
    gain_ratio : float
        n(g_d) g_u + (1 - g_d n(g_d)), the coefficient of (v2 - u2d') in psi2''; g_u / g_d
        where |g_d| is at or above the threshold.  The law divides by it through the
        regularised inverse of threshold min_gain_ratio, which keeps its sign.
    u2d_dot : float
        u2d' [1/s2].
    s : float
        The observer surface s of eq. 33 (weighted by s_weight in psi3).
    p : ControllerParams
        The gains and powers.
    free_e2, free_w2 : float
        (1 - g_d n(g_d)) x2e and (1 - g_d n(g_d)) (u2 - u2d): the share of x2's own
        tracking in psi2 and psi2' where the channel gain is below the threshold (0 above).

    Returns
    -------
    v2 : float
        [1/s2].
    psi : tuple of float
        (psi1, psi2 [1/s], psi3 [1/s2]).
    """
    z0 = p.power_guard
    psi1 = e3
    q1, dq1, ddq1 = sig_pow(psi1, p.a1 / p.b1, z0)
    psi2 = d1 + free_e2 + p.rho1 * q1
    psi2_dot = d2 + free_w2 + p.rho1 * dq1 * d1
    q2, dq2, _ = sig_pow(psi2, p.a2 / p.b2, z0)
    psi3 = psi2_dot + p.rho2 * q2 + p.s_weight * s
    q3 = sig_pow_value(psi3, p.a3 / p.b3, z0)
    known = p.rho1 * (ddq1 * d1 * d1 + dq1 * d2) + p.rho2 * dq2 * psi2_dot
    # divided through the regularised inverse (channel.py): the ratio's sign is kept where
    # the actual gain g_u and g_d differ in sign, and 1/ratio stays bounded where it vanishes
    v2 = u2d_dot + divide(-p.delta * psi3 - p.zeta * q3 - known, gain_ratio, p.min_gain_ratio)
    return v2, (psi1, psi2, psi3)


def printed_x23_law(e2, e3, w2, e3_dot, e3_ddot_wo_v2, u2d_dot, p):
    """Ablation: the law on the printed surface psi1 = x2e + x3e (eq. 41).

    psi1 has relative degree 2 in v2, so psi2 = psi1' + rho1 sig(psi1)^(a1/b1) is driven by
    psi2' = -delta psi2 - zeta sig(psi2)^(a3/b3), the same reaching law.  Its zero dynamics
    x3e' ~ -g x3e diverge once g < 0 (docs/paper-deviations.md, defect 1).

    Parameters
    ----------
    e2, e3 : float
        The tracking errors x2e, x3e.
    w2 : float
        u2 - u2d [1/s].
    e3_dot : float
        The model's x3e' [1/s].
    e3_ddot_wo_v2 : float
        The model's x3e'' without its v2 term [1/s2].
    u2d_dot : float
        u2d' [1/s2].
    p : ControllerParams
        The gains and powers.

    Returns
    -------
    v2 : float
        [1/s2].
    psi : tuple of float
        (psi1, psi2 [1/s], 0).
    """
    z0 = p.power_guard
    psi1 = e2 + e3
    d1 = w2 + e3_dot
    q1, dq1, _ = sig_pow(psi1, p.a1 / p.b1, z0)
    psi2 = d1 + p.rho1 * q1
    q2 = sig_pow(psi2, p.a3 / p.b3, z0)[0]
    # psi2' = (v2 - u2d') + x3e'' + rho1 dq1 d1  =  -delta psi2 - zeta q2
    v2 = u2d_dot - e3_ddot_wo_v2 - p.rho1 * dq1 * d1 - p.delta * psi2 - p.zeta * q2
    return v2, (psi1, psi2, 0.0)
