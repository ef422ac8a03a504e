"""T3FLCController.fmu: the type-3 fuzzy baseline of Table 2 (t3nwr.baselines.T3FLCController,
the T3-FLS as a direct adaptive controller without observer) as an FMI 2.0 co-simulation
slave; see sampled_controller_base.py for the sampling and docs/baselines.md for the design."""
from t3nwr_fmu.sampled_controller_base import SampledController
from t3nwr.baselines import T3FLCController as Law, T3FLCParams


class T3FLCController(SampledController):
    """Adaptive type-3 fuzzy tracking controller, Lyapunov-tuned, no observer."""

    description = ("Adaptive type-3 fuzzy tracking controller (baseline): T3-FLS tuned "
                   "online by a Lyapunov rule, no observer")
    LAW, PARAMS = Law, T3FLCParams
