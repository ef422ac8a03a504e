"""t3nwr.model: the chained-form robot of eq. 53 and its reference (eqs. 54, 56)."""
import math

import numpy as np
import pytest

from t3nwr.integrate import rk4_over
from t3nwr.model import ChainedModel, Plant, Reference, paper_disturbance, paper_plus_sine


@pytest.mark.parametrize("unmodelled,max_step", [(0.0, 2.5e-4), (2.0, 1e-3), (0.0, 1e-2)])
def test_plant_step_is_rk4_of_eq53(unmodelled, max_step):
    plant = Plant(unmodelled_amplitude=unmodelled, disturbance=paper_plus_sine(1.5, 0.3, 2.0))
    x0 = np.array([2.5, 0.5, 0.5])
    expected = rk4_over(lambda t, x: plant.derivatives(t, x, 3.0, -2.0), 1.3, x0, 1e-2, max_step)
    assert np.allclose(plant.step(1.3, x0, 3.0, -2.0, 1e-2, max_step), expected,
                       rtol=1e-13, atol=1e-13)


def test_plant_step_is_rk4_of_eq53_late_in_the_run():
    """Where the state is large (x3 ~ -1e5 at 20 s) and over several substeps."""
    plant = Plant(ChainedModel(linear=-1.3))
    x0 = np.array([21.0, 19.5, -1.1e5])
    expected = rk4_over(lambda t, x: plant.derivatives(t, x, 1.1, 0.9), 19.0, x0, 1e-3, 2.5e-4)
    np.testing.assert_allclose(plant.step(19.0, x0, 1.1, 0.9, 1e-3, 2.5e-4), expected,
                               rtol=1e-13, atol=0)


def test_plant_derivatives_are_eq53():
    """x1' = u1, x2' = u2, x3' = a x1 + b x2 (1 - x1^2) + x2 u1 + scale phi(t)
    + A sin(x1 + x2) tanh(x3 / 10), written out here."""
    t, (x1, x2, x3), u1, u2 = 3.7, (1.3, -0.4, 12.0), 0.8, -1.1
    phi = math.cos(0.2 * math.pi * t) + 2.0 * math.cos(0.4 * math.sqrt(t + 1.0))
    assert Plant().derivatives(t, (x1, x2, x3), u1, u2).tolist() == pytest.approx(
        [u1, u2, -x1 + 3.0 * x2 * (1.0 - x1 ** 2) + x2 * u1 + phi], rel=1e-15)
    plant = Plant(ChainedModel(linear=-0.7, coupling=2.5), disturbance_scale=-2.0,
                  unmodelled_amplitude=0.5)
    x3_rate = (-0.7 * x1 + 2.5 * x2 * (1.0 - x1 ** 2) + x2 * u1 - 2.0 * phi
               + 0.5 * math.sin(x1 + x2) * math.tanh(x3 / 10.0))
    assert plant.derivatives(t, (x1, x2, x3), u1, u2)[2] == pytest.approx(x3_rate, rel=1e-14)


def test_paper_disturbance_values():
    """phi(t) = cos(0.2 pi t) + 2 cos(0.4 sqrt(t + 1)) of eq. 53."""
    assert paper_disturbance(0.0) == pytest.approx(1.0 + 2.0 * math.cos(0.4), rel=1e-15)
    assert paper_disturbance(0.0) == pytest.approx(2.842121988, abs=1e-9)
    assert paper_disturbance(5.0) == pytest.approx(-1.0 + 2.0 * math.cos(0.4 * math.sqrt(6.0)),
                                                   rel=1e-15)
    assert paper_disturbance(8.0) == pytest.approx(2.0 * math.cos(1.2) + math.cos(1.6 * math.pi),
                                                   rel=1e-14)
    ts = np.linspace(0.0, 20.0, 2001)
    assert max(abs(paper_disturbance(t)) for t in ts) <= 3.0


def test_paper_plus_sine_scales_and_adds():
    phi = paper_plus_sine(scale=-0.5, amplitude=2.0, frequency=1.3, phase=0.4)
    for t in (0.0, 1.7, 12.0):
        assert phi(t) == pytest.approx(-0.5 * paper_disturbance(t) + 2.0 * math.sin(1.3 * t + 0.4),
                                       rel=1e-14)
    assert paper_plus_sine()(4.2) == paper_disturbance(4.2)


