"""The studies: Table 2 reproduced, robustness, tuning, convergence, ablations and unseen
plants, with what they share (the project catalog, metrics, runs, figures)."""
