"""The mathematics of the project, without FMI: plain numpy, scipy and osqp.

paper        the paper scenario's constants (initial states, horizon, step, Table 2)
model        the chained-form robot (eq. 53) and its reference (eqs. 54, 56)
powers       guarded sign-preserving powers sig(z)^p
fuzzy        the type-3 fuzzy logic system (section 3, eqs. 5-24)
observer     the sliding-mode disturbance observer (eqs. 33-35)
control      the controller's parameters and its laws (eqs. 31, 41-47)
controller   the proposed controller as one ODE, and its sampled step
integrate    fixed-step RK4
simulate     the reference simulation, plant and controller in one process
baselines    the SMC and T3-FLC baselines of Table 2
mpc          the predictive baseline of Table 2
scenarios    plants the controller was not tuned for
"""
