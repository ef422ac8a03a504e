"""Sensor.fmu: a measurement between the plant and the controller, with Gaussian noise (seeded),
quantisation and a transport delay.  Insert it with a system file such as
harness/configs/sensor_actuator.toml.

The output at a communication point T is  q(x(T - delay) + n_k):  x(T - delay) interpolated
linearly in the inputs seen at the communication points (before the first one: the first
input), n_k ~ N(0, noise_std^2) drawn once per communication point from the seeded generator
(part of the FMU state), q rounding to a multiple of `quantum` (0: none).  With no delay the
output follows the input set now, so the sensor adds no step of lag of its own.  As for the
controller, `input_sample_lead` says whether the input set before doStep(t, h) is the value at
t (0) or at t + h (1, the source stepped first); the delay is timed from that.
"""
import bisect
import math

import numpy as np
from pythonfmu import Fmi2Causality, Integer

from t3nwr_fmu.nwr_fmu_base import NWRSlave

P, IN, OUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
NAMES = ("x1", "x2", "x3")


class Sensor(NWRSlave):
    """Noisy, quantised, delayed measurement of the three chained-form states."""

    description = "Measurement of x1..x3 with seeded Gaussian noise, quantisation and a delay"
    STATE_ATTRS = ("history_t", "history_x", "noise", "rng_state")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.noise_std, self.quantum, self.delay, self.seed = 0.0, 0.0, 0.0, 1
        self.input_sample_lead = 0.0
        self.add_real("noise_std", P, "1", "standard deviation of the noise added to each state")
        self.add_real("quantum", P, "1", "quantisation step of the measurement (0: none)")
        self.add_real("delay", P, "s", "transport delay of the measurement (0: none)")
        self.add_real("input_sample_lead", P, "1",
                      "when the x set before doStep(t, h) holds: 0 at t, 1 at t + h")
        self.add_parameter("seed", Integer, "seed of the noise generator")
        for i, name in enumerate(NAMES):
            setattr(self, name, 0.0)
            self.add_real(name, IN, "1", f"true state {name}")
            self.add_real(f"y{i + 1}", OUT, "1", f"measured {name}",
                          getter=lambda i=i: self.output(i), depends_on=(name,))
        self.history_t, self.history_x, self.noise, self.rng_state = [], [], [0.0] * 3, None

    def configure(self):
        for name in ("noise_std", "quantum", "delay"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                return f"bad parameter: {name} = {value!r} must be finite and >= 0"
        if self.input_sample_lead not in (0.0, 1.0):
            return f"bad parameter: input_sample_lead = {self.input_sample_lead!r} must be 0 or 1"
        rng = np.random.default_rng(int(self.seed))
        self.noise = (rng.normal(0.0, 1.0, 3) * self.noise_std).tolist()
        self.rng_state = rng.bit_generator.state
        self.history_t, self.history_x = [], []
        return ""

    def output(self, i):
        x = self.delayed(i) + self.noise[i]
        return round(x / self.quantum) * self.quantum if self.quantum > 0 else x

    def delayed(self, i):
        """x_i(T - delay) from the inputs at past communication points and the input now."""
        now = getattr(self, NAMES[i])
        if self.delay == 0.0 or not self.history_t:
            return now
        target = self.time - self.delay
        times, values = list(self.history_t), [x[i] for x in self.history_x]
        if times[-1] < self.time:
            times.append(self.time)
            values.append(now)
        if target <= times[0]:
            return values[0]
        k = bisect.bisect_right(times, target)
        if k >= len(times):
            return now
        w = (target - times[k - 1]) / (times[k] - times[k - 1])
        return values[k - 1] + w * (values[k] - values[k - 1])

    def advance(self, t, h):
        # the input's instant: t, or t + h when the master stepped the source first
        self.history_t.append(t + self.input_sample_lead * h)
        self.history_x.append([getattr(self, n) for n in NAMES])
        while len(self.history_t) > 2 and self.history_t[1] < t + h - self.delay:
            del self.history_t[0], self.history_x[0]     # keep what the delay still needs
        rng = np.random.default_rng()
        rng.bit_generator.state = self.rng_state
        self.noise = (rng.normal(0.0, 1.0, 3) * self.noise_std).tolist()
        self.rng_state = rng.bit_generator.state
        return ""