@pytest.mark.parametrize("model", [ChainedModel(), ChainedModel(linear=-1.3, coupling=2.0)])
@pytest.mark.parametrize("x1,x2", [(2.0, 0.0), (-0.7, 1.4), (15.0, 12.0)])
def test_gradient_is_the_finite_difference_of_f(model, x1, x2):
    h = 1e-6
    fx1 = (model.f(x1 + h, x2) - model.f(x1 - h, x2)) / (2 * h)
    fx2 = (model.f(x1, x2 + h) - model.f(x1, x2 - h)) / (2 * h)
    grad = model.grad(x1, x2)
    assert grad[0] == pytest.approx(fx1, rel=1e-7, abs=1e-7)
    assert grad[1] == pytest.approx(fx2, rel=1e-7, abs=1e-7)
    # df/dx2 along a path x1(t) = x1 + 0.8 t
    rate = (model.grad(x1 + 0.8 * h, x2)[1] - model.grad(x1 - 0.8 * h, x2)[1]) / (2 * h)
    assert model.grad_x2_rate(x1, 0.8) == pytest.approx(rate, rel=1e-7, abs=1e-7)


@pytest.mark.parametrize("reference", [Reference(), Reference(rate1=3.0, rate2=1.5)])
def test_kinematics_ahead_is_the_integrated_reference(reference):
    """x1d, x2d, u1d, u2d ahead in closed form equal RK4 of eq. 54 (and eq. 56 itself)."""
    t, xd = 0.3, np.array([2.0, 0.1, -0.5])
    tau = np.array([0.0, 0.05, 0.4, 1.3])
    x1, x2, u1, u2 = reference.kinematics_ahead(t, xd[0], xd[1], tau)
    for j, span in enumerate(tau):
        y = rk4_over(reference.derivatives, t, xd, span, 1e-3) if span else xd
        assert x1[j] == pytest.approx(y[0], abs=1e-11) and x2[j] == pytest.approx(y[1], abs=1e-11)
        (u1d, _, _), (u2d, _, _) = reference.inputs(t + span)
        assert u1[j] == pytest.approx(u1d, rel=1e-14) and u2[j] == pytest.approx(u2d, rel=1e-14)


def test_reference_with_a_sine_in_u1d_is_integrated_exactly_ahead():
    ref = Reference(u1_sine_amplitude=0.5, u1_sine_frequency=1.0)
    t, xd = 3.3, np.array([5.0, 3.0, -10.0])
    x1, x2, u1, u2 = ref.kinematics_ahead(t, xd[0], xd[1], np.array([0.5]))
    y = rk4_over(ref.derivatives, t, xd, 0.5, 1e-3)
    assert x1[0] == pytest.approx(y[0], abs=1e-10) and x2[0] == pytest.approx(y[1], abs=1e-10)
    (u1d, du1d, _), _ = ref.inputs(t + 0.5)
    assert u1[0] == pytest.approx(u1d)
    h = 1e-6
    numeric = (ref.inputs(t + h)[0][0] - ref.inputs(t - h)[0][0]) / (2 * h)
    assert ref.inputs(t)[0][1] == pytest.approx(numeric, rel=1e-6)


@pytest.mark.parametrize("reference", [Reference(), Reference(u1_sine_amplitude=0.5,
                                                              u1_sine_frequency=2.0)])
@pytest.mark.parametrize("t", [0.0, 0.3, 2.5])
def test_reference_inputs_and_their_derivatives(reference, t):
    """Eq. 56 (u1d = 1 - exp(-2 t) + A sin(w t), u2d = 1 - exp(-4 t)) and finite differences
    of the first and second derivatives."""
    (u1d, du1d, ddu1d), (u2d, du2d, ddu2d) = reference.inputs(t)
    a, w = reference.u1_sine_amplitude, reference.u1_sine_frequency
    assert u1d == pytest.approx(1.0 - math.exp(-2.0 * t) + a * math.sin(w * t), abs=1e-15)
    assert u2d == pytest.approx(1.0 - math.exp(-4.0 * t), abs=1e-15)
    h = 1e-5
    ahead, behind = reference.inputs(t + h), reference.inputs(t - h)
    for i, (du, ddu) in enumerate(((du1d, ddu1d), (du2d, ddu2d))):
        assert du == pytest.approx((ahead[i][0] - behind[i][0]) / (2 * h), rel=1e-8)
        assert ddu == pytest.approx((ahead[i][1] - behind[i][1]) / (2 * h), rel=1e-7)
    assert reference.inputs(t) == ((u1d, du1d, ddu1d), (u2d, du2d, ddu2d))   # asked again


def test_reference_derivatives_are_eq54():
    ref = Reference()
    t, xd = 1.2, (2.9, 0.8, -3.0)
    (u1d, _, _), (u2d, _, _) = ref.inputs(t)
    f = -xd[0] + 3.0 * xd[1] * (1.0 - xd[0] ** 2)
    assert ref.derivatives(t, xd).tolist() == pytest.approx([u1d, u2d, f + xd[1] * u1d],
                                                            rel=1e-15)
