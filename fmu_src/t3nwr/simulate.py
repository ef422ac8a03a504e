"""Reference simulation: plant and controller integrated together in one process by
fixed-step RK4 (default h = 1e-3 s), with the plant state fed to the controller continuously."""
from dataclasses import dataclass
import math
import time

import numpy as np

from .controller import T3Controller
from .integrate import rk4_over, rk4_step
from .model import Plant

PAPER_X0 = (2.5, 0.5, 0.5)
# Table 2 of the paper: RMSE of x1e, x2e, x3e and execution time
PAPER_TABLE2 = {
    "predictive [39]": (1.0154, 0.2307, 0.5674, 0.1201),
    "T3-FLC [40]": (0.6974, 0.1570, 0.7954, 0.1221),
    "SMC [7]": (0.8064, 0.3145, 0.7874, 0.1101),
    "proposed": (0.5014, 0.0871, 0.4871, 0.1220),
}


@dataclass
class Result:
    time: np.ndarray
    columns: dict            # name -> array, one value per communication point
    wall_s: float
    ok: bool = True
    message: str = ""

    def rmse(self):
        with np.errstate(over="ignore"):
            return {f"x{i}e": float(np.sqrt(np.mean(self.columns[f"e{i}"] ** 2)))
                    for i in (1, 2, 3)}

    def max_abs_error(self, t_from=10.0):
        """Largest |e_i| over i = 1..3 from t_from on (NaN if the run ended before)."""
        late = self.time >= t_from
        if not self.ok or not late.any():
            return float("nan")
        return max(float(np.max(np.abs(self.columns[f"e{i}"][late]))) for i in (1, 2, 3))


COLUMNS = ("x1", "x2", "x3") + T3Controller.OUTPUTS


def simulate(controller=None, plant=None, x0=PAPER_X0, init=None, stop=20.0, step=1e-3,
             on_row=None):
    """Run the closed loop; returns a Result with plant states, controller outputs, errors.

    on_row(t, values) is called at every communication point with the values of COLUMNS, so a
    caller can stream results to disk while the run goes on.
    """
    ctrl = controller or T3Controller()
    plant = plant or Plant()
    n = int(round(stop / step))
    if n < 1 or not math.isclose(n * step, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"stop {stop} is not a whole number of steps {step}")
    y = np.concatenate([np.asarray(x0, float), ctrl.initial_state(init, x0)])

    def rhs(t, y):
        x, z = y[:3], y[3:]
        dz, out = ctrl.evaluate(t, z, x)
        return np.concatenate([plant.derivatives(t, x, out["u1"], out["u2"]), dz])

    names = COLUMNS
    data = np.full((n + 1, len(names)), np.nan)
    times = np.arange(n + 1) * step

    def record(k, t, y):
        _, out = ctrl.evaluate(t, y[3:], y[:3])
        data[k, :3] = y[:3]
        data[k, 3:] = [out[name] for name in T3Controller.OUTPUTS]
        if on_row is not None:
            t_out = time.perf_counter()
            on_row(t, data[k])
            io_s[0] += time.perf_counter() - t_out

    ok, message, last = True, "completed", n
    io_s = [0.0]       # time spent in on_row, kept out of wall_s (INTERFACE.md)
    start = time.perf_counter()
    record(0, 0.0, y)
    with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
        for k in range(n):
            try:
                y = rk4_step(rhs, times[k], y, step)
                if not np.all(np.isfinite(y)):
                    raise FloatingPointError("non-finite state")
                record(k + 1, times[k + 1], y)
            except (FloatingPointError, OverflowError) as exc:
                ok, message, last = False, f"diverged at t = {times[k]:.4f} s: {exc}", k
                break
    wall = time.perf_counter() - start - io_s[0]
    cols = {name: data[: last + 1, i] for i, name in enumerate(names)}
    return Result(times[: last + 1], cols, wall, ok, message)


def simulate_sampled(law, plant=None, x0=PAPER_X0, xd0=(2.0, 0.0, 0.0), stop=20.0, step=1e-3,
                     plant_step=2.5e-4):
    """A sampled-data baseline (baselines.py, mpc.py) in the loop of the FMUs under
    controller-first Gauss-Seidel: at each t_k the law samples e_k = x(t_k) - xd(t_k),
    computes u_k, integrates its states over the step with e_k and u_k held, and the plant
    is integrated over the step with u_k held (RK4 substeps of at most plant_step).
    Returns a Result with the plant state, xd, u and e at every communication point."""
    plant = plant or Plant()
    n = int(round(stop / step))
    x, z = np.asarray(x0, float), law.initial_state(xd0)
    data = np.full((n + 1, 11), np.nan)
    ok, message, last = True, "completed", n
    start = time.perf_counter()
    with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
        for k in range(n + 1):
            t = k * step
            e = x - z[:3]
            try:
                u1, u2, _ = law.control(t, z, e)
                data[k] = (*x, *z[:3], u1, u2, *e)
                if k == n:
                    break
                u = (u1, u2)
                z = rk4_over(lambda tau, zz: law.derivatives(tau, zz, e, u), t, z, step, step)
                x = rk4_over(lambda tau, xx: plant.derivatives(tau, xx, u1, u2), t, x, step,
                             plant_step)
                if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
                    raise FloatingPointError("non-finite state")
            except (FloatingPointError, OverflowError) as exc:
                ok, message, last = False, f"diverged at t = {t:.4f} s: {exc}", k - 1
                break
    wall = time.perf_counter() - start
    names = ("x1", "x2", "x3", "x1d", "x2d", "x3d", "u1", "u2", "e1", "e2", "e3")
    cols = {name: data[: last + 1, i] for i, name in enumerate(names)}
    return Result(np.arange(last + 1) * step, cols, wall, ok, message)
