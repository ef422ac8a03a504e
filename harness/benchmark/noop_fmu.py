"""A do-nothing pythonfmu FMU (stock Fmi2Slave, none of our wrapper): three Real inputs, three
Real outputs, a doStep that returns at once.  harness/bench.py builds it to measure the floor
of an FMI call into a pythonfmu FMU."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Noop(Fmi2Slave):
    """Three Real inputs, three Real outputs, nothing computed."""
    description = "does nothing: the cost floor of FMI calls into a pythonfmu FMU"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("a", "b", "c"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("y1", "y2", "y3"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        """Return at once: what is left is the cost of the call."""
        return True
