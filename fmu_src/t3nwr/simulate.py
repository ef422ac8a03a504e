"""Reference simulation: plant and controller integrated together in one process.

`simulate` integrates the proposed controller (`t3nwr.controller.T3Law`) and the
plant of eq. 53 as one ODE by fixed-step RK4 (default h = 1e-3 s), with the plant state fed
to the controller continuously: the numbers every co-simulation is compared with.
`simulate_sampled` runs a sampled-data baseline (`t3nwr.baselines`, `t3nwr.mpc`) in the loop
of the FMUs under controller-first Gauss-Seidel.  The scenario's constants are those of
`t3nwr.paper`.
"""
from dataclasses import dataclass
import math
import time

import numpy as np

from .controller import T3Law
from .integrate import rk4_over, rk4_step
from .model import Plant
from .paper import PLANT_X0, REFERENCE_X0, STEP, STOP


@dataclass
class Result:
    """The record of one run: its rows and how it ended (its figures, such as the RMSE of
    Table 2, are the caller's to compute).

    Parameters
    ----------
    time : numpy.ndarray
        The communication points [s], from 0 to the last one reached.
    columns : dict
        Name -> numpy.ndarray of one value per communication point; the tracking errors are
        ``"e1"``, ``"e2"``, ``"e3"``.
    wall_s : float
        Wall-clock time of the integration [s], without the time spent in a caller's
        ``on_row``.
    ok : bool
        False when the run diverged before its end.
    message : str
        ``"completed"``, or where and why the run stopped.
    """
    time: np.ndarray
    columns: dict            # name -> array, one value per communication point
    wall_s: float
    ok: bool = True
    message: str = ""


# The columns of simulate's Result: the plant state, then the controller's outputs.
COLUMNS = ("x1", "x2", "x3") + T3Law.OUTPUTS


def simulate(controller=None, plant=None, x0=PLANT_X0, init=None, stop=STOP, step=STEP,
             on_row=None):
    """Run the proposed controller and the plant in closed loop, as one ODE.

    The state [x, z] of plant (eq. 53) and controller is integrated by RK4 with a fixed step;
    the controller sees the plant state at every stage (continuous coupling).  A
    floating-point overflow or invalid operation ends the run, with ``ok`` False.

    Parameters
    ----------
    controller : T3Law, optional
        The control law (default: ``T3Law()``, the paper's).
    plant : Plant, optional
        The plant (default: ``Plant()``, eq. 53).
    x0 : sequence of float
        Plant state x(0) (default ``t3nwr.paper.PLANT_X0``).
    init : InitialState, optional
        The controller's initial values (default: those of section 5 and
        ``t3nwr.paper.REFERENCE_X0``).
    stop : float
        End time [s]; must be a whole number of steps.
    step : float
        RK4 step and communication step [s].
    on_row : callable, optional
        ``on_row(t, values)`` at every communication point with the values of `COLUMNS`, so
        that a caller can stream results while the run goes on.

    Returns
    -------
    Result
        The plant states and controller outputs (`COLUMNS`) at every communication point.

    Raises
    ------
    ValueError
        If `stop` is not a whole number of steps.
    """
    ctrl = controller or T3Law()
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
        data[k, 3:] = [out[name] for name in T3Law.OUTPUTS]
        if on_row is not None:
            t_out = time.perf_counter()
            on_row(t, data[k])
            io_s[0] += time.perf_counter() - t_out

    ok, message, last = True, "completed", n
    io_s = [0.0]       # time spent in on_row, kept out of wall_s (docs/interface.md)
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


def simulate_sampled(law, plant=None, x0=PLANT_X0, xd0=REFERENCE_X0, stop=STOP, step=STEP,
                     plant_step=2.5e-4):
    """Run a sampled-data baseline in the loop of the FMUs (controller-first Gauss-Seidel).

    At each t_k the law samples e_k = x(t_k) - xd(t_k) and computes u_k; its states are
    integrated over the step with e_k and u_k held, and the plant (eq. 53) over the step with
    u_k held (zero-order hold), both by RK4.

    Parameters
    ----------
    law : SMCController, T3FLCController or MPCController
        The sampled-data law (``initial_state``, ``control``, ``derivatives``).
    plant : Plant, optional
        The plant (default: ``Plant()``, eq. 53).
    x0 : sequence of float
        Plant state x(0) (default ``t3nwr.paper.PLANT_X0``).
    xd0 : sequence of float
        Reference state xd(0) (default ``t3nwr.paper.REFERENCE_X0``).
    stop : float
        End time [s].
    step : float
        Control and communication step [s].
    plant_step : float
        Largest RK4 substep of the plant inside a step [s].

    Returns
    -------
    Result
        Columns x1, x2, x3, x1d, x2d, x3d, u1, u2, e1, e2, e3 at every communication point.
    """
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
