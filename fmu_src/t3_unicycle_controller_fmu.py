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

from t3nwr_fmu.robot_fmu_base import RobotController
from t3nwr_fmu.t3_parameters import MAX_SETS, MIN_SETS, PARAMETERS, SWITCHES
from t3nwr.control import ControllerParams
from t3nwr.unicycle import TurnInPlace, TwistLimits, UnicycleT3, robot_fuzzy, robot_params

P = Fmi2Causality.parameter
# In the robot's chained form z1, z3 and the observer's s are in metres and x3' in m/s: the
# channel gain is the speed, k multiplies s in eta' (1/s), mu and the T3-FLS's weights (f_hat)
# are rates of x3.  The gains of the fractional powers have no SI unit (as in T3Controller).
ROBOT_UNITS = {"min_channel_gain": "m/s", "k": "1/s", "mu": "m/s",
               "fuzzy_parameter_bound": "m/s"}
TURN_NAMES = {"above": "turn_in_place_above", "until": "turn_in_place_until",
              "gain": "turn_in_place_gain"}
# T3Controller's parameters that do not apply here: the measurement filter (f = 0: no model
# gradient amplifies noise) and the observer's start switch (it starts at the measurement)
LEFT_OUT = {"measurement_filter_rate", "observer_starts_at_measurement"}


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
            if name in LEFT_OUT:
                continue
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

    def build_tracker(self):
        """The controller of the parameters; raises ValueError naming a bad one."""
        n = self.fuzzy_sets_per_input
        if not MIN_SETS <= n <= MAX_SETS:
            raise ValueError(f"parameter fuzzy_sets_per_input = {n} must be in "
                             f"{MIN_SETS}..{MAX_SETS}")
        values = {f.name: getattr(self, f.name) for f in fields(ControllerParams)
                  if hasattr(self, f.name)}
        params = replace(robot_params(), **values)
        limits = TwistLimits(**{f.name: getattr(self, f.name) for f in fields(TwistLimits)})
        turn = TurnInPlace(**{f: getattr(self, n) for f, n in TURN_NAMES.items()})
        return UnicycleT3(params, robot_fuzzy(n), limits, turn)

    def configure(self):
        problem = self.step_size_problem()
        try:
            self.model = None if problem else self.build_tracker()
        except ValueError as exc:
            self.model, problem = None, f"bad parameter: {exc}"
        return problem

    def command(self):
        return self.model.command if self.ready() else (math.nan, math.nan)

    def advance(self, t, h):
        command = self.model.step(t, h, self.pose(), self.reference_state(),
                                  self.max_internal_step)
        return "" if command is not None else "the controller state became non-finite"

    # --- FMU state: the controller's own, apart from its buffers ---------------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["tracker"] = None if self.model is None else self.model.snapshot()
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        snapshot = state.pop("tracker", None)
        super()._set_fmu_state(state)
        self.model, self._built_for = None, None
        if snapshot is not None and not self.configure():
            self.model.restore(snapshot)
