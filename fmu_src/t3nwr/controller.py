"""The proposed controller as one ODE: dynamic extension, reference, observer and T3-FLS.

State z = [u1, u2, eta, x1d, x2d, x3d, phi_lag, x1_hat, x2_hat, theta...]:
    u1' = v1 (eq. 29, law 31),  u2' = v2 (law 46, repaired),  eta' (eq. 34),
    xd' (eqs. 54, 56),  phi_lag' = (phi_hat - phi_lag) / tau: a first-order filter whose
    output (phi_hat - phi_lag) / tau estimates phi_hat' for the x3e'' model,
    theta' = learning_rate * Omega * (y - f_hat) with y = f_hat + phi_hat
    (eq. 24 in continuous time; its Euler step of size h is eq. 24 with epsilon = rate * h),
    x1_hat' = u1 + l (x1 - x1_hat),  x2_hat' = u2 + l (x2 - x2_hat): a kinematic filter of the
    measured x1, x2 on the known structure x1' = u1, x2' = u2 of eq. 53, l =
    measurement_filter_rate (0: the law uses the raw measurement, as the paper).  The law's
    model terms multiply x1, x2 by gradients of f that reach 1e3 along the reference, so
    unfiltered measurement noise would enter x3' a thousandfold (docs/paper-deviations.md).

The T3-FLS estimates f.  By default it learns on top of the reference model's first-order
expansion about the reference state (`f_prior = "reference"`):
    f_hat(x) = f(xd) + grad f(xd) . (x - xd) + T3(x)
which uses only the reference model of eq. 54, never the plant's f (docs/paper-deviations.md).

The controller FMU's step is RK4 of this ODE over a communication step with the sampled
tracking error held.  `reference_step` is that step written plainly, RK4 of
`T3Law.evaluate`; `SampledStep` computes the same into buffers made once, with the
T3-FLS of two RK4 stages in one evaluation.  The tests pin the two to each other.
"""
from dataclasses import dataclass

import numpy as np

from .control import ControllerParams, x1_law, x23_law, printed_x23_law
from .fuzzy import T3FLS
from .model import Reference, reference_x3_rate
from . import channel, observer
from .integrate import rk4_over, substeps
from .paper import ETA_START, REFERENCE_X0, U1_START, U2_START

# where each entry of the state z lives (the module docstring says what each is): z[X1D],
# z[REFERENCE] for xd, z[THETA] for the T3-FLS's weights
U1, U2, ETA, X1D, X2D, X3D, PHI_LAG, X1_HAT, X2_HAT = range(9)
REFERENCE = slice(X1D, X3D + 1)
MEASUREMENT_FILTER = slice(X1_HAT, X2_HAT + 1)
N_FIXED = 9     # the state's entries before theta: u1, u2, eta, xd, phi_lag, x1_hat, x2_hat
THETA = slice(N_FIXED, None)


@dataclass
class InitialState:
    """The controller's initial values (the defaults: the paper scenario's).

    Parameters
    ----------
    u1 : float
        u1(0) [1/s] (section 5: 3).
    u2 : float
        u2(0) [1/s] (section 5: -2).
    eta : float
        The observer state eta(0) (section 5: 0.6).
    xd : tuple of float
        The reference state xd(0) (``t3nwr.paper.REFERENCE_X0``; the paper gives none).
    """
    u1: float = U1_START
    u2: float = U2_START
    eta: float = ETA_START
    xd: tuple = REFERENCE_X0


