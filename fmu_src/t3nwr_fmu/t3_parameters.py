"""The proposed controller's parameters as its FMUs show them (T3Controller,
T3UnicycleController): name -> (unit, description), the defaults being ControllerParams'.
T3UnicycleController gives min_channel_gain the unit of its channel gain, m/s."""

MIN_SETS, MAX_SETS = 2, 9      # fuzzy sets per input: 8 to 729 rules (beyond, milliseconds)
PARAMETERS = {   # name: (unit, description); defaults are ControllerParams'
    "k": ("1", "observer gain k (eqs. 33-35, Table 1)"),
    "mu": ("1/s", "observer switching gain mu (eq. 34, Table 1)"),
    "epsilon": ("1", "observer power gain epsilon (eq. 34, Table 1)"),
    "a0": ("1", "observer power numerator a0 (eq. 34, Table 1), a0 < b0"),
    "b0": ("1", "observer power denominator b0 (Table 1)"),
    "a1": ("1", "surface power numerator a1 (eq. 41, Table 1), a1 < b1"),
    "b1": ("1", "surface power denominator b1 (eq. 41, Table 1)"),
    "a2": ("1", "surface power numerator a2 (eq. 41; missing in Table 1), a2 < b2"),
    "b2": ("1", "surface power denominator b2 (eq. 41, Table 1)"),
    "a3": ("1", "reaching-law power numerator a3 (eq. 46; missing in Table 1), a3 < b3"),
    "b3": ("1", "reaching-law power denominator b3 (eq. 46; missing in Table 1)"),
    "rho1": ("1/s", "surface gain rho1 (eq. 41, Table 1)"),
    "rho2": ("1/s", "surface gain rho2 (eq. 41, Table 1)"),
    "delta": ("1/s", "reaching-law gain delta (eq. 46, Table 1)"),
    "zeta": ("1/s", "reaching-law power gain zeta (eq. 46, Table 1)"),
    "x1_surface_gain": ("1", "x1 surface gain c1 in w1 + c1 sig(x1e)^p1 (eq. 31)"),
    "x1_reaching_gain": ("1/s", "x1 reaching gain k1 (eq. 31)"),
    "x1_power": ("1", "x1 surface power p1 (eq. 31), 0 < p1 < 1"),
    "learning_rate": ("1/s", "T3-FLS learning rate (eq. 24, continuous time)"),
    "phi_filter_time": ("s", "time constant of the filter estimating phi_hat'"),
    "power_guard": ("1", "radius of the C1 guard of the sign-preserving powers"),
    "s_weight": ("1", "weight of the paper's + s in psi3 (eq. 41); 0 removes it"),
    "min_channel_gain": ("1/s", "channel gain g0 below which the x3 surfaces' 1/g_d is "
                         "regularised, going to 0 at g_d = 0"),
    "min_gain_ratio": ("1", "threshold of the regularised inverse of the gain ratio "
                       "(g_u/g_d near the path) the x3 law divides by"),
    "measurement_filter_rate": ("1/s", "rate of the kinematic filter of measured x1, x2 (0: none)"),
    "fuzzy_parameter_bound": ("1/s", "bound of each T3-FLS weight (projection of eq. 24)"),
}
SWITCHES = {
    "observer_starts_at_measurement": "observer state eta(0) = the first measured x3 "
                                      "(s(0) = 0); false: eta(0) = eta_start",
    "feedforward_observer": "feed the observer's disturbance estimate forward (x3 channel)",
    "use_fuzzy": "use the T3-FLS estimate of f (off: reference-model prior only)",
    "printed_surface": "ablation: the printed surface psi1 = x2e + x3e of eq. 41 (diverges)",
}
