"""NWRPlant.fmu: the paper's chained-form robot (eq. 53, t3nwr.model.Plant) as an FMI 2.0
co-simulation slave.  Variable names follow docs/interface.md; the start values are the paper
scenario's (t3nwr.paper).

do_step(t, h) holds the inputs u1, u2 over the step (a zero-order hold, as FMI 2.0 does without
input derivatives) and integrates eq. 53 by RK4 substeps of at most `max_internal_step`, so the
communication step, not the plant solver, sets the co-simulation error.
"""
import math

import numpy as np
from pythonfmu import Fmi2Causality

from t3nwr_fmu.nwr_fmu_base import NWRSlave
from t3nwr.model import ChainedModel, Plant, paper_plus_sine
from t3nwr.paper import PLANT_X0, U1_START, U2_START

P, IN, OUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output

PARAMETERS = {   # name: (default, unit, description)
    "x1_start": (PLANT_X0[0], "1", "initial state x1(0)"),
    "x2_start": (PLANT_X0[1], "1", "initial state x2(0)"),
    "x3_start": (PLANT_X0[2], "1", "initial state x3(0)"),
    "disturbance_scale": (1.0, "1", "multiplies the disturbance of eq. 53 (1: the paper, 0: none)"),
    "f_linear": (-1.0, "1/s", "coefficient of x1 in f (eq. 53: -1)"),
    "f_coupling": (3.0, "1/s", "coefficient of x2 (1 - x1^2) in f (eq. 53: 3)"),
    "unmodelled_amplitude": (0.0, "1/s", "adds A sin(x1 + x2) tanh(x3 / 10) to x3'"),
    "sine_amplitude": (0.0, "1/s", "adds A sin(w t + phase) to the disturbance"),
    "sine_frequency": (0.0, "rad/s", "w of the added sine disturbance"),
    "sine_phase": (0.0, "rad", "phase of the added sine disturbance"),
    "max_internal_step": (2.5e-4, "s", "largest RK4 substep inside a doStep"),
}


class NWRPlant(NWRSlave):
    """Chained-form non-holonomic wheeled robot with the paper's disturbance."""

    description = "Chained-form wheeled robot of the paper (eq. 53): inputs u, outputs x"
    STATE_ARRAYS = ("state",)
    NUMPY_IN_STEP = False           # t3nwr.model.Plant.step works in plain floats

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, (default, unit, doc) in PARAMETERS.items():
            setattr(self, name, float(default))
            self.add_real(name, P, unit, doc)
        self.u1, self.u2 = U1_START, U2_START      # the controller's u(0) of section 5
        self.add_real("u1", IN, "1/s", "control input u1 (x1' = u1)")
        self.add_real("u2", IN, "1/s", "control input u2 (x2' = u2)")
        self.state = np.array(PLANT_X0, float)
        for i, name in enumerate(("x1", "x2", "x3")):
            self.add_real(name, OUT, "1", f"chained-form state {name} (eq. 53)",
                          getter=lambda i=i: self.output(i))
        self.plant = None

    def output(self, i):
        if not self.initialised:            # outputs follow the start values until then
            return getattr(self, f"x{i + 1}_start")
        return float(self.state[i])

    def stepped_outputs(self, vrs):
        return list(self.state)             # x1, x2, x3

    def configure(self):
        for name in PARAMETERS:
            if not math.isfinite(getattr(self, name)):
                return f"bad parameter: {name} = {getattr(self, name)!r} is not finite"
        if self.max_internal_step <= 0:
            return f"bad parameter: max_internal_step = {self.max_internal_step} must be > 0"
        self.plant = self.build_plant()
        self.state = np.array([self.x1_start, self.x2_start, self.x3_start], float)
        return ""

    def build_plant(self):
        return Plant(ChainedModel(linear=self.f_linear, coupling=self.f_coupling),
                     unmodelled_amplitude=self.unmodelled_amplitude,
                     disturbance=paper_plus_sine(self.disturbance_scale, self.sine_amplitude,
                                                 self.sine_frequency, self.sine_phase))

    def advance(self, t, h):
        x = self.plant.step(t, self.state, self.u1, self.u2, h, self.max_internal_step)
        if not math.isfinite(x[0] + x[1] + x[2]):     # (finite states beyond 1e307 may sum to inf)
            return "the plant state became non-finite"
        self.state = x
        return ""

    def state_restored(self):
        self.plant = self.build_plant() if self.initialised and not self.fault else None
