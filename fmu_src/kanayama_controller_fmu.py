"""KanayamaController.fmu: Kanayama et al.'s kinematic tracking law (t3nwr.kanayama), the
robot baseline, as an FMI 2.0 co-simulation slave with T3UnicycleController's variables.

The law has no state: its command is the law at the inputs set now (pose and reference at
the communication point t), held by the robot over the step.  It uses the reference's twist,
not its derivatives.  While an input it uses is not finite, the command is the last one of
finite inputs (doStep names the input and returns discard), so that with valid parameters
the robot is never sent NaN (with a bad parameter the outputs are NaN and every doStep is
discarded, naming it).
"""
from dataclasses import fields
import math

from pythonfmu import Fmi2Causality

from t3nwr_fmu.robot_fmu_base import RobotController
from t3nwr.kanayama import KanayamaParams, kanayama_twist

P = Fmi2Causality.parameter


class KanayamaController(RobotController):
    """Kanayama et al.'s tracking law: pose and reference in, twist out."""

    COMMAND_DEPENDS = ("x", "y", "theta", "x_ref", "y_ref", "theta_ref", "v_ref", "omega_ref")
    description = ("Kanayama et al.'s (1990) kinematic tracking controller for a wheeled "
                   "robot (pose and reference in, twist out)")

    STATE_ATTRS = ("held",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.held = (0.0, 0.0)          # the command of the last finite inputs
        for f in fields(KanayamaParams):
            setattr(self, f.name, f.default)
            self.add_real(f.name, P, f.metadata["unit"], f.metadata["doc"])
        self.add_robot_variables()

    def configure(self):
        try:
            self.model = KanayamaParams(**{f.name: getattr(self, f.name)
                                           for f in fields(KanayamaParams)})
        except ValueError as exc:
            self.model = None
            return f"bad parameter: {exc}"
        return ""

    def command(self):
        if not self.ready():
            return (math.nan, math.nan)
        r = self.reference_state()
        twist = kanayama_twist(self.pose(), (r.x, r.y, r.theta), r.v, r.omega, self.model)
        if math.isfinite(twist[0] + twist[1]):
            self.held = twist
        return self.held

    def advance(self, t, h):
        return ""

    def state_restored(self):
        self.model, self._built_for = None, None
        if self.initialised and not self.fault:
            self.configure()
