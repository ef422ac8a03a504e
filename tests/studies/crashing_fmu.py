"""A tiny pythonfmu slave for tests/studies/test_cluster.py, built there with the project's
own Linux binary (the loader, fmu_src/native/): its output is y = gain * t**2, and when its
parameter `crash` is set its first step at or after `crash_time` dies of a segmentation fault
inside the FMU, as a broken FMU would.  Each attempt (each initialisation) first appends a
line to the file its parameter `attempts` names."""
import ctypes

from pythonfmu import (Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real,
                       String)


class CrashingFmu(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain, self.crash, self.crash_time, self.attempts, self.y = 1.0, False, 0.5, "", 0.0
        parameter = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
        for kind, name in ((Real, "gain"), (Boolean, "crash"), (Real, "crash_time"),
                           (String, "attempts")):
            self.register_variable(kind(name, **parameter))
        # y starts at 0 whatever the parameters: exact, so no InitialUnknowns to declare
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def exit_initialization_mode(self):
        if self.attempts:
            with open(self.attempts, "a") as f:
                f.write("attempt\n")
        self.y = 0.0

    def do_step(self, current_time, step_size):
        if self.crash and current_time >= self.crash_time:
            ctypes.string_at(0)             # SIGSEGV in the process that runs the FMU
        t = current_time + step_size
        self.y = self.gain * t * t
        return True