class T3Law:
    """The proposed controller's law as the right-hand side of one ODE, dz/dt = F(t, z, x).

    (The FMU that runs it is ``T3Controller``, fmu_src/t3_controller_fmu.py.)

    The state z lives outside this class (the FMU, the reference simulation), which holds
    only the law.  z = [u1, u2, eta, x1d, x2d, x3d, phi_lag, x1_hat, x2_hat, theta...]
    (see the module docstring).

    Parameters
    ----------
    params : ControllerParams, optional
        Gains and switches (default: ``ControllerParams()``, Table 1 and our choices).
    fuzzy : T3FLS, optional
        The T3-FLS that estimates f (default: ``T3FLS()``).
    reference : Reference, optional
        The reference of eqs. 54, 56 (default: ``Reference()``, the paper's).
    f_prior : {"reference", "none"}
        What the T3-FLS learns on top of: the reference model's first-order expansion about
        xd, or nothing (the paper's f_hat = T3(x)).

    Raises
    ------
    ValueError
        If a parameter is out of its range, or `f_prior` is neither value.
    """

    OUTPUTS = ("u1", "u2", "x1d", "x2d", "x3d", "e1", "e2", "e3", "s", "psi1", "psi2",
               "psi3", "f_hat", "phi_hat", "v1", "v2")

    def __init__(self, params=None, fuzzy=None, reference=None, f_prior="reference"):
        self.p = params or ControllerParams()
        self.p.validate()
        if f_prior not in ("reference", "none"):
            raise ValueError(f"f_prior must be 'reference' or 'none', not {f_prior!r}")
        self.f_prior = f_prior
        self.fls = fuzzy or T3FLS()
        self.ref = reference or Reference()
        self.n_state = N_FIXED + self.fls.n_params

    def initial_state(self, init=None, x0=None):
        """The initial state z(0).

        Parameters
        ----------
        init : InitialState, optional
            u1(0), u2(0), eta(0), xd(0) (default: the paper scenario's).
        x0 : sequence of float, optional
            The first measurement, where the filter of x1, x2 starts, and the observer with
            ``observer_starts_at_measurement`` (default: xd(0)).

        Returns
        -------
        numpy.ndarray
            z(0): phi_lag and theta at 0; eta(0) = x3(0) (s(0) = 0) with
            ``observer_starts_at_measurement``, else init.eta.
        """
        init = init or InitialState()
        x0 = init.xd if x0 is None else x0
        eta = x0[2] if self.p.observer_starts_at_measurement else init.eta
        z = np.zeros(self.n_state)
        z[:N_FIXED] = (init.u1, init.u2, eta, *init.xd, 0.0, x0[0], x0[1])
        return z

    def evaluate(self, t, z, x):
        """The ODE's right-hand side and the controller's outputs.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The controller state.
        x : sequence of float
            The measured plant state x1, x2, x3.

        Returns
        -------
        dz : numpy.ndarray
            dz/dt, a new array.
        outputs : dict
            The value of each of `OUTPUTS`: u1, u2 [1/s], xd, e = x - xd, s (eq. 33),
            psi1..psi3 (eq. 41), f_hat, phi_hat [1/s] (eq. 35), v1, v2 [1/s2] (eqs. 31, 46).
        """
        dz = np.empty_like(z)
        values = self.rates_into(t, z, x, dz)
        return dz, dict(zip(self.OUTPUTS, values))

    def rates_into(self, t, z, x, dz, error=None, om=None):
        """dz/dt into a given array, and the outputs' values (eqs. 24, 28, 31, 33-35, 41-47,
        54).

        Written in plain floats into preallocated arrays: the FMU calls it four times per
        RK4 step.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The controller state.
        x : sequence of float or None
            The measured plant state x1, x2, x3; None: the measurement is xd + error.
        dz : numpy.ndarray
            Receives dz/dt (z's length).
        error : sequence of float, optional
            With x None, the sampled tracking error e1, e2, e3 (SampledStep's).
        om : numpy.ndarray, optional
            The T3-FLS regressor at this state's `fuzzy_inputs`, when the caller has it.

        Returns
        -------
        tuple of float
            The values of `OUTPUTS`, in that order.
        """
        p = self.p
        u1, u2, eta, x1d, x2d, x3d, phi_lag, x1_hat, x2_hat = z[:N_FIXED].tolist()
        (u1d, du1d, _), (u2d, du2d, _) = self.ref.inputs(t)
        if x is None:
            m1, m2, m3 = x1d + error[0], x2d + error[1], x3d + error[2]
        else:
            m1, m2, m3 = float(x[0]), float(x[1]), float(x[2])
        y1, y2 = (x1_hat, x2_hat) if p.measurement_filter_rate > 0 else (m1, m2)
        e1, e2, e3 = y1 - x1d, y2 - x2d, m3 - x3d
        w1, w2 = u1 - u1d, u2 - u2d
        model = self.ref.model
        f_d = model.f(x1d, x2d)
        fx1_d, fx2_d = model.grad(x1d, x2d)

        # T3-FLS estimate of f (section 3) and the observer (eqs. 33-35)
        theta = z[THETA]
        if p.use_fuzzy:
            if om is None:
                om = self.fls.regressor((y1, y2, m3))
            t3 = float(theta.dot(om))                                          # eq. 17
        else:
            t3, om = 0.0, None
        prior = f_d + fx1_d * e1 + fx2_d * e2 if self.f_prior == "reference" else 0.0
        f_hat = prior + t3
        s = eta - m3
        phi_hat = observer.disturbance_estimate(s, p)
        d_eta = observer.eta_rate(phi_hat, f_hat, y2, u1)

        v1 = x1_law(e1, w1, du1d, p)
        lumped = f_hat + (phi_hat if p.feedforward_observer else 0.0)
        e3_dot = y2 * u1 - x2d * u1d + lumped - f_d                            # eq. 28
        g_u = u1 + fx2_d
        e3_ddot = g_u * w2 + (u2d + fx1_d) * w1 + y2 * (v1 - du1d) + e2 * du1d
        phi_rate = (phi_hat - phi_lag) / p.phi_filter_time
        if p.feedforward_observer:
            e3_ddot += phi_rate
        if p.printed_surface:
            v2, psi = printed_x23_law(e2, e3, w2, e3_dot, e3_ddot, du2d, p)
        else:
            # psi1 = n(g_d) x3e, n the regularised inverse of the x3 channel's gain: where g_d
            # passes zero the law hands x2e back to x2's own tracking.  The surfaces' rates
            # take g_d as frozen.
            g_d = u1d + fx2_d
            n = channel.inverse(g_d, p.min_channel_gain)
            free = channel.free_weight(g_d, p.min_channel_gain)
            v2, psi = x23_law(n * e3, n * e3_dot, n * e3_ddot, n * g_u + free, du2d, s, p,
                              free * e2, free * w2)

        rate = p.measurement_filter_rate      # the chained structure x1' = u1, x2' = u2 (eq. 53)
        # entries 3, 4, 5, 7, 8 as tracked_rates gives them (tested to the bit)
        dz[:N_FIXED] = (v1, v2, d_eta, u1d, u2d, reference_x3_rate(f_d, x2d, u1d),
                        phi_rate, u1 + rate * (m1 - x1_hat) if rate > 0 else 0.0,
                        u2 + rate * (m2 - x2_hat) if rate > 0 else 0.0)
        d_theta = dz[THETA]
        if om is None:
            d_theta[:] = 0.0
        else:
            np.multiply(om, p.learning_rate * phi_hat, out=d_theta)            # eq. 24
            # projection: a weight at the bound does not grow past it (bounded T3-FLS); no
            # weight can be there while the norm of theta is below the bound
            if theta.dot(theta) >= p.fuzzy_parameter_bound ** 2:
                d_theta[(np.abs(theta) >= p.fuzzy_parameter_bound) & (d_theta * theta > 0)] = 0.0
        return (u1, u2, x1d, x2d, x3d, m1 - x1d, m2 - x2d, e3, s, psi[0], psi[1], psi[2],
                f_hat, phi_hat, v1, v2)

    def fuzzy_inputs(self, x1d, x2d, x3d, x1_hat, x2_hat, error):
        """The T3-FLS inputs that `rates_into` takes from a state with these entries.

        Parameters
        ----------
        x1d, x2d, x3d : float
            The state's reference entries.
        x1_hat, x2_hat : float
            The state's filter entries.
        error : sequence of float
            The sampled tracking error; the measurement is xd + error.

        Returns
        -------
        tuple of float
            (y1, y2, m3): the filtered x1, x2 (or the measured ones without the filter) and
            the measured x3.
        """
        m3 = x3d + error[2]
        if self.p.measurement_filter_rate > 0:
            return x1_hat, x2_hat, m3
        return x1d + error[0], x2d + error[1], m3

    def tracked_rates(self, t, u1, u2, x1d, x2d, x1_hat, x2_hat, error):
        """The rates of the state entries that the T3-FLS's inputs come from.

        They need no T3-FLS, so that an RK4 stage's fuzzy inputs are known before the stage
        before it is evaluated (`SampledStep`).

        Parameters
        ----------
        t : float
            Time [s].
        u1, u2, x1d, x2d, x1_hat, x2_hat : float
            The state's entries.
        error : sequence of float
            The sampled tracking error; the measurement is xd + error.

        Returns
        -------
        tuple of float
            The rates of x1d, x2d, x3d (eq. 54), x1_hat, x2_hat (state entries 3, 4, 5, 7,
            8), as `rates_into` writes them.
        """
        (u1d, _, _), (u2d, _, _) = self.ref.inputs(t)
        x3d_rate = reference_x3_rate(self.ref.model.f(x1d, x2d), x2d, u1d)
        rate = self.p.measurement_filter_rate
        if rate > 0:
            return (u1d, u2d, x3d_rate, u1 + rate * (x1d + error[0] - x1_hat),
                    u2 + rate * (x2d + error[1] - x2_hat))
        return u1d, u2d, x3d_rate, 0.0, 0.0


