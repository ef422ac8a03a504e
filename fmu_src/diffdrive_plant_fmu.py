"""DiffDrivePlant.fmu: a differential-drive robot (t3nwr.diffdrive) as an FMI 2.0
co-simulation slave: twist command in, pose out (docs/interface.md).

doStep(t, h) holds the command (v, omega) over the step, splits it into wheel speeds that
saturate at max_wheel_speed and lag by motor_time_constant, and integrates the robot by RK4
substeps of at most max_internal_step.  theta is given wrapped to (-pi, pi], as odometry gives
it.
"""
from dataclasses import fields
import math

import numpy as np
from pythonfmu import Fmi2Causality

from t3nwr_fmu.nwr_fmu_base import NWRSlave
from t3nwr_fmu.robot_fmu_base import ROBOT_EXPERIMENT
from t3nwr.diffdrive import DiffDrive, DiffDriveParams
from t3nwr.frames import wrap

P, IN, OUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
START = {"x_start": ("m", "initial position x"), "y_start": ("m", "initial position y"),
         "theta_start": ("rad", "initial heading")}
OUTPUTS = {"x": ("m", "position x"), "y": ("m", "position y"),
           "theta": ("rad", "heading, wrapped to (-pi, pi]"),
           "v_actual": ("m/s", "realised speed (after wheel limits, lag and slip)"),
           "omega_actual": ("rad/s", "realised turn rate"),
           "wheel_speed_right": ("rad/s", "right wheel speed"),
           "wheel_speed_left": ("rad/s", "left wheel speed")}


class DiffDrivePlant(NWRSlave):
    """Differential-drive robot with wheel limits, motor lag, slip and skid."""

    description = "Differential-drive wheeled robot: inputs v, omega; outputs the pose"
    default_experiment = ROBOT_EXPERIMENT
    STATE_ARRAYS = ("state",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, (unit, doc) in START.items():
            setattr(self, name, 0.0)
            self.add_real(name, P, unit, doc)
        for f in fields(DiffDriveParams):
            setattr(self, f.name, f.default)
            self.add_real(f.name, P, f.metadata["unit"], f.metadata["doc"])
        self.max_internal_step = 1e-3
        self.add_real("max_internal_step", P, "s", "largest RK4 substep inside a doStep")
        self.v, self.omega = 0.0, 0.0
        self.add_real("v", IN, "m/s", "commanded speed")
        self.add_real("omega", IN, "rad/s", "commanded turn rate")
        for i, (name, (unit, doc)) in enumerate(OUTPUTS.items()):
            self.add_real(name, OUT, unit, doc, getter=lambda i=i: self.output(i))
        self.state = np.zeros(5)
        self.robot = None

    def params(self):
        return DiffDriveParams(**{f.name: getattr(self, f.name) for f in fields(DiffDriveParams)})

    def configure(self):
        try:
            params = self.params()
        except ValueError as exc:
            return f"bad parameter: {exc}"
        for name in START:
            if not math.isfinite(getattr(self, name)):
                return f"bad parameter: {name} = {getattr(self, name)!r} is not finite"
        problem = self.step_size_problem()
        if problem:
            return problem
        self.robot = DiffDrive(params, (self.x_start, self.y_start, self.theta_start))
        self.state = self.robot.state
        return ""

    def output(self, i):
        if not self.initialised:            # the outputs follow the start values until then
            state = np.array([self.x_start, self.y_start, self.theta_start, 0.0, 0.0])
        else:
            state = self.state
        if i < 3:
            return wrap(float(state[2])) if i == 2 else float(state[i])
        if self.robot is None:
            return math.nan if self.initialised else 0.0
        w_right, w_left = state[3:5].tolist()
        if i < 5:
            return self.robot.body_twist(w_right, w_left)[i - 3]
        return w_right if i == 5 else w_left

    def advance(self, t, h):
        robot = self.robot
        robot.state = self.state.copy()
        robot.step(t, h, self.v, self.omega, self.max_internal_step)
        if not np.all(np.isfinite(robot.state)):
            return "the robot's state became non-finite"
        self.state = robot.state
        return ""

    def state_restored(self):
        if self.initialised and not self.fault:
            self.robot = DiffDrive(self.params())
        else:
            self.robot = None
