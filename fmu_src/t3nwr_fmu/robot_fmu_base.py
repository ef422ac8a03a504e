"""What the robot FMUs share (docs/interface.md, "The robot FMUs"): the controllers' inputs
(measured pose, reference pose and twist) and their error outputs, with units.

A robot controller FMU (T3UnicycleController, KanayamaController) takes the pose and the
reference at the communication point t, and its command (v, omega) is held over the step, as
every controller of the project.  The errors e_along, e_cross, e_theta are the true tracking
errors in the reference robot's frame at the inputs set now (t3nwr.frames).
"""
from pythonfmu import DefaultExperiment, Fmi2Causality

from t3nwr_fmu.nwr_fmu_base import NWRSlave
from t3nwr.frames import reference_frame_error
from t3nwr.trajectory import ReferenceState

IN, OUT = Fmi2Causality.input, Fmi2Causality.output
# the robot's scenario: 40 s at a robot's usual 100 Hz
ROBOT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=40.0, step_size=0.01)
POSE = {"x": ("m", "measured position x"), "y": ("m", "measured position y"),
        "theta": ("rad", "measured heading (wrapped or not)")}
REFERENCE = {
    "x_ref": ("m", "reference position x"), "y_ref": ("m", "reference position y"),
    "theta_ref": ("rad", "reference heading (wrapped or not)"),
    "v_ref": ("m/s", "reference speed"), "omega_ref": ("rad/s", "reference turn rate"),
    "dv_ref": ("m/s2", "reference speed's rate v_ref' (0: not known)"),
    "domega_ref": ("rad/s2", "reference turn rate's rate omega_ref' (0: not known)"),
    "ddomega_ref": ("rad/s3", "omega_ref'' (0: not known)"),
}
# Trajectory.fmu's outputs: the controllers' reference inputs, by the same names
TRAJECTORY_OUTPUTS = {
    "x_ref": ("m", "reference position x"), "y_ref": ("m", "reference position y"),
    "theta_ref": ("rad", "reference heading, wrapped to (-pi, pi]"),
    "v_ref": ("m/s", "reference speed"), "omega_ref": ("rad/s", "reference turn rate"),
    "dv_ref": ("m/s2", "v_ref', exact"), "domega_ref": ("rad/s2", "omega_ref', exact"),
    "ddomega_ref": ("rad/s3", "omega_ref'', exact"),
}
ERRORS = {"e_along": ("m", "position error along the reference's heading"),
          "e_cross": ("m", "position error to the left of the reference's heading"),
          "e_theta": ("rad", "heading error theta - theta_ref, wrapped to (-pi, pi]")}


class BuiltBeforeInit(NWRSlave):
    """An FMU whose outputs need a model built from its parameters (`configure` sets
    `model`): before initialisation the model is built again whenever a parameter or input
    changed since it was built, so that the outputs follow the start values; from
    exitInitializationMode on it is the one built there."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model, self._built_for = None, None

    def ready(self):
        """Whether the model exists (built now if initialisation has not ended)."""
        if not self.initialised and self._built_for != self.settings():
            self._built_for = self.settings()
            self.configure()
        return self.model is not None


class RobotController(BuiltBeforeInit):
    """Base of the robot controller FMUs: pose and reference inputs, the command outputs
    v, omega (from `command()`, held over a step) and the error outputs."""

    default_experiment = ROBOT_EXPERIMENT
    COMMAND_DEPENDS = ()        # the inputs v, omega depend on directly (none: a held state)

    def add_robot_variables(self):
        """The inputs (start values 0) and the outputs v, omega, e_along, e_cross, e_theta."""
        for name, (unit, doc) in {**POSE, **REFERENCE}.items():
            setattr(self, name, 0.0)
            self.add_real(name, IN, unit, doc)
        self.add_real("v", OUT, "m/s", "commanded speed (held over a step)",
                      getter=lambda: self.command()[0], depends_on=self.COMMAND_DEPENDS)
        self.add_real("omega", OUT, "rad/s", "commanded turn rate (held over a step)",
                      getter=lambda: self.command()[1], depends_on=self.COMMAND_DEPENDS)
        for i, (name, (unit, doc)) in enumerate(ERRORS.items()):
            self.add_real(name, OUT, unit, doc, getter=lambda i=i: self.errors()[i],
                          depends_on=tuple(POSE) + ("x_ref", "y_ref", "theta_ref"))

    def pose(self):
        return (self.x, self.y, self.theta)

    def reference_state(self):
        """The reference inputs as a t3nwr.trajectory.ReferenceState."""
        return ReferenceState(*(getattr(self, name) for name in REFERENCE))

    def errors(self):
        return reference_frame_error(self.pose(), (self.x_ref, self.y_ref, self.theta_ref))

    def command(self):
        """(v, omega) now [m/s, rad/s]."""
        raise NotImplementedError
