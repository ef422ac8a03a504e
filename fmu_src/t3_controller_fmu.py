"""T3Controller.fmu: the paper's proposed controller (the law t3nwr.controller.T3Law) as an
FMI 2.0 co-simulation slave.  Variable names follow docs/interface.md; the start values are
the paper scenario's (t3nwr.paper).

do_step(t, h) integrates the controller's own states (u1, u2, eta, the reference xd, the
observer filter and the T3-FLS parameters) over [t, t + h] by RK4 substeps, holding the sampled
tracking error e_k = x_k - xd(t_k): inside the step the measurement is taken as
x(tau) = xd(tau) + e_k, so measurement and reference stay at the same instant while the
reference moves (docs/paper-deviations.md, defect 7).  `input_sample_lead` says when x_k was
measured: 0 at t (Jacobi, controller-first Gauss-Seidel: the FMI convention), 1 at t + h (a
master that steps the plant first and passes its new state to this step).  The step is
t3nwr.controller.SampledStep, whose plain form is t3nwr.controller.reference_step.
"""
from contextlib import nullcontext
from dataclasses import fields, replace
import math

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Integer

from t3nwr_fmu.nwr_fmu_base import NWRSlave
from t3nwr_fmu.t3_parameters import MAX_SETS, MIN_SETS, PARAMETERS, SWITCHES
from t3nwr.control import ControllerParams
from t3nwr.controller import (ETA, MEASUREMENT_FILTER, U1, U2, X1D, X2D, X3D, InitialState,
                             SampledStep, T3Law)
from t3nwr.fuzzy import T3FLS, T3FLSConfig
from t3nwr.paper import ETA_START, PLANT_X0, U1_START, U2_START

P, OUT = Fmi2Causality.parameter, Fmi2Causality.output
NO_CONTEXT = nullcontext()

INITIAL = {   # name: (InitialState field or xd index, unit, description)
    "u1_start": ("u1", "1/s", f"u1(0) (section 5: {U1_START:g})"),
    "u2_start": ("u2", "1/s", f"u2(0) (section 5: {U2_START:g})"),
    "eta_start": ("eta", "1", f"observer state eta(0) (section 5: {ETA_START:g}), with "
                  "observer_starts_at_measurement false"),
    "x1d_start": (0, "1", "reference x1d(0)"),
    "x2d_start": (1, "1", "reference x2d(0)"),
    "x3d_start": (2, "1", "reference x3d(0)"),
}
OUTPUTS = {
    "u1": ("1/s", "control input u1 for the plant"),
    "u2": ("1/s", "control input u2 for the plant"),
    "x1d": ("1", "reference x1d (eqs. 54, 56)"),
    "x2d": ("1", "reference x2d (eqs. 54, 56)"),
    "x3d": ("1", "reference x3d (eqs. 54, 56)"),
    "e1": ("1", "tracking error x1 - x1d"),
    "e2": ("1", "tracking error x2 - x2d"),
    "e3": ("1", "tracking error x3 - x3d"),
    "s": ("1", "observer surface s = eta - x3 (eq. 33)"),
    "psi1": ("1", "first sliding surface (eq. 41, repaired: n(g_d) x3e, which is x3e / g_d "
                      "where |g_d| >= min_channel_gain)"),
    "psi2": ("1/s", "second sliding surface (eq. 41)"),
    "psi3": ("1/s2", "third sliding surface (eq. 41)"),
    "f_hat": ("1/s", "estimate of f: reference-model prior plus T3-FLS"),
    "phi_hat": ("1/s", "observer's disturbance estimate (eq. 35)"),
    "v1": ("1/s2", "u1' from the x1 law (eq. 31)"),
    "v2": ("1/s2", "u2' from the x2/x3 law (eq. 46, repaired)"),
}
# where the outputs that are states sit in the law's state vector z = [u1, u2, eta, xd, ...]
STATE_OUTPUTS = {"u1": U1, "u2": U2, "x1d": X1D, "x2d": X2D, "x3d": X3D}
ERROR_OUTPUTS = {"e1": X1D, "e2": X2D, "e3": X3D}    # e_i = x_i - z[entry]


