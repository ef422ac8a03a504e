"""Fixed-step classical Runge-Kutta integration of the controllers and the reference
simulation (the plant's step, t3nwr.model.Plant.step, is RK4 written out for eq. 53, and the
proposed controller's, t3nwr.controller.SampledStep, into buffers made once)."""
import math


def rk4_step(rhs, t, y, h):
    """One classical Runge-Kutta step of y' = rhs(t, y)."""
    k1 = rhs(t, y)
    k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = rhs(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def substeps(h, max_step):
    """(n, dt): the fewest equal substeps of at most max_step that make up h."""
    n = max(1, math.ceil(h / max_step - 1e-9))
    return n, h / n


def rk4_over(rhs, t, y, h, max_step):
    """Integrate y' = rhs(t, y) from t to t + h by equal RK4 substeps of at most max_step."""
    n, dt = substeps(h, max_step)
    for i in range(n):
        y = rk4_step(rhs, t + i * dt, y, dt)
    return y