def reference_step(law, t, z, x, h, max_step, lead):
    """The controller FMU's step written plainly: RK4 of the law with the error held.

    The tracking error is sampled once, e = x - xd(t + lead h), and held: inside the step the
    measurement is taken as xd(tau) + e, so that measurement and reference stay at the same
    instant while the reference moves (docs/paper-deviations.md, defect 7).  The step is
    classical RK4 of `T3Law.evaluate` over [t, t + h] by equal substeps of at most
    max_step (`t3nwr.integrate.rk4_over`).  `SampledStep.step` computes the same, to
    rounding, without allocating.

    Parameters
    ----------
    law : T3Law
        The control law.
    t : float
        Start of the step [s].
    z : numpy.ndarray
        The controller state at t.
    x : sequence of float
        The measured plant state x1, x2, x3.
    h : float
        The communication step [s].
    max_step : float
        The largest RK4 substep [s].
    lead : {0, 1}
        When x was measured: 0 at t, 1 at t + h.

    Returns
    -------
    numpy.ndarray
        The controller state at t + h, a new array.
    """
    xd = np.asarray(z[REFERENCE], float)
    if lead:
        xd = rk4_over(law.ref.derivatives, t, xd.copy(), h, max_step)
    error = np.asarray(x, float) - xd

    def rhs(tau, state):
        return law.evaluate(tau, state, state[REFERENCE] + error)[0]

    return rk4_over(rhs, t, np.asarray(z, float), h, max_step)


