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
    """k s + mu tanh(s) + epsilon sig(s)^(a0/b0): the observer's injection."""
    return p.k * s + p.mu * math.tanh(s) + p.epsilon * sig_pow_value(s, p.a0 / p.b0, p.power_guard)


def eta_rate(phi_hat, f_hat, x2, u1):
    """eta' of eq. 34 with f_hat cancelled: phi_hat of eq. 35 (the negated injection) plus
    the known part of x3'."""
    return phi_hat + f_hat + x2 * u1


def disturbance_estimate(s, p):
    """phi_hat of eq. 35."""
    return -correction(s, p)
