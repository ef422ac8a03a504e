"""Sign-preserving fractional powers with a guard at the origin.

Terminal sliding-mode laws use sig(z)^p = sign(z) |z|^p with 0 < p < 1 (paper eqs. 31, 34,
41, 46).  Its derivative p |z|^(p-1) is infinite at z = 0, which is the singular power
x1e^-0.4 of eq. 31.  Inside |z| < z0 we replace sig(z)^p by the odd cubic A z + B z^3 that
matches value and slope at z0, so the function is C1, monotone and its first and second
derivatives are bounded (guard documented in docs/paper-deviations.md).
"""
import math

DEFAULT_GUARD = 1e-3


def sig_pow(z, p, z0=DEFAULT_GUARD):
    """The guarded sign-preserving power sig(z)^p and its first two derivatives.

    sig(z)^p = sign(z) |z|^p (eqs. 31, 34, 41, 46); inside |z| < z0 (for p < 1) the odd
    cubic that matches it in value and slope at z0.

    Parameters
    ----------
    z : float
        The argument.
    p : float
        The power, > 0.
    z0 : float
        The guard radius.

    Returns
    -------
    g, dg, ddg : float
        sig(z)^p, its derivative and its second derivative at z.
    """
    a = abs(z)
    if a >= z0 or p >= 1.0:
        if a == 0.0:        # only when p >= 1: sig(z)^p is smooth at the origin
            return 0.0, (1.0 if p == 1.0 else 0.0), 0.0
        # plain floats and math: this runs several times per controller evaluation
        ap = a ** p
        return math.copysign(ap, z), p * ap / a, p * (p - 1.0) * ap / (a * z)
    lin, b = _guard_cubic(p, z0)
    return lin * z + b * z ** 3, lin + 3.0 * b * z * z, 6.0 * b * z


def sig_pow_value(z, p, z0=DEFAULT_GUARD):
    """The guarded sig(z)^p alone, ``sig_pow(z, p, z0)[0]``.

    The laws need only the value of most of their powers.

    Parameters
    ----------
    z : float
        The argument.
    p : float
        The power, > 0.
    z0 : float
        The guard radius.

    Returns
    -------
    float
        sig(z)^p, guarded.
    """
    a = abs(z)
    if a >= z0 or p >= 1.0:
        return math.copysign(a ** p, z)
    lin, b = _guard_cubic(p, z0)
    return lin * z + b * z ** 3


def _guard_cubic(p, z0):
    """(A, B) of the cubic A z + B z^3 that matches sig(z)^p in value and slope at z0."""
    return 0.5 * (3.0 - p) * z0 ** (p - 1.0), 0.5 * (p - 1.0) * z0 ** (p - 3.0)
