"""The gains the tuning searches (docs/baselines.md): each controller's two main gains, their
first-cut values and defaults, and the grid about the first cut.

The grid search (harness/studies/tune.py) and the optimisers (harness/studies/optimise.py)
search the same gains.
"""
import itertools
from dataclasses import fields

from t3nwr.baselines import SMCParams, T3FLCParams
from t3nwr.control import ControllerParams
from t3nwr.mpc import MPCParams

SPREAD = (0.4, 1.0, 2.5)
# controller -> (its parameter dataclass, {gain: first-cut value})
FIRST_CUT = {
    "T3Controller": (ControllerParams, {"learning_rate": 5.0, "phi_filter_time": 0.05}),
    "SMCController": (SMCParams, {"surface_gain": 10.0, "reaching_gain": 10.0}),
    "MPCController": (MPCParams, {"weight_x3e": 100.0, "weight_integral": 100.0}),
    "T3FLCController": (T3FLCParams, {"learning_rate": 50.0, "reaching_gain": 10.0}),
}


def grid(controller):
    """The 3 x 3 candidate gains of a controller."""
    names, centres = zip(*FIRST_CUT[controller][1].items())
    for factors in itertools.product(SPREAD, repeat=len(names)):
        yield {name: round(c * f, 12) for name, c, f in zip(names, centres, factors)}


def gains_key(gains):
    """A candidate's name in a study's log: 'name=value,...'."""
    return ",".join(f"{name}={value!r}" for name, value in gains.items())


def defaults(controller):
    """The controller's default values of its two searched gains."""
    params = {f.name: f.default for f in fields(FIRST_CUT[controller][0])}
    return {name: params[name] for name in FIRST_CUT[controller][1]}
