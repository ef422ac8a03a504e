"""MPCController.fmu: the predictive baseline of Table 2 (t3nwr.mpc.MPCController, an LTV
MPC solved by OSQP every step) as an FMI 2.0 co-simulation slave; see
sampled_controller_base.py for the sampling and docs/baselines.md for the design.
The host's Python needs the osqp package."""
from t3nwr_fmu.sampled_controller_base import SampledController
from t3nwr.mpc import MPCController as Law, MPCParams


class MPCController(SampledController):
    """Linear time-varying model predictive tracking controller with integral action."""

    description = ("Model predictive tracking controller (baseline): LTV model about the "
                   "reference, receding horizon, input bounds, OSQP")
    LAW, PARAMS = Law, MPCParams
