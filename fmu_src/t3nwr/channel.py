"""The x3 channel's gain along the reference and its regularised inverse.

Near the reference the x3 error obeys x3e' ~ g_d x2e + r with the channel gain
g_d = u1d + df/dx2(xd) of the reference model (eqs. 28, 54): x2e is the virtual control of
x3e, and every x2/x3 law in the package asks for x2e* = -r / g_d.  Where a reference makes
g_d pass through zero the x3 channel has no authority through x2e, and 1/g_d does not exist.

Each law therefore divides by g_d through one regularised inverse n(g) with threshold g0:

    n(g) = (1 - F(g)) / g,    F(g) = (1 - r^2)^3 for r = g / g0 in (-1, 1), 0 outside,

that is n(g) = 1/g for |g| >= g0 and n(g) = r (3 - 3 r^2 + r^4) / g0 below: odd, of the
sign of g, n(0) = 0, and twice continuously differentiable (n, n', n'' agree with 1/g's at
|g| = g0), so that the laws' surfaces and their first two rates stay continuous.  g n(g) =
1 - F(g) is the authority with which a law keeps asking x3e of x2e; the free weight F(g),
1 at g = 0, is handed to the x2 channel's own tracking: a surface x2e + n(g) (...) reduces
to x2e at g = 0, so the law brings x2 to the reference while the x3 channel has no
authority, and hands x3e back to x2e smoothly as |g_d| grows again.  Along the paper's
reference |g_d| >= 9: with any threshold below that, the laws are those of 1/g_d.
"""

# The default threshold g0 [1/s]: below the paper's |g_d| >= 9, so that the paper's case runs
# on 1/g_d, and large enough that the largest virtual control, 1.25 |r| / g0, stays within the
# x2 channel's reach (docs/paper-deviations.md, "The channel gain passes zero").
DEFAULT_THRESHOLD = 6.0


def inverse(g, g0):
    """The regularised inverse n(g) of the channel gain.

    Parameters
    ----------
    g : float
        The channel gain g_d [1/s].
    g0 : float
        The threshold [1/s] at and above which n(g) = 1/g; positive.

    Returns
    -------
    float
        n(g) [s]: 1/g where |g| >= g0, r (3 - 3 r^2 + r^4) / g0 with r = g / g0 below.
    """
    if abs(g) >= g0:
        return 1.0 / g
    r = g / g0
    return r * (3.0 - 3.0 * r * r + r ** 4) / g0


def divide(x, g, g0):
    """x divided by g through the regularised inverse: x / g where |g| >= g0, x n(g) below.

    Parameters
    ----------
    x : float
        The dividend.
    g, g0 : float
        As for `inverse`.

    Returns
    -------
    float
    """
    return x / g if abs(g) >= g0 else x * inverse(g, g0)


def free_weight(g, g0):
    """The weight F(g) = 1 - g n(g) that a law gives to x2e's own tracking.

    Parameters
    ----------
    g, g0 : float
        As for `inverse`.

    Returns
    -------
    float
        0 where |g| >= g0, (1 - r^2)^3 below: 1 at g = 0.
    """
    if abs(g) >= g0:
        return 0.0
    return (1.0 - (g / g0) ** 2) ** 3


def inverse_slope(g, g0):
    """dn/dg, the slope of `inverse`: dn/dt = inverse_slope(g, g0) g' along a path.

    Parameters
    ----------
    g, g0 : float
        As for `inverse`.

    Returns
    -------
    float
        -1/g^2 where |g| >= g0, (3 - 9 r^2 + 5 r^4) / g0^2 below [s^2].
    """
    if abs(g) >= g0:
        return -1.0 / (g * g)
    r2 = (g / g0) ** 2
    return (3.0 - 9.0 * r2 + 5.0 * r2 * r2) / (g0 * g0)
