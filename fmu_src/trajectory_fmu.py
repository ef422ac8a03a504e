"""Trajectory.fmu: a reference trajectory for a wheeled robot (t3nwr.trajectory) as an FMI
2.0 co-simulation slave: no inputs; the reference pose, twist and the twist's exact
derivatives at the instance's time, named as the robot controllers' reference inputs.
"""
import math

from pythonfmu import Fmi2Causality, Integer

from t3nwr_fmu.robot_fmu_base import ROBOT_EXPERIMENT, TRAJECTORY_OUTPUTS, BuiltBeforeInit
from t3nwr.trajectory import Stopping, curve

P, OUT = Fmi2Causality.parameter, Fmi2Causality.output
NEVER = 1e12        # stop_time's default: the reference never stops


class Trajectory(BuiltBeforeInit):
    """Reference trajectories: a circle, a figure-eight, a lane."""

    description = ("Reference trajectory of a wheeled robot (circle, figure-eight, lane): "
                   "pose, twist and the twist's derivatives")
    default_experiment = ROBOT_EXPERIMENT
    NUMPY_IN_STEP = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.shape = 0
        self.add_parameter("shape", Integer, "0: circle centred at the origin, from (size, 0) "
                           "heading pi/2; 1: figure-eight (Gerono, x = a sin(w t), "
                           "y = a sin(w t) cos(w t)); 2: lane y = A sin(2 pi x / 4 m)")
        self.size, self.speed, self.period = 0.0, 0.0, 0.0      # 0: the shape's own
        self.add_real("size", P, "m", "circle's radius, eight's a, lane's amplitude (0: the "
                      "shape's own, 2 m, 2 m, 0.5 m)")
        self.add_real("speed", P, "m/s", "circle's speed, lane's speed along x (0: 0.5 m/s)")
        self.add_real("period", P, "s", "time of one loop of the figure-eight (0: 40 s)")
        self.stop_time = NEVER
        self.add_real("stop_time", P, "s", "the time from which the reference stands still "
                      "(default 1e12 s: never)")
        for name, (unit, doc) in TRAJECTORY_OUTPUTS.items():
            self.add_real(name, OUT, unit, doc, getter=lambda name=name: self.output(name))
        self._at = (None, None)         # (time, the reference then): asked once per name

    def build(self):
        """The trajectory of the parameters; raises ValueError naming a bad one."""
        if not math.isfinite(self.stop_time):
            raise ValueError(f"parameter stop_time = {self.stop_time!r} is not finite")
        given = [None if value == 0 else value for value in (self.size, self.speed, self.period)]
        return Stopping(curve(self.shape, *given), self.stop_time)

    def configure(self):
        self._at = (None, None)
        try:
            self.model = self.build()
        except ValueError as exc:
            self.model = None
            return f"bad parameter: {exc}"
        return ""

    def output(self, name):
        if not self.ready():
            return math.nan
        if self._at[0] != self.time:
            self._at = (self.time, self.model.state(self.time))
        return getattr(self._at[1], name.removesuffix("_ref"))

    def advance(self, t, h):
        return ""

    def state_restored(self):
        self._at, self._built_for = (None, None), None
        self.model = self.build() if self.initialised and not self.fault else None
