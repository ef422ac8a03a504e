"""Plants the controller was not tuned for: the check that it does not depend on the plant's
model, which the paper claims.  Each case is (plant, x0); the controller keeps its default
parameters."""
import math

from .model import ChainedModel, Plant
from .paper import PLANT_X0


def unseen_plants():
    """The robustness cases: other coefficients, disturbances, terms and initial states.

    Returns
    -------
    dict
        Case name -> (Plant, x0): the plant of eq. 53 changed in one respect, and its
        initial state (``t3nwr.paper.PLANT_X0`` unless the case changes it).
    """
    return {
        "linear coefficient -1.3": (Plant(ChainedModel(linear=-1.3)), PLANT_X0),
        "linear coefficient -0.7": (Plant(ChainedModel(linear=-0.7)), PLANT_X0),
        "disturbance x2": (Plant(disturbance_scale=2.0), PLANT_X0),
        "disturbance x-2": (Plant(disturbance_scale=-2.0), PLANT_X0),
        "6 sin(0.6 t)": (Plant(disturbance=lambda t: 6.0 * math.sin(0.6 * t)), PLANT_X0),
        "3 sin(0.5 t) + 3 cos(0.3 t)": (
            Plant(disturbance=lambda t: 3.0 * math.sin(0.5 * t) + 3.0 * math.cos(0.3 * t)),
            PLANT_X0),
        "unmodelled 0.5 sin(x1+x2) tanh(x3/10)": (Plant(unmodelled_amplitude=0.5), PLANT_X0),
        "x0 one above": (Plant(), tuple(x + 1.0 for x in PLANT_X0)),
        "x0 one below": (Plant(), tuple(x - 1.0 for x in PLANT_X0)),
    }
