"""T3UnicycleController.fmu: the proposed controller for a wheeled robot (t3nwr.unicycle), as
an FMI 2.0 co-simulation slave: pose and reference in, twist out (docs/interface.md).

The law is T3Controller's (the T3-FLS, the observer, the terminal sliding-mode laws), in the
chained form of the robot's pose in the frame of the reference's pose at each sample.
doStep(t, h) samples the pose and the reference at t and integrates the controller over
[t, t + h] by RK4 substeps; its command (v, omega) is a state, changed by doStep only, and
held by the robot over the next step.
"""
from dataclasses import fields, replace
import math

from pythonfmu import Boolean, Fmi2Causality, Integer

from robot_fmu_base import RobotController
from t3_parameters import PARAMETERS, SWITCHES
from t3nwr.control import ControllerParams
from t3nwr.unicycle import TurnInPlace, TwistLimits, UnicycleT3, robot_fuzzy, robot_params

P = Fmi2Causality.parameter
MIN_SETS, MAX_SETS = 2, 9
ROBOT_UNITS = {"min_channel_gain": "m/s"}       # the chained form's channel gain is v_r
TURN_NAMES = {"above": "turn_in_place_above", "until": "turn_in_place_until",
              "gain": "turn_in_place_gain"}
# the T3Controller parameters that do not apply: its chained form has no measurement filter
# worth having here (f = 0) and no observer start value of its own
LEFT_OUT = {"measurement_filter_rate"}


class T3UnicycleController(RobotController):
    """Observer-based type-3 fuzzy terminal sliding-mode tracking controller for a
    wheeled robot."""

    description = ("Observer-based type-3 fuzzy terminal sliding-mode controller for a "
                   "wheeled robot (pose and reference in, twist out)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = robot_params()
        for name, (unit, doc) in PARAMETERS.items():
            if name in LEFT_OUT:
                continue
            setattr(self, name, float(getattr(defaults, name)))
            self.add_real(name, P, ROBOT_UNITS.get(name, unit), doc)
        for name, doc in SWITCHES.items():
            if name == "observer_starts_at_measurement":
                continue        # the law always starts at the measurement here
            setattr(self, name, bool(getattr(defaults, name)))
            self.add_parameter(name, Boolean, doc)
        for dataclass, names in ((TwistLimits, None), (TurnInPlace, TURN_NAMES)):
            for f in fields(dataclass):
                name = names[f.name] if names else f.name
                setattr(self, name, f.default)
                self.add_real(name, P, f.metadata["unit"], f.metadata["doc"])
        self.fuzzy_sets_per_input = 3
        self.add_parameter("fuzzy_sets_per_input", Integer,
                           f"fuzzy sets per input of the T3-FLS ({MIN_SETS}..{MAX_SETS}; "
                           "rules: its cube)")
        self.max_internal_step = 1e-3
        self.add_real("max_internal_step", P, "s", "largest RK4 substep inside a doStep")
        self.add_robot_variables()
        self.tracker = None

    def build_tracker(self):
        """The controller of the parameters; raises ValueError naming a bad one."""
        n = self.fuzzy_sets_per_input
        if not MIN_SETS <= n <= MAX_SETS:
            raise ValueError(f"parameter fuzzy_sets_per_input = {n} must be in "
                             f"{MIN_SETS}..{MAX_SETS}")
        if not (math.isfinite(self.max_internal_step) and self.max_internal_step > 0):
            raise ValueError(f"parameter max_internal_step = {self.max_internal_step!r} "
                             "must be finite and > 0")
        values = {f.name: getattr(self, f.name) for f in fields(ControllerParams)
                  if hasattr(self, f.name)}
        params = replace(robot_params(), **values)
        limits = TwistLimits(**{f.name: getattr(self, f.name) for f in fields(TwistLimits)})
        turn = TurnInPlace(**{f: getattr(self, n) for f, n in TURN_NAMES.items()})
        return UnicycleT3(params, robot_fuzzy(n), limits, turn)

    def configure(self):
        try:
            self.tracker = self.build_tracker()
        except ValueError as exc:
            self.tracker = None
            return f"bad parameter: {exc}"
        return ""

    def command(self):
        if self.tracker is None:
            if self.initialised or self.configure():
                return (math.nan, math.nan)
        return self.tracker.command

    def advance(self, t, h):
        command = self.tracker.step(t, h, self.pose(), self.reference_state(),
                                    self.max_internal_step)
        return "" if command is not None else "the controller state became non-finite"

    # --- FMU state: the controller's own, apart from its buffers ---------------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["tracker"] = None if self.tracker is None else self.tracker.snapshot()
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        snapshot = state.pop("tracker", None)
        super()._set_fmu_state(state)
        self.tracker = None
        if snapshot is not None and not self.configure():
            self.tracker.restore(snapshot)
