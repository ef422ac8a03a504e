"""The constants of the paper scenario, in one place.

Every FMU's defaults, the reference simulation (`t3nwr.simulate`) and the tests take the
scenario from here; docs/paper-deviations.md gives the reasoning behind the values the paper
does not give.

PLANT_X0
    Plant state x(0) = (x1, x2, x3).  The paper gives none; chosen so that all three states
    start with a visible error against the reference (docs/paper-deviations.md, defect 6).
REFERENCE_X0
    Reference state xd(0) = (x1d, x2d, x3d).  The paper gives none; chosen so that the
    reference starts where the x3 channel is controllable along the whole run, x1d > 1.155
    (docs/paper-deviations.md, defects 1 and 6).
U1_START, U2_START, ETA_START
    The controller's u1(0) = 3, u2(0) = -2 and the observer's eta(0) = 0.6 (section 5); the
    observer starts at the first measured x3 unless told to take eta(0) as given
    (docs/paper-deviations.md, "The observer starts at the measurement").
STOP, STEP
    Horizon [s] and communication step [s].  The paper gives neither; chosen so that the
    errors have time to settle (the late errors are judged from 10 s on) and so that the
    co-simulation under a zero-order hold of one step stays within 0.5 % of the RMSE of the
    in-process reference simulation (docs/paper-deviations.md, defects 6 and 7).
TABLE2
    Table 2 of the paper: per controller, the RMSE of x1e, x2e, x3e and the execution
    time [s].
TABLE2_PROPOSED
    The RMSE of Table 2's row of the proposed controller, by error name.
FUZZY_RANGES
    (low, high) of each T3-FLS input x1, x2, x3 over which the sets are spread.  The paper
    gives none; chosen so that they cover the reference of the scenario with a margin for
    the initial errors (docs/paper-deviations.md, defect 5): x1d and x2d grow about 1 per
    second, to 21.5 and 19.75 at 20 s, and x3d falls like -t^4, to -1.42e5 at 20 s (below
    -1.4e5 in the last 0.1 s, where the input is clipped to the outermost centre).
"""

PLANT_X0 = (2.5, 0.5, 0.5)
REFERENCE_X0 = (2.0, 0.0, 0.0)
U1_START = 3.0
U2_START = -2.0
ETA_START = 0.6
STOP = 20.0
STEP = 1e-3
TABLE2 = {
    "predictive [39]": (1.0154, 0.2307, 0.5674, 0.1201),
    "T3-FLC [40]": (0.6974, 0.1570, 0.7954, 0.1221),
    "SMC [7]": (0.8064, 0.3145, 0.7874, 0.1101),
    "proposed": (0.5014, 0.0871, 0.4871, 0.1220),
}
TABLE2_PROPOSED = {"x1e": 0.5014, "x2e": 0.0871, "x3e": 0.4871}
FUZZY_RANGES = ((0.0, 24.0), (-4.0, 24.0), (-1.4e5, 1.0e4))
