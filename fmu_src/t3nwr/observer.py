"""Sliding-mode disturbance observer (paper eqs. 33-35).

s = eta - x3                                                       (33)
eta' = -k s - mu tanh(s) - epsilon sig(s)^(a0/b0) + f_hat + x2 u1     (34, repaired)
phi_hat = -k s - epsilon sig(s)^(a0/b0) - mu tanh(s)               (35, repaired)

so that s' = -(k s + mu tanh s + epsilon sig(s)^(a0/b0)) - phi with phi the part of
x3' - x2 u1 that f_hat misses, and phi_hat - phi = s' (eq. 40).  The printed eq. 34 does not
cancel f_hat and dominates it by -|f_hat| tanh(s) instead; with |f| ~ 2.4e4 that term is a
gain of 2.4e4 /s that no 1 ms step can integrate and it leaves s far from zero, so we cancel
f_hat, which the controller knows, and drop the domination (docs/paper-deviations.md).
"""
import math

from .powers import sig_pow_value


def correction(s, p):
    """The observer's injection, k s + mu tanh(s) + epsilon sig(s)^(a0/b0) (eqs. 34, 35).

    Parameters
    ----------
    s : float
        The observer surface s = eta - x3 (eq. 33).
    p : ControllerParams
        k, mu, epsilon, a0, b0 and the power guard.

    Returns
    -------
    float
        The injection [1/s].
    """
    return p.k * s + p.mu * math.tanh(s) + p.epsilon * sig_pow_value(s, p.a0 / p.b0, p.power_guard)


def eta_rate(phi_hat, f_hat, x2, u1):
    """eta' of eq. 34 (repaired): the negated injection plus the known part of x3'.

    f_hat, which the controller knows, is cancelled rather than dominated, so that
    s' = -correction(s) - phi with phi what f_hat misses (eq. 40).

    Parameters
    ----------
    phi_hat : float
        The disturbance estimate of eq. 35, -correction(s) [1/s].
    f_hat : float
        The estimate of f [1/s].
    x2 : float
        The measured x2.
    u1 : float
        The input u1 [1/s].

    Returns
    -------
    float
        eta' = phi_hat + f_hat + x2 u1 [1/s].
    """
    return phi_hat + f_hat + x2 * u1


def disturbance_estimate(s, p):
    """The disturbance estimate phi_hat of eq. 35 (repaired), -correction(s).

    Parameters
    ----------
    s : float
        The observer surface s = eta - x3 (eq. 33).
    p : ControllerParams
        The observer's gains.

    Returns
    -------
    float
        phi_hat [1/s]: the estimate of the part of x3' - x2 u1 that f_hat misses.
    """
    return -correction(s, p)
