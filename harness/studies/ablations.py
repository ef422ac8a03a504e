"""Ablations of the proposed controller in the reference simulation (paper scenario, 20 s at
1 ms): the worth of each part as a measured number.

Command: harness/ablations.py (writes DIR/ablations.json).
"""
from t3nwr.control import ControllerParams
from t3nwr.controller import T3Controller
from t3nwr.simulate import simulate

from harness.studies.metrics import result_summary

VARIANTS = {
    "proposed (defaults)": ({}, "reference"),
    "without observer feed-forward": ({"feedforward_observer": False}, "reference"),
    "without T3-FLS": ({"use_fuzzy": False}, "reference"),
    "T3-FLS without reference prior (paper's f_hat)": ({}, "none"),
    "printed surface psi1 = x2e + x3e": ({"printed_surface": True}, "reference"),
    "paper's + s in psi3": ({"s_weight": 1.0}, "reference"),
}


def run_case(name):
    """(name, summary) of one variant, in the reference simulation."""
    overrides, prior = VARIANTS[name]
    r = simulate(T3Controller(ControllerParams(**overrides), f_prior=prior), stop=20.0, step=1e-3)
    return name, result_summary(r)
