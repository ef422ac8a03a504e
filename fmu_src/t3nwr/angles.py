"""Headings: one wrap to (-pi, pi] for every pose and error in the package."""
import math


def wrap(angle):
    """An angle wrapped to (-pi, pi] [rad]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
