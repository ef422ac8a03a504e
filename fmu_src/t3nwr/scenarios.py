"""Plants the controller was not tuned for (issue: model-free where the paper claims it).
Each case is (plant, x0); the controller keeps its default parameters."""
import math

from .model import ChainedModel, Plant
from .simulate import PAPER_X0


def unseen_plants():
    return {
        "linear coefficient -1.3": (Plant(ChainedModel(linear=-1.3)), PAPER_X0),
        "linear coefficient -0.7": (Plant(ChainedModel(linear=-0.7)), PAPER_X0),
        "disturbance x2": (Plant(disturbance_scale=2.0), PAPER_X0),
        "disturbance x-2": (Plant(disturbance_scale=-2.0), PAPER_X0),
        "6 sin(0.6 t)": (Plant(disturbance=lambda t: 6.0 * math.sin(0.6 * t)), PAPER_X0),
        "3 sin(0.5 t) + 3 cos(0.3 t)": (
            Plant(disturbance=lambda t: 3.0 * math.sin(0.5 * t) + 3.0 * math.cos(0.3 * t)),
            PAPER_X0),
        "unmodelled 0.5 sin(x1+x2) tanh(x3/10)": (Plant(unmodelled_amplitude=0.5), PAPER_X0),
        "x0 one above": (Plant(), (3.5, 1.5, 1.5)),
        "x0 one below": (Plant(), (1.5, -0.5, -0.5)),
    }
