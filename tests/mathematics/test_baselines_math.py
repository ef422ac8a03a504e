"""t3nwr.baselines: the SMC and T3-FLC baselines of Table 2, their shared pieces and their
loops in process (their FMUs are tested in tests/fmus/test_baseline_fmus.py)."""
import math

import pytest

from t3nwr.baselines import (SMCController, SMCParams, T3FLCController, T3FLCParams, channel,
                             e3_rate_model, sat, validate)
from t3nwr.model import Reference
from t3nwr.simulate import simulate_sampled

from harness.core.metrics import SIMULATE_TRACKING, tracking_summary


def late_max(result):
    """The largest |e| of a 20 s run after 10 s."""
    return tracking_summary(result, tracking=SIMULATE_TRACKING)["late_max_abs_e"]


def x3e_rmse(result):
    return tracking_summary(result, tracking=SIMULATE_TRACKING)["rmse"]["x3e"]


@pytest.mark.slow
def test_smc_integral_removes_the_offset_a_plain_surface_leaves():
    """phi is unknown to the SMC: without the integral its x3e settles near phi / lambda."""
    plain = simulate_sampled(SMCController(SMCParams(surface_integral_gain=0.0)), stop=20.0)
    full = simulate_sampled(SMCController(), stop=20.0)
    assert plain.ok and full.ok
    assert late_max(full) < 0.5 * late_max(plain)


@pytest.mark.slow
def test_t3flc_learning_reduces_the_error():
    """Learning lowers the x3 error the law leaves with its weights frozen at zero (by 13 %
    in RMSE and 19 % in late error at the defaults)."""
    frozen = simulate_sampled(T3FLCController(T3FLCParams(learning_rate=0.0)), stop=20.0)
    learning = simulate_sampled(T3FLCController(), stop=20.0)
    assert frozen.ok and learning.ok
    assert x3e_rmse(learning) < 0.9 * x3e_rmse(frozen)
    assert late_max(learning) < 0.9 * late_max(frozen)


def test_sat_clips_to_the_boundary_layer():
    assert [sat(z) for z in (-3.0, -1.0, -0.25, 0.0, 0.6, 1.0, 7.0)] == [
        -1.0, -1.0, -0.25, 0.0, 0.6, 1.0, 1.0]


@pytest.mark.parametrize("bad,match", [(dict(surface_gain=0.0), "surface_gain"),
                                       (dict(surface_integral_gain=-1.0), "surface_integral"),
                                       (dict(boundary_layer=math.nan), "boundary_layer")])
def test_validate_names_the_bad_gain(bad, match):
    assert validate(SMCParams()) == SMCParams()
    validate(SMCParams(surface_integral_gain=0.0))          # nonnegative: 0 is allowed
    with pytest.raises(ValueError, match=match):
        SMCController(SMCParams(**bad))


def test_channel_gain_along_the_reference_and_its_inverse():
    ref = Reference()
    t, xd = 1.5, (3.0, 1.2, -20.0)
    c = channel(ref, t, xd, threshold=6.0)
    (u1d, du1d, _), (u2d, du2d, _) = ref.inputs(t)
    assert (c.u1d, c.du1d, c.u2d, c.du2d) == (u1d, du1d, u2d, du2d)
    assert c.g == pytest.approx(u1d + 3.0 * (1.0 - 9.0), rel=1e-15)     # u1d + df/dx2(xd)
    assert c.dg == pytest.approx(du1d - 6.0 * xd[0] * u1d, rel=1e-15)  # d/dt along x1d' = u1d
    assert (c.inverse, c.free) == (1.0 / c.g, 0.0)                      # |g_d| >= 6 here
    assert c.inverse_rate == pytest.approx(-c.dg / c.g ** 2, rel=1e-15)
    # at x1d = sqrt(1 + u1d / 3) the gain is zero: no x3 authority, the surface is x2e's
    zero = channel(ref, t, (math.sqrt(1.0 + u1d / 3.0), 0.0, 0.0), threshold=6.0)
    assert zero.g == pytest.approx(0.0, abs=1e-12)
    assert zero.inverse == pytest.approx(0.0, abs=1e-12) and zero.free == pytest.approx(1.0)
    assert zero.inverse_rate == pytest.approx(3.0 * zero.dg / 36.0)     # n'(0) g_d'


def test_at_zero_channel_gain_the_surfaces_reduce_to_x2e():
    """Where g_d = 0 no x3 error is asked of x2e: the SMC's s2 is x2e and drives it back, and
    the T3-FLC's learning signal is 0 (its weights hold)."""
    ref = Reference()
    t = 1.5
    (u1d, _, _), (u2d, _, _) = ref.inputs(t)
    xd = (math.sqrt(1.0 + u1d / 3.0), 0.4, -3.0)
    smc, flc = SMCController(reference=ref), T3FLCController(reference=ref)
    for e2, e3 in ((0.1, 0.0), (0.1, 5.0), (-0.1, 5.0)):
        u1, u2, out = smc.control(t, smc.initial_state(xd), (0.0, e2, e3))
        assert out["s2"] == pytest.approx(e2, abs=1e-12)
        assert flc.control(t, flc.initial_state(xd), (0.0, e2, e3))[2]["sigma"] == \
            pytest.approx(0.0, abs=1e-12)
    z = smc.initial_state(xd)
    assert smc.control(t, z, (0.0, 0.1, 0.0))[1] < u2d < smc.control(t, z, (0.0, -0.1, 0.0))[1]


def test_e3_rate_model_is_eq28_linearised():
    ref = Reference()
    t, xd, e, u1 = 2.0, (4.0, 2.5, -80.0), (0.1, -0.05, 0.3), 1.3
    c = channel(ref, t, xd, 6.0)
    f = ref.model.f
    x = (xd[0] + e[0], xd[1] + e[1])
    # to first order in e, x2 u1 - x2d u1d + f(x) - f(xd)
    exact = x[1] * u1 - xd[1] * c.u1d + f(*x) - f(xd[0], xd[1])
    assert e3_rate_model(e, xd, u1, c) == pytest.approx(exact, abs=0.1)
    assert e3_rate_model((0.0, 0.0, 0.0), xd, c.u1d, c) == pytest.approx(0.0, abs=1e-12)