class T3Controller(NWRSlave):
    """Observer-based type-3 fuzzy terminal sliding-mode tracking controller."""

    description = ("Observer-based type-3 fuzzy terminal sliding-mode controller for the "
                   "chained-form wheeled robot (inputs x, outputs u)")
    STATE_ARRAYS = ("z",)
    STATE_ATTRS = ("filter_started", "start_time")
    NUMPY_IN_STEP = False      # advance() refuses a non-finite state: no numpy error state

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults, init = ControllerParams(), InitialState()
        for name, (unit, doc) in PARAMETERS.items():
            setattr(self, name, float(getattr(defaults, name)))
            self.add_real(name, P, unit, doc)
        for name, doc in SWITCHES.items():
            setattr(self, name, bool(getattr(defaults, name)))
            self.add_parameter(name, Boolean, doc)
        for name, (field, unit, doc) in INITIAL.items():
            setattr(self, name, float(init.xd[field] if isinstance(field, int)
                                      else getattr(init, field)))
            self.add_real(name, P, unit, doc)
        self.fuzzy_sets_per_input = T3FLSConfig().sets_per_input
        self.add_parameter("fuzzy_sets_per_input", Integer,
                           "fuzzy sets per input of the T3-FLS, evenly spread over the "
                           f"scenario's ranges ({MIN_SETS}..{MAX_SETS}; rules: its cube)")
        self.add_controller_variables(PLANT_X0)
        for name, (unit, doc) in OUTPUTS.items():
            self.add_real(name, OUT, unit, doc, getter=lambda name=name: self.output(name),
                          depends_on=() if name in STATE_OUTPUTS else ("x1", "x2", "x3"))
        self.law, self.z, self._cache = None, None, (None, None)
        self._output_of_vr = {vr: v.name for vr, v in self.vars.items() if v.name in OUTPUTS}
        self._output_vrs = set(self._output_of_vr)
        self._unevaluated_vrs = {vr for vr, name in self._output_of_vr.items()
                                 if name in STATE_OUTPUTS or name in ERROR_OUTPUTS}
        self._positions = {}            # tuple of output vrs -> _output_positions(vrs)
        self._stepped_index = [STATE_OUTPUTS[name] for name in OUTPUTS if name in STATE_OUTPUTS]
        self.filter_started = False
        self._configured_for = None     # settings() the law was last built from, before init
        self._last_h = None             # the last step's length: the next is likely the same

    # --- set-up ----------------------------------------------------------------------------
    def params(self):
        values = {f.name: getattr(self, f.name) for f in fields(ControllerParams)}
        return replace(ControllerParams(), **values)

    def build_law(self):
        """The law of the parameters; raises ValueError naming a bad one."""
        n = self.fuzzy_sets_per_input
        if not MIN_SETS <= n <= MAX_SETS:
            raise ValueError(f"parameter fuzzy_sets_per_input = {n} must be in "
                             f"{MIN_SETS}..{MAX_SETS}")
        return T3Law(self.params(), fuzzy=T3FLS(T3FLSConfig(sets_per_input=n)),
                          reference=self.reference())

    def configure(self):
        """Validate the parameters, build the law and the initial state."""
        try:
            law = self.build_law()
            init = self.initial_values()
        except ValueError as exc:
            self.law = None
            return f"bad parameter: {exc}"
        problem = self.controller_variables_problem()
        if problem:
            return problem
        self.law, self.z = law, law.initial_state(init, self.measured())
        self.filter_started = False
        self._make_buffers()
        return ""

    def _make_buffers(self):
        """What a step works in, made once: the step allocates no arrays."""
        # keeps what the outputs' evaluation is for the step; none without a law (a state
        # restored from a refused initialisation, which neither steps nor evaluates)
        self._step = SampledStep(self.law) if self.law is not None else None
        self._z_next = np.empty_like(self.z)
        self._ones = np.ones_like(self.z)
        self._cache = (None, None)

    def initial_values(self):
        values = [getattr(self, name) for name in INITIAL]
        for name, value in zip(INITIAL, values):
            if not math.isfinite(value):
                raise ValueError(f"parameter {name} = {value!r} is not a finite number")
        return InitialState(u1=values[0], u2=values[1], eta=values[2], xd=tuple(values[3:]))

    # --- outputs ---------------------------------------------------------------------------
    def measured(self):
        return np.array([self.x1, self.x2, self.x3])

    def output(self, name):
        """Outputs at the instance's time for the inputs set now (valid from
        exitInitializationMode on; NaN while the parameters are bad)."""
        if not self.initialised and not self.fault and self._configured_for != self.settings():
            # outputs requested during initialisation: build the law once per set of values
            if self.configure():
                return math.nan
            self._configured_for = self.settings()
        if self.law is None:
            return math.nan
        if name in STATE_OUTPUTS:            # states and errors need no evaluation
            return float(self.z[STATE_OUTPUTS[name]])
        if name in ERROR_OUTPUTS:
            entry = ERROR_OUTPUTS[name]
            return getattr(self, f"x{name[1]}") - float(self.z[entry])
        return self.evaluated_outputs()[T3Law.OUTPUTS.index(name)]

    def evaluated_outputs(self):
        """The OUTPUTS' values (a list in T3Law.OUTPUTS' order) at the instance's time
        and inputs, from one evaluation of the law where the next step's first stage
        evaluates (kept until time, inputs or state change; a step of the last step's length
        reuses it)."""
        key = (self.time, self.x1, self.x2, self.x3)
        if self._cache[0] != key:
            # non-finite inputs give NaN outputs, quietly (do_step names the input); entering
            # numpy's error state costs more than the check, so finite ones go without
            finite = math.isfinite(self.x1 + self.x2 + self.x3)
            with NO_CONTEXT if finite else np.errstate(all="ignore"):
                values = self._step.outputs(self.time, self.z, key[1:], self._last_h,
                                            self.max_internal_step)
            self._cache = (key, list(values))
        return self._cache[1]

    def _get_reals(self, vrs):
        """Outputs asked together (what a master does every step) take one look-up each."""
        if not (self.initialised and self.law is not None):
            return super()._get_reals(vrs)
        positions = self._positions.get(tuple(vrs))
        if positions is None:
            positions = self._output_positions(vrs)
            if len(self._positions) < 64:       # a master asks for a few sets, again and again
                self._positions[tuple(vrs)] = positions
        if positions is False:
            return super()._get_reals(vrs)
        where, evaluate = positions
        if not evaluate:                # states and errors need no evaluation
            return [self.output(self._output_of_vr[vr]) for vr in vrs]
        values = self.evaluated_outputs()
        if where is None:               # all of them, in order (pythonfmu only reads the list)
            return values
        return [values[i] for i in where]

    def _output_positions(self, vrs):
        """(where in T3Law.OUTPUTS each of vrs is, None if they are all of them in
        order; whether they need an evaluation), or False if vrs are not all outputs."""
        names = self._output_of_vr
        if not self._output_vrs.issuperset(vrs):
            return False
        where = [T3Law.OUTPUTS.index(names[vr]) for vr in vrs]
        return (None if where == list(range(len(T3Law.OUTPUTS))) else where,
                not self._unevaluated_vrs.issuperset(vrs))

    def stepped_outputs(self, vrs):
        head = self.z[:X3D + 1].tolist()
        return [head[i] for i in self._stepped_index]   # u1, u2, x1d, x2d, x3d

    # --- stepping --------------------------------------------------------------------------
    def time_after(self, t, h):
        """The instance's time after a step of h from t: start + (k + 1) h where t is on
        the grid start + k h, which a master that counts its communication points so passes
        next (ours, FMPy's simulate_fmu), else t + h, which a master that sums its steps
        passes.  The two differ by rounding only.  The outputs read at a communication point
        are evaluated at this time, and the next step reuses that evaluation only where it
        starts at it: so it does at every step of the first kind of master, and at all but
        a few of the second (whose sum leaves the grid early)."""
        k = round((t - self.start_time) / h)
        if self.start_time + k * h == t:
            return self.start_time + (k + 1) * h
        return t + h

    def advance(self, t, h):
        x = (self.x1, self.x2, self.x3)
        if not self.filter_started:     # the measurement filter starts at the first sample
            self.z[MEASUREMENT_FILTER] = x[:2]
            if self.law.p.observer_starts_at_measurement:      # and the observer, s(0) = 0
                self.z[ETA] = x[2]
            self.filter_started = True
            self._cache = (None, None)
        lead = self.input_sample_lead
        # with lead 0 the first RK4 stage is where the outputs were evaluated, if they were
        # evaluated at this very t (time_after): the stage's rates depend on t, so a reuse
        # at a t only as close as masters' clocks agree (k h against t_prev + h) would make
        # the step depend on whether the master read the outputs before it
        key = self._cache[0]
        reuse = not lead and key == (t, *x)
        try:
            z = self._step.step(t, self.z, x, h, self.max_internal_step, lead, self._z_next,
                                reuse)
        finally:                # what the outputs' evaluation kept is gone, even if it raised
            self._cache = (None, None)
        # a floating-point error shows as a NaN or inf in z, and so in this sum (which
        # overflows only for a state beyond 1e306)
        if not math.isfinite(z.dot(self._ones)):
            return "the controller state became non-finite"
        self.z, self._z_next = z, self.z
        self._last_h = h
        return ""

    def state_restored(self):
        self.law = (self.build_law() if self.initialised and not self.fault else None)
        if self.z is not None:
            self._make_buffers()
        self._cache = (None, None)
