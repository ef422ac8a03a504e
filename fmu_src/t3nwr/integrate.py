"""Fixed-step classical Runge-Kutta integration of the controllers and the reference
simulation (the plant's step, t3nwr.model.Plant.step, is RK4 written out for eq. 53)."""
import math

import numpy as np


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


class RK4:
    """rk4_over for a state of n floats, into buffers made once: for the FMUs' hot path,
    which steps thousands of times a second.  rates_into(t, y, dy) writes y' into dy.

    y and the four stages' rates are the rows of one array, so that each stage's state
    y + c k and the step's y + dt/6 (k1 + 2 k2 + 2 k3 + k4) is one product with a row of
    weights (on arrays this small, numpy's per-call cost is most of the time)."""

    def __init__(self, n):
        self.rows = np.empty((5, n))        # y, k1, k2, k3, k4
        self.k = self.rows[1:]
        self.kj = list(self.k)              # the rows k[0] .. k[3], as views made once
        # each stage reads only the rows this step has written: a row left from an earlier
        # step (or never written) may hold anything, and 0 * inf is NaN
        self.heads = [self.rows[:m] for m in (2, 3, 4, 5)]
        self.stage = np.empty(n)
        self._dt, self._weights = None, None

    def over(self, rates_into, t, y, h, max_step, out, k1=None):
        """Integrate from t to t + h by equal substeps of at most max_step into out (not y).
        k1, if given, holds y' at (t, y), already evaluated by the caller (it may be the
        buffer self.kj[0] itself: then nothing is copied)."""
        n, dt = substeps(h, max_step)
        if dt != self._dt:
            half = 0.5 * dt
            self._dt, self._weights = dt, [np.array(w) for w in (   # rows of [y, k1, .., k4]
                [1.0, half], [1.0, 0.0, half], [1.0, 0.0, 0.0, dt],
                [1.0, dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0])]
        k, rows, stage = self.kj, self.rows, self.stage
        (w2, w3, w4, w_out), (r2, r3, r4, r5) = self._weights, self.heads
        rows[0] = y
        for i in range(n):
            ti = t + i * dt
            if i == 0 and k1 is not None:
                if k1 is not k[0]:
                    k[0][:] = k1
            else:
                rates_into(ti, rows[0], k[0])
            # positional outputs: numpy parses out= slower than it multiplies arrays this small
            w2.dot(r2, stage)
            rates_into(ti + 0.5 * dt, stage, k[1])
            w3.dot(r3, stage)
            rates_into(ti + 0.5 * dt, stage, k[2])
            w4.dot(r4, stage)
            rates_into(ti + dt, stage, k[3])
            if i == n - 1:
                w_out.dot(r5, out)
            else:                           # the next substep's y (not written over rows)
                w_out.dot(r5, stage)
                rows[0] = stage
        return out
