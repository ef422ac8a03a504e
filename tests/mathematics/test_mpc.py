"""t3nwr.mpc: the predictive baseline of Table 2 (its FMU is tested in
tests/fmus/test_baseline_fmus.py)."""
import numpy as np
import pytest
from scipy.linalg import expm

from t3nwr.mpc import MPCController, MPCParams
from t3nwr.simulate import simulate_sampled


def test_mpc_discretisation_is_the_exact_one_for_frozen_a():
    mpc = MPCController(MPCParams(horizon=5))
    t, xd = 7.3, (9.0, 7.5, -300.0)
    blocks = mpc._blocks(t, xd)
    T = mpc.p.prediction_step
    x1, x2, u1, _ = mpc.ref.kinematics_ahead(t, xd[0], xd[1], (np.arange(5) + 0.5) * T)
    for j in range(5):
        fx1, fx2 = mpc.ref.model.grad(x1[j], x2[j])
        a = np.zeros((4, 4))
        a[2, :2], a[3, 2] = (fx1, fx2 + u1[j]), 1.0
        b = np.array([[1, 0], [0, 1], [x2[j], 0], [0, 0]], float)
        m = expm(np.block([[a, b], [np.zeros((2, 6))]]) * T)
        np.testing.assert_allclose(-blocks[j][:, :4], m[:4, :4], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(-blocks[j][:, 8:], m[:4, 4:], rtol=1e-9, atol=1e-15)


@pytest.mark.slow
def test_mpc_keeps_its_input_bounds_and_solves():
    """Bounds tighter than the nominal run's peak |u| bind, and are kept; every QP solves."""
    law = MPCController(MPCParams(u1_limit=1.2, u2_limit=1.5))
    r = simulate_sampled(law, stop=3.0)
    assert r.ok
    u1, u2 = np.abs(r.columns["u1"]), np.abs(r.columns["u2"])
    assert u1.max() <= 1.2 + 1e-12 and u2.max() <= 1.5 + 1e-12
    assert np.sum(u1 > 1.2 - 1e-6) > 10, "the bound must bind for the test to mean anything"
    z = law.initial_state((2.0, 0.0, 0.0))
    _, _, out = law.control(0.0, z, np.array([0.5, 0.5, 0.5]))
    assert out["qp_status"] == 1.0 and out["qp_iterations"] > 0


def test_mpc_at_zero_error_applies_the_reference_inputs():
    """With e = 0 and no integral the optimum is W = 0: u = ud."""
    law = MPCController()
    t, z = 1.0, np.array([3.0, 0.9, -2.0, 0.0])
    u1, u2, out = law.control(t, z, np.zeros(3))
    (u1d, _, _), (u2d, _, _) = law.ref.inputs(t)
    assert out["qp_status"] == 1.0
    assert abs(u1 - u1d) < 1e-5 and abs(u2 - u2d) < 1e-5
