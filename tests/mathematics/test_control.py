"""t3nwr.control: the parameters' checks and the laws of eqs. 31 and 41-47."""
import math

import numpy as np
import pytest

from t3nwr.control import ControllerParams, printed_x23_law, x1_law, x23_law
from t3nwr.controller import T3Law
from t3nwr.integrate import rk4_step
from t3nwr.powers import sig_pow_value


def test_x1_law_drives_error_and_rate_to_zero():
    """Eq. 31 on x1e' = u1 - u1d, u1' = v1 with u1d = 1 - exp(-2 t)."""
    p = ControllerParams()

    def rhs(t, y):
        e1, u1 = y
        u1d, du1d = 1 - math.exp(-2 * t), 2 * math.exp(-2 * t)
        return np.array([u1 - u1d, x1_law(e1, u1 - u1d, du1d, p)])

    y, t = np.array([0.5, 3.0]), 0.0
    for _ in range(3000):
        y = rk4_step(rhs, t, y, 1e-3)
        t += 1e-3
    assert abs(y[0]) < 1e-6 and abs(y[1] - (1 - math.exp(-2 * t))) < 1e-5


@pytest.mark.parametrize("bad,match", [
    (dict(k=0.0), "parameter k "), (dict(a0=5.0, b0=5.0), "a0"), (dict(delta=float("nan")), "delta"),
    (dict(rho1=-1.0), "rho1"), (dict(learning_rate=-1.0), "learning_rate"),
])
def test_bad_parameters_are_named(bad, match):
    with pytest.raises(ValueError, match=match):
        T3Law(ControllerParams(**bad))


@pytest.mark.parametrize("bad,match", [
    (dict(x1_power=1.0), "x1_power"), (dict(phi_filter_time=0.0), "phi_filter_time"),
    (dict(mu=float("inf")), "mu"), (dict(measurement_filter_rate=-0.1), "measurement_filter_rate"),
])
def test_validate_names_each_kind_of_bad_value(bad, match):
    ControllerParams().validate()                   # the defaults pass
    with pytest.raises(ValueError, match=match):
        ControllerParams(**bad).validate()


def central_rate(rhs, y, quantity, h=1e-6):
    """d/dt quantity(y) along y' = rhs(y), by a central difference of two RK4 steps."""
    ahead = rk4_step(lambda t, v: rhs(v), 0.0, y, h)
    behind = rk4_step(lambda t, v: rhs(v), 0.0, y, -h)
    return (quantity(ahead) - quantity(behind)) / (2 * h)


@pytest.mark.parametrize("e1,w1", [(0.4, -0.3), (-0.05, 0.2), (2.0, 1.5)])
def test_x1_law_is_the_reaching_law_of_its_surface(e1, w1):
    """Eq. 31: on sigma = w1 + c1 sig(e1)^p1, v1 makes sigma' = -k1 sig(sigma)^p1 (with
    e1' = w1 and w1' = v1 - u1d', u1d' held)."""
    p, du1d = ControllerParams(), 0.8

    def rhs(y):
        return np.array([y[1], x1_law(y[0], y[1], du1d, p) - du1d])

    def sigma(y):
        return y[1] + p.x1_surface_gain * sig_pow_value(y[0], p.x1_power)

    s = sigma(np.array([e1, w1]))
    expected = -p.x1_reaching_gain * sig_pow_value(s, p.x1_power)
    assert central_rate(rhs, np.array([e1, w1]), sigma) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("y0,ratio", [((0.02, -0.1, 0.3), 1.0), ((-0.3, 0.4, -1.0), 0.7),
                                      ((1.5, 2.0, -4.0), 1.3)])
def test_x23_law_makes_psi3_follow_eq47(y0, ratio):
    """On the chain psi1''' = ratio (v2 - u2d') (psi1 = x3e / g_d), v2 of x23_law makes
    psi3' = -delta psi3 - zeta sig(psi3)^(a3/b3) (eq. 47)."""
    p, du2d = ControllerParams(), -0.6

    def law(y):
        return x23_law(y[0], y[1], y[2], ratio, du2d, 0.0, p)

    def rhs(y):
        return np.array([y[1], y[2], ratio * (law(y)[0] - du2d)])

    y = np.array(y0)
    psi3 = law(y)[1][2]
    expected = -p.delta * psi3 - p.zeta * sig_pow_value(psi3, p.a3 / p.b3)
    rate = central_rate(rhs, y, lambda v: law(v)[1][2])
    assert rate == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_laws_at_rest_leave_the_reference_inputs():
    p = ControllerParams()
    assert x1_law(0.0, 0.0, 0.7, p) == 0.7
    v2, psi = x23_law(0.0, 0.0, 0.0, 1.0, -0.4, 0.0, p)
    assert v2 == -0.4 and psi == (0.0, 0.0, 0.0)
    v2, psi = printed_x23_law(0.0, 0.0, 0.0, 0.0, 0.0, -0.4, p)
    assert v2 == -0.4 and psi == (0.0, 0.0, 0.0)


def test_x23_law_divides_by_the_gain_ratio_through_its_regularised_inverse():
    """At and above min_gain_ratio the law divides by the ratio; below it the correction
    shrinks to 0 with the ratio, and keeps the ratio's sign: where the actual gain g_u and
    g_d differ in sign (a robot whose turn rate passes zero in a transient), the correction
    turns round instead of pushing the wrong way."""
    p = ControllerParams()
    args = (0.1, 0.2, 0.3)
    plain = x23_law(*args, 1.0, 0.0, 0.0, p)[0]
    assert x23_law(*args, 2.0, 0.0, 0.0, p)[0] == plain / 2.0
    assert x23_law(*args, -2.0, 0.0, 0.0, p)[0] == -plain / 2.0
    tiny = x23_law(*args, 1e-9, 0.0, 0.0, p)[0]
    assert math.isfinite(tiny) and abs(tiny) < 1e-6 * abs(plain)
    assert x23_law(*args, -0.05, 0.0, 0.0, p)[0] * plain < 0


def test_x23_law_at_zero_channel_gain_is_x2_tracking():
    """With n(g_d) = 0 and F = 1 (g_d = 0), psi2 = x2e and no x3 term enters."""
    p = ControllerParams()
    v2, psi = x23_law(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, p, free_e2=0.3, free_w2=-0.1)
    assert psi[0] == 0.0 and psi[1] == pytest.approx(0.3)
    assert x23_law(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, p, 0.3, 0.2)[0] < v2     # x2e' is damped