class SampledStep:
    """The controller FMU's step (t3_controller_fmu.py), fast: `reference_step` into buffers.

    RK4 of the law over [t, t + h] by equal substeps of at most max_step, with the tracking
    error sampled once, e = x - xd(t + lead h) for the measured x, so that inside the step the
    measurement is taken as xd(tau) + e: measurement and reference at the same instant while
    the reference moves (docs/paper-deviations.md, defect 7).  lead 0: x measured at t; 1: at
    t + h.

    The T3-FLS of two RK4 stages is one evaluation (T3FLS.workspace(2)), which costs little
    more than one (numpy's per-call cost is most of it).  A stage's fuzzy inputs are entries of
    y + c k, whose rates k the law writes without the T3-FLS (tracked_rates): so stage 2's
    inputs are known with stage 1's, and stage 4's with stage 3's.  The stage states are
    computed elementwise, so that the inputs computed ahead in floats are the stage's own, to
    the bit.

    outputs(t, z, x, h, max_step) evaluates the first stage of a step of h from (t, z) with
    lead 0 and keeps its rates and the T3-FLS of its second stage; step(..., first_kept=True)
    reuses them (the caller knows that t, z and x are the same).  Buffers are made once: a
    step allocates no arrays.

    Parameters
    ----------
    law : T3Law
        The control law; its state length and T3-FLS size the buffers.
    """

    def __init__(self, law):
        self.law = law
        self.rows = np.empty((5, law.n_state))     # y, k1, k2, k3, k4
        self.y, self.k = self.rows[0], list(self.rows[1:])
        self.stage = np.empty(law.n_state)
        self._first_pair, self._second_pair = law.fls.workspace(2), law.fls.workspace(2)
        self._ahead_dt = None       # the substep that the kept second stage's T3-FLS is for
        self._dt, self._combine = None, None

    def outputs(self, t, z, x, h=None, max_step=None):
        """The law's outputs at (t, z), kept for the step that follows.

        Evaluated where the first stage of ``step(t, z, x, h, max_step, 0)`` evaluates (at
        xd + (x - xd)), whose rates and second stage's T3-FLS are kept for that step.

        Parameters
        ----------
        t : float
            Time [s].
        z : numpy.ndarray
            The controller state.
        x : sequence of float
            The measured plant state x1, x2, x3 (three floats).
        h : float, optional
            The length of the coming step [s]; None: not known yet (nothing of the second
            stage is kept).
        max_step : float, optional
            The coming step's largest substep [s].

        Returns
        -------
        tuple of float
            The values of `T3Law.OUTPUTS`, with e_i = x_i - xd_i.
        """
        x1d, x2d, x3d = z[REFERENCE].tolist()
        error = (x[0] - x1d, x[1] - x2d, x[2] - x3d)
        self._ahead_dt = None if h is None else substeps(h, max_step)[1]
        values, _ = self._first_stage(t, z, error, self._ahead_dt)
        return values[:5] + error + values[8:]

    def step(self, t, z, x, h, max_step, lead, out, first_kept=False):
        """The controller state at t + h: `reference_step`, into a given array.

        Parameters
        ----------
        t : float
            Start of the step [s].
        z : numpy.ndarray
            The controller state at t (not changed).
        x : sequence of float
            The measured plant state x1, x2, x3 (three floats).
        h : float
            The communication step [s].
        max_step : float
            The largest RK4 substep [s].
        lead : {0, 1}
            When x was measured: 0 at t, 1 at t + h.
        out : numpy.ndarray
            Receives the state at t + h; not z.
        first_kept : bool
            The last `outputs` call was for this t, z and x: reuse what it kept (with lead 0
            only).

        Returns
        -------
        numpy.ndarray
            out.
        """
        law = self.law
        x1d, x2d, x3d = z[REFERENCE].tolist()
        if lead:
            x1d, x2d, x3d = rk4_over(law.ref.derivatives, t, z[REFERENCE].copy(), h, max_step)
        error = (x[0] - x1d, x[1] - x2d, x[2] - x3d)
        n, dt = substeps(h, max_step)
        if dt != self._dt:          # y + dt/6 (k1 + 2 k2 + 2 k3 + k4) as one product
            self._dt, self._combine = dt, np.array([1.0, dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0])
        y, k, stage, half = self.y, self.k, self.stage, 0.5 * dt
        # what outputs() kept is this step's at most: forgotten now, so that a step that
        # raises half way can not leave it to the next
        ahead_dt, self._ahead_dt = self._ahead_dt, None
        y[:] = z
        for i in range(n):
            ti = t + i * dt
            if i == 0 and first_kept and not lead:
                om2 = self._first_pair.omegas[1] if ahead_dt == dt else None
            else:
                om2 = self._first_stage(ti, y, error, dt)[1]
            self._next_stage(stage, y, k[0], half)
            law.rates_into(ti + half, stage, None, k[1], error, om2)
            self._next_stage(stage, y, k[1], half)
            om3, om4 = self._pair(self._second_pair, ti + half, stage, y, dt, error)
            law.rates_into(ti + half, stage, None, k[2], error, om3)
            self._next_stage(stage, y, k[2], dt)
            law.rates_into(ti + dt, stage, None, k[3], error, om4)
            if i == n - 1:
                self._combine.dot(self.rows, out)
            else:
                self._combine.dot(self.rows, stage)
                y[:] = stage
        return out

    def _first_stage(self, t, y, error, dt):
        """Stage 1 at (t, y) into k1, with the T3-FLS of stage 2 of a substep dt (None: not
        known); returns the OUTPUTS' values and stage 2's regressor (or None)."""
        if dt is None:
            return self.law.rates_into(t, y, None, self.k[0], error), None
        om1, om2 = self._pair(self._first_pair, t, y, y, 0.5 * dt, error)
        return self.law.rates_into(t, y, None, self.k[0], error, om1), om2

    def _pair(self, workspace, t, stage, y, c, error):
        """The T3-FLS at the stage (t, stage) and at the next, y + c k (k: this stage's
        rates), in one evaluation; (None, None) when the law has no T3-FLS."""
        law = self.law
        if not law.p.use_fuzzy:
            return None, None
        head = stage[:N_FIXED].tolist()
        b = head if stage is y else y[:N_FIXED].tolist()
        u1, u2, _, x1d, x2d, x3d, _, x1_hat, x2_hat = head
        r1d, r2d, r3d, r1_hat, r2_hat = law.tracked_rates(t, u1, u2, x1d, x2d, x1_hat, x2_hat,
                                                          error)
        here = law.fuzzy_inputs(x1d, x2d, x3d, x1_hat, x2_hat, error)
        ahead = law.fuzzy_inputs(b[X1D] + c * r1d, b[X2D] + c * r2d, b[X3D] + c * r3d,
                                 b[X1_HAT] + c * r1_hat, b[X2_HAT] + c * r2_hat, error)
        return workspace.regressors(here, ahead)

    @staticmethod
    def _next_stage(stage, y, k, c):
        """stage = c k + y, elementwise (what _pair computed ahead in floats)."""
        np.multiply(k, c, stage)
        np.add(stage, y, stage)
