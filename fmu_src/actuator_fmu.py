"""Actuator.fmu: the drive between the controller and the plant: saturation, rate limit and a
first-order lag on each of u1, u2.  Insert it with a system file such as
harness/configs/sensor_actuator.toml.

Per channel, with the command c held over a step:  target = clip(c, -limit, limit);
with a lag (time_constant > 0) the output moves towards the target as the exact solution of
y' = (target - y) / time_constant over the step, and with a rate limit its change over the step
is at most rate_limit * h.  A limit, rate limit or time constant of 0 means none; with neither
lag nor rate limit the output follows the command set now (no step of delay).
"""
import math

import numpy as np
from pythonfmu import Fmi2Causality

from t3nwr_fmu.nwr_fmu_base import NWRSlave
from t3nwr.paper import U1_START, U2_START

P, IN, OUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
CHANNELS = ("u1", "u2")


class Actuator(NWRSlave):
    """Saturating, rate-limited, lagging drive for u1 and u2."""

    description = "Drive for u1, u2: saturation, rate limit and first-order lag"
    STATE_ARRAYS = ("y",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, unit, doc in (("limit", "1/s", "saturation |u| <= limit (0: none)"),
                                ("rate_limit", "1/s2", "|u'| <= rate_limit (0: none)"),
                                ("time_constant", "s", "first-order lag (0: none)")):
            for ch in CHANNELS:
                setattr(self, f"{ch}_{name}", 0.0)
                self.add_real(f"{ch}_{name}", P, unit, f"{ch}: {doc}")
        for ch, start in zip(CHANNELS, (U1_START, U2_START)):   # the controller's u(0)
            setattr(self, f"{ch}_command", start)
            self.add_real(f"{ch}_command", IN, "1/s", f"commanded {ch} from the controller")
        for i, ch in enumerate(CHANNELS):
            self.add_real(ch, OUT, "1/s", f"applied {ch} for the plant",
                          getter=lambda i=i: self.output(i), depends_on=(f"{ch}_command",))
        self.y = np.array([U1_START, U2_START])

    def stateful(self, i):
        ch = CHANNELS[i]
        return getattr(self, f"{ch}_rate_limit") > 0 or getattr(self, f"{ch}_time_constant") > 0

    def target(self, i):
        ch = CHANNELS[i]
        command, limit = getattr(self, f"{ch}_command"), getattr(self, f"{ch}_limit")
        return min(max(command, -limit), limit) if limit > 0 else command

    def output(self, i):
        return float(self.y[i]) if self.initialised and self.stateful(i) else self.target(i)

    def configure(self):
        for ch in CHANNELS:
            for name in ("limit", "rate_limit", "time_constant"):
                value = getattr(self, f"{ch}_{name}")
                if not (math.isfinite(value) and value >= 0):
                    return f"bad parameter: {ch}_{name} = {value!r} must be finite and >= 0"
        self.y = np.array([self.target(i) for i in range(2)])
        return ""

    def advance(self, t, h):
        y = self.y.copy()
        for i, ch in enumerate(CHANNELS):
            goal, tau = self.target(i), getattr(self, f"{ch}_time_constant")
            new = goal + (y[i] - goal) * math.exp(-h / tau) if tau > 0 else goal
            rate = getattr(self, f"{ch}_rate_limit")
            if rate > 0:
                new = y[i] + min(max(new - y[i], -rate * h), rate * h)
            y[i] = new
        self.y = y
        return ""
