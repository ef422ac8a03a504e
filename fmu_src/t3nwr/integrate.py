"""Fixed-step classical Runge-Kutta integration of the controllers and the reference
simulation (the plant's step, t3nwr.model.Plant.step, is RK4 written out for eq. 53, and the
proposed controller's, t3nwr.controller.SampledStep, into buffers made once)."""
import math


def rk4_step(rhs, t, y, h):
    """One classical fourth-order Runge-Kutta step of y' = rhs(t, y).

    Parameters
    ----------
    rhs : callable
        ``rhs(t, y)``, the right-hand side; returns an array like y.
    t : float
        Start of the step [s].
    y : numpy.ndarray
        The state at t.
    h : float
        The step [s].

    Returns
    -------
    numpy.ndarray
        The state at t + h, a new array (local error O(h^5)).
    """
    k1 = rhs(t, y)
    k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = rhs(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def substeps(h, max_step):
    """How a step is cut into equal substeps of at most max_step.

    Parameters
    ----------
    h : float
        The step [s].
    max_step : float
        The largest substep [s]; a ratio h / max_step within 1e-9 above a whole number
        counts as that number (rounding of h).

    Returns
    -------
    n : int
        The fewest equal substeps, at least 1.
    dt : float
        Their length h / n [s].
    """
    n = max(1, math.ceil(h / max_step - 1e-9))
    return n, h / n


def rk4_over(rhs, t, y, h, max_step):
    """Integrate y' = rhs(t, y) over [t, t + h] by equal RK4 substeps of at most max_step.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, y)``, the right-hand side.
    t : float
        Start [s].
    y : numpy.ndarray
        The state at t.
    h : float
        The span [s].
    max_step : float
        The largest substep [s] (see `substeps`).

    Returns
    -------
    numpy.ndarray
        The state at t + h.
    """
    n, dt = substeps(h, max_step)
    for i in range(n):
        y = rk4_step(rhs, t + i * dt, y, dt)
    return y
