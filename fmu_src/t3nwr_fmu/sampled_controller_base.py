"""What the baseline controller FMUs share: a pythonfmu slave around a sampled-data law of
t3nwr (baselines.py, mpc.py).  Variable names follow docs/interface.md; the law's parameter
dataclass supplies the parameters, with their units and descriptions, and the start values
are the paper scenario's (t3nwr.paper).

doStep(t, h): the law samples the tracking error e_k = x - xd at the instant the input x was
measured, computes u_k, and integrates its own states over [t, t + h] with e_k and the
applied u held.  `input_sample_lead` says when x was measured:
  0 (at t: Jacobi, controller-first Gauss-Seidel, the FMI convention): u_k is computed at t
    from e(t) and is the output after the step, for the plant's step over [t, t + h];
  1 (at t + h: a master that steps the plant first): the step integrates with the error
    sampled at t (in the previous step) and the u already applied over [t, t + h], then
    samples e(t + h) and computes u at t + h from it, for the next interval.
Either way the law's states see, over each interval, the error sampled at its start: the same
discrete controller, shifted by the lead.
So the outputs u1, u2 are a zero-order hold: they change at doStep only, and do not depend
directly on the inputs.  Before the first step they hold the law at the start time.
"""
from dataclasses import fields
import math

import numpy as np
from pythonfmu import Fmi2Causality, Integer

from t3nwr_fmu.nwr_fmu_base import NWRSlave
from t3nwr.integrate import rk4_over
from t3nwr.paper import PLANT_X0, REFERENCE_X0

P, OUT = Fmi2Causality.parameter, Fmi2Causality.output
INPUTS = ("x1", "x2", "x3")


class SampledController(NWRSlave):
    """Base of the baseline controller FMUs; a subclass names LAW and PARAMS."""

    LAW = None        # the law's class: LAW(params) with OUTPUTS, ref, control, ...
    PARAMS = None     # its parameter dataclass (fields made with t3nwr.baselines.gain)
    STATE_ARRAYS = ("z", "held", "sample")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for f in fields(self.PARAMS):
            setattr(self, f.name, f.default)
            unit, doc = f.metadata["unit"], f.metadata["doc"]
            if isinstance(f.default, int):
                self.add_parameter(f.name, Integer, f"{doc} [{unit}]")
            else:
                self.add_real(f.name, P, unit, doc)
        for i, name in enumerate(("x1d_start", "x2d_start", "x3d_start")):
            setattr(self, name, REFERENCE_X0[i])
            self.add_real(name, P, "1", f"reference x{i + 1}d(0)")
        self.add_controller_variables(PLANT_X0)
        held = [("u1", "1/s", "control input u1 for the plant (held over a step)"),
                ("u2", "1/s", "control input u2 for the plant (held over a step)")]
        held += [(name, unit, doc) for name, (unit, doc) in self.LAW.OUTPUTS.items()]
        self.held_names = [name for name, _, _ in held]
        for k, (name, unit, doc) in enumerate(held):
            self.add_real(name, OUT, unit, doc, getter=lambda k=k: self.held_output(k))
        for i in range(3):
            self.add_real(f"x{i + 1}d", OUT, "1", f"reference x{i + 1}d (eqs. 54, 56)",
                          getter=lambda i=i: self.state_output(i))
            self.add_real(f"e{i + 1}", OUT, "1", f"tracking error x{i + 1} - x{i + 1}d",
                          getter=lambda i=i: self.state_output(i, error=True),
                          depends_on=(INPUTS[i],))
        self.law, self.z, self.held, self.sample = None, None, None, None
        self._configured_for = None

    # --- set-up ----------------------------------------------------------------------------
    def configure(self):
        values = {f.name: getattr(self, f.name) for f in fields(self.PARAMS)}
        try:
            law = self.LAW(self.PARAMS(**values), reference=self.reference())
        except ValueError as exc:
            self.law = None
            return f"bad parameter: {exc}"
        for name in ("x1d_start", "x2d_start", "x3d_start"):
            if not math.isfinite(getattr(self, name)):
                return f"bad parameter: {name} = {getattr(self, name)!r} is not finite"
        problem = self.controller_variables_problem()
        if problem:
            return problem
        z = law.initial_state((self.x1d_start, self.x2d_start, self.x3d_start))
        sample = self.measured() - z[:3]
        try:            # the outputs before the first step; bad inputs make them NaN
            with np.errstate(all="ignore"):
                held = self.control(law, self.time, z, sample)
        except Exception:       # noqa: BLE001 -- an escape here would fail the call
            held = np.full(len(self.held_names), np.nan)
        self.law, self.z, self.held, self.sample = law, z, held, sample
        return ""

    # --- outputs ---------------------------------------------------------------------------
    def measured(self):
        return np.array([self.x1, self.x2, self.x3])

    def ready(self):
        """True when the law exists; outputs asked for during initialisation build it once
        per set of parameter and input values."""
        if not self.initialised and not self.fault and self._configured_for != self.settings():
            self._configured_for = self.settings()
            if self.configure():
                self.law = None
        return self.law is not None

    def held_output(self, k):
        return float(self.held[k]) if self.ready() else math.nan

    def state_output(self, i, error=False):
        if not self.ready():
            return math.nan
        return float(self.measured()[i] - self.z[i]) if error else float(self.z[i])

    # --- stepping --------------------------------------------------------------------------
    @staticmethod
    def control(law, t, z, e):
        u1, u2, extra = law.control(t, z, e)
        return np.array([u1, u2, *(extra[name] for name in law.OUTPUTS)], float)

    def advance(self, t, h):
        law, x, max_step = self.law, self.measured(), self.max_internal_step

        def integrate(e, u):
            return rk4_over(lambda tau, z: law.derivatives(tau, z, e, u), t, self.z, h, max_step)

        if self.input_sample_lead == 0.0:
            sample = x - self.z[:3]
            held = self.control(law, t, self.z, sample)
            z = integrate(sample, held[:2])
        else:               # x was measured at t + h: compare with the reference there
            z = integrate(self.sample, self.held[:2])
            sample = x - z[:3]
            held = self.control(law, t + h, z, sample)
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(held))):
            return "the controller state became non-finite"
        self.z, self.held, self.sample = z, held, sample
        return ""

    def state_restored(self):
        if self.initialised and not self.fault and self.law is None:
            self.law = self.LAW(self.PARAMS(**{f.name: getattr(self, f.name)
                                               for f in fields(self.PARAMS)}),
                                reference=self.reference())
