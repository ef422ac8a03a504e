"""The predictive baseline of Table 2 ([39]): linear time-varying MPC of the chained form
about the reference, with integral action, input bounds and a receding horizon, solved at
every control step by OSQP with warm starts.  A sampled-data law (see baselines.py).

Error model.  Linearising eq. 53 about the reference (eq. 54) with e = x - xd, w = u - ud:
    e1' = w1,  e2' = w2,  e3' = a31 e1 + a32 e2 + x2d w1 + phi,
    a31 = df/dx1(xd),  a32 = df/dx2(xd) + u1d      (the reference model's gradient)
plus the integral I' = e3, the state that makes the design offset-free against the slow,
unknown phi (which the MPC does not estimate).  What it assumes known: the chained structure,
the reference model and the reference inputs over the horizon (computed exactly); phi is
unknown, and the plant's own f enters only through the measured error.

Over each prediction interval of length T the model's matrix A is frozen at the interval's
midpoint; A is nilpotent (A^3 = 0), so the discretisation is exact for frozen A:
    Ad = I + A T + A^2 T^2 / 2,   Bd = (I T + A T^2 / 2 + A^2 T^3 / 6) B.
The QP over X_0..X_N (4 states each) and W_0..W_{N-1} (2 inputs each):
    min  sum_j X_j' Q X_j + W_j' R W_j + X_N' (q_N Q) X_N
    s.t. X_0 = (e, I),  X_{j+1} = Ad_j X_j + Bd_j W_j,  -u_limit - ud_j <= W_j <= u_limit - ud_j
Only the dynamics' values and the bounds change from one solve to the next, so the solver is
set up once and updated in place (the same sparsity pattern), and warm-started.  The
default weights are the result of the tuning of docs/baselines.md.
"""
from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse

from .baselines import ReferenceAndIntegral, gain, validate
from .model import Reference

NX, NU = 4, 2
QP_STATUS = {"solved": 1.0, "solved inaccurate": 2.0}     # anything else: the output is 0


@dataclass
class MPCParams:
    """The predictive baseline's settings (tuned, docs/baselines.md); each field's
    description is that of its FMU parameter.

    Parameters
    ----------
    horizon : int
        The prediction horizon N, in prediction intervals.
    prediction_step : float
        The length T of a prediction interval [s].
    weight_x1e, weight_x2e, weight_x3e : float
        The state weights Q on the tracking errors.
    weight_integral : float
        The state weight on the integral of x3e [1/s2].
    weight_u1, weight_u2 : float
        The input weights R on u - ud [s2].
    terminal_weight_factor : float
        q_N: the terminal weight is q_N Q.
    u1_limit, u2_limit : float
        The bounds on |u1|, |u2| [1/s].
    solver_tolerance : float
        OSQP's absolute and relative tolerance.
    solver_max_iterations : int
        OSQP's iteration limit per solve.
    """
    horizon: int = gain(25, "1", "prediction horizon N, in prediction intervals")
    prediction_step: float = gain(0.02, "s", "length T of a prediction interval")
    weight_x1e: float = gain(10.0, "1", "state weight on x1e", "nonnegative")
    weight_x2e: float = gain(10.0, "1", "state weight on x2e", "nonnegative")
    weight_x3e: float = gain(40.0, "1", "state weight on x3e", "nonnegative")
    weight_integral: float = gain(250.0, "1/s2", "state weight on the integral of x3e",
                                  "nonnegative")
    weight_u1: float = gain(1.0, "s2", "input weight on u1 - u1d")
    weight_u2: float = gain(1.0, "s2", "input weight on u2 - u2d")
    terminal_weight_factor: float = gain(10.0, "1", "terminal weight as a multiple of Q")
    u1_limit: float = gain(20.0, "1/s", "bound on |u1|")
    u2_limit: float = gain(20.0, "1/s", "bound on |u2|")
    solver_tolerance: float = gain(1e-6, "1", "OSQP absolute and relative tolerance")
    solver_max_iterations: int = gain(400, "1", "OSQP iteration limit per solve")


