"""SMCController.fmu: the conventional sliding-mode baseline of Table 2
(t3nwr.baselines.SMCController) as an FMI 2.0 co-simulation slave; see
sampled_controller_base.py for the sampling and docs/baselines.md for the design."""
from t3nwr_fmu.sampled_controller_base import SampledController
from t3nwr.baselines import SMCController as Law, SMCParams


class SMCController(SampledController):
    """Sliding-mode tracking controller: linear surfaces, boundary-layer switching."""

    description = ("Sliding-mode tracking controller (baseline): linear surfaces, "
                   "boundary-layer switching, no estimator, no observer")
    LAW, PARAMS = Law, SMCParams