class MPCController(ReferenceAndIntegral):
    """Linear time-varying MPC of the chained form with integral action (see the module
    docstring); z = [x1d, x2d, x3d, I].

    Parameters
    ----------
    params : MPCParams, optional
        The settings (default: the tuned ones).
    reference : Reference, optional
        The reference (default: the paper's).

    Raises
    ------
    ValueError
        If a setting is out of its range or the horizon is not a whole number.
    """

    OUTPUTS = {"qp_iterations": ("1", "OSQP iterations of the last solve"),
               "qp_status": ("1", "last solve: 1 solved, 2 solved inaccurate, 0 failed "
                             "(u = ud then)")}

    def __init__(self, params=None, reference=None):
        self.p = validate(params or MPCParams())
        if int(self.p.horizon) != self.p.horizon:
            raise ValueError(f"parameter horizon = {self.p.horizon} must be a whole number")
        self.ref = reference or Reference()
        self.N = int(self.p.horizon)
        self._setup_solver()

    # --- the QP's fixed structure ------------------------------------------------------------
    def _x(self, j):
        """The QP column of X_j."""
        return NX * j

    def _w(self, j):
        """The QP column of W_j."""
        return NX * (self.N + 1) + NU * j

    def _setup_solver(self):
        """The QP's fixed structure, and OSQP set up on it once."""
        p, N = self.p, self.N
        n = NX * (N + 1) + NU * N
        q = np.array([p.weight_x1e, p.weight_x2e, p.weight_x3e, p.weight_integral])
        diag = np.concatenate([np.tile(q, N), p.terminal_weight_factor * q,
                               np.tile([p.weight_u1, p.weight_u2], N)])
        rows, cols = list(range(NX)), list(range(NX))          # X_0 = (e, I)
        for j in range(N):                # rows of X_{j+1} - Ad_j X_j - Bd_j W_j = 0
            r = NX * (j + 1) + np.repeat(np.arange(NX), NX + NX + NU)
            c = np.tile(np.r_[self._x(j) + np.arange(NX), self._x(j + 1) + np.arange(NX),
                              self._w(j) + np.arange(NU)], NX)
            rows += r.tolist()
            cols += c.tolist()
        m_eq = NX * (N + 1)
        rows += list(range(m_eq, m_eq + NU * N))                 # input bounds
        cols += [self._w(j) + i for j in range(N) for i in range(NU)]
        order = sparse.csc_matrix((np.arange(len(rows), dtype=float) + 1, (rows, cols)),
                                  shape=(m_eq + NU * N, n))
        self._perm = order.data.astype(int) - 1    # csc position -> our entry index
        self._n_eq = m_eq
        self._l = np.zeros(m_eq + NU * N)
        self._u = np.zeros(m_eq + NU * N)
        matrix = sparse.csc_matrix((self._matrix_data(0.0, (0.0, 0.0, 0.0)), order.indices,
                                    order.indptr), shape=order.shape)
        self.solver = osqp.OSQP()
        self.solver.setup(sparse.diags(diag).tocsc(), np.zeros(n), matrix, self._l, self._u, verbose=False, warm_starting=True,
                          eps_abs=p.solver_tolerance, eps_rel=p.solver_tolerance,
                          max_iter=int(p.solver_max_iterations), polishing=False)

    # --- one solve ---------------------------------------------------------------------------
    def _blocks(self, t, xd):
        """[-Ad_j | I | -Bd_j] for every interval j, as an (N, 4, 10) array."""
        N, T = self.N, self.p.prediction_step
        mid = (np.arange(N) + 0.5) * T
        x1, x2, u1, _ = self.ref.kinematics_ahead(t, xd[0], xd[1], mid)
        fx1, fx2 = self.ref.model.grad(x1, x2)
        a31, a32, b31 = fx1, fx2 + u1, x2
        ad = np.zeros((N, NX, NX))
        ad[:] = np.eye(NX)
        ad[:, 2, 0], ad[:, 2, 1] = a31 * T, a32 * T
        ad[:, 3, 0], ad[:, 3, 1], ad[:, 3, 2] = a31 * T * T / 2, a32 * T * T / 2, T
        bd = np.zeros((N, NX, NU))
        bd[:, 0, 0] = bd[:, 1, 1] = T
        bd[:, 2, 0], bd[:, 2, 1] = b31 * T + a31 * T * T / 2, a32 * T * T / 2
        bd[:, 3, 0], bd[:, 3, 1] = b31 * T * T / 2 + a31 * T ** 3 / 6, a32 * T ** 3 / 6
        eye = np.broadcast_to(np.eye(NX), (N, NX, NX))
        return np.concatenate([-ad, eye, -bd], axis=2)

    def _matrix_data(self, t, xd):
        """The constraint matrix's values at (t, xd), in the solver's (csc) order."""
        values = np.concatenate([np.ones(NX), self._blocks(t, xd).ravel(),
                                 np.ones(NU * self.N)])
        return values[self._perm]

    def control(self, t, z, e):
        """The inputs for a sampled error: the first input of the QP's solution.

        A failed solve, or a non-finite solution, gives u = ud (clipped to the bounds).

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The law's state.
        e : sequence of float
            The sampled tracking error x - xd.

        Returns
        -------
        u1, u2 : float
            [1/s], within the bounds.
        outputs : dict
            The solve's iterations and status (`OUTPUTS`).
        """
        p, N, xd = self.p, self.N, z[:3]
        x0 = np.array([e[0], e[1], e[2], z[3]])
        starts = np.arange(N) * p.prediction_step
        _, _, u1d, u2d = self.ref.kinematics_ahead(t, xd[0], xd[1], starts)
        ud = np.stack([u1d, u2d], axis=1).ravel()
        limit = np.tile([p.u1_limit, p.u2_limit], N)
        self._l[:NX] = self._u[:NX] = x0
        self._l[self._n_eq:], self._u[self._n_eq:] = -limit - ud, limit - ud
        self.solver.update(Ax=self._matrix_data(t, xd), l=self._l, u=self._u)
        result = self.solver.solve(raise_error=False)      # a failed solve: u = ud
        status = QP_STATUS.get(result.info.status, 0.0)
        w = result.x[self._w(0): self._w(0) + NU] if status else np.zeros(NU)
        if not np.all(np.isfinite(w)):
            w, status = np.zeros(NU), 0.0
        u1 = float(np.clip(ud[0] + w[0], -p.u1_limit, p.u1_limit))
        u2 = float(np.clip(ud[1] + w[1], -p.u2_limit, p.u2_limit))
        return u1, u2, {"qp_iterations": float(result.info.iter), "qp_status": status}
