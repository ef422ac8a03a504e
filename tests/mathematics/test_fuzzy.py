"""t3nwr.fuzzy: the T3-FLS (paper section 3) against its definition, written here a second time
with loops, and the fast T3FLS.regressor against the package's plain regressor_reference."""
import itertools
import math

import numpy as np
import pytest

from t3nwr.fuzzy import T3FLS, T3FLSConfig, grid_sets, regressor_reference
from t3nwr.paper import FUZZY_RANGES

RNG = np.random.default_rng(7)


def scenario_points(n):
    lo = np.array([r[0] for r in FUZZY_RANGES])
    hi = np.array([r[1] for r in FUZZY_RANGES])
    return lo + (hi - lo) * RNG.random((n, 3))


def plain_membership(x, c, left, right, p):
    """1 - r^p with r the distance to the centre over the spread on that side; 0 outside."""
    spread = left if x <= c else right
    r = abs(x - c) / spread
    return 0.0 if r >= 1.0 else 1.0 - r ** p


def plain_output(fls, theta, x):
    """Eqs. 9-16 with explicit loops: firing by product, per-level type reduction, weighting
    by the levels.  theta blocks (eq. 19): [lo@sig_lo, lo@sig_up, up@sig_lo, up@sig_up]."""
    x = [min(max(x[i], fls.centres[i][0]), fls.centres[i][-1]) for i in range(3)]
    n = fls.n_slices
    nr = fls.n_rules
    blocks = {("lo", "siglo"): theta[:nr], ("lo", "sigup"): theta[nr:2 * nr],
              ("up", "siglo"): theta[2 * nr:3 * nr], ("up", "sigup"): theta[3 * nr:]}
    num = den = 0.0
    for k, sigma in enumerate(fls.sigma):
        side = "siglo" if k < n else "sigup"
        p_up = fls.config.fou ** (1.0 - sigma)
        p_lo = fls.config.fou ** -(1.0 - sigma)
        top = bottom = 0.0
        for l, combo in enumerate(itertools.product(*[range(len(c)) for c in fls.centres])):
            b_up = b_lo = 1.0
            for i, j in enumerate(combo):
                args = (x[i], fls.centres[i][j], fls.left[i][j], fls.right[i][j])
                b_up *= plain_membership(*args, p_up)
                b_lo *= plain_membership(*args, p_lo)
            top += b_up * blocks[("up", side)][l] + b_lo * blocks[("lo", side)][l]
            bottom += b_up + b_lo
        num += sigma * top / bottom          # eq. 14 with l_i of eqs. 15, 16
        den += sigma
    return num / den


@pytest.mark.parametrize("sets_per_input,n_slices", [(3, 2), (3, 3), (4, 2), (5, 1)])
def test_theta_omega_equals_plain_type_reduction(sets_per_input, n_slices):
    fls = T3FLS(T3FLSConfig(sets_per_input=sets_per_input, n_slices=n_slices))
    for x in scenario_points(20):
        theta = RNG.normal(0.0, 1e3, fls.n_params)
        f, om = fls.output(theta, x)
        assert f == pytest.approx(plain_output(fls, theta, x), rel=1e-12, abs=1e-12 * 1e3)
        assert om.sum() == pytest.approx(1.0, abs=1e-12)


def test_output_lies_between_rule_consequents():
    fls = T3FLS()
    for x in scenario_points(200):
        theta = RNG.normal(0.0, 10.0, fls.n_params)
        f, _ = fls.output(theta, x)
        assert theta.min() - 1e-12 <= f <= theta.max() + 1e-12


def test_memberships_bounded_ordered_one_at_centre_zero_outside():
    fls = T3FLS(T3FLSConfig(n_slices=3, fou=3.0))
    for i in range(3):
        c, left, right = fls.centres[i], fls.left[i], fls.right[i]
        lo_x, hi_x = c[0] - 2 * left[0], c[-1] + 2 * right[-1]
        for xi in np.linspace(lo_x, hi_x, 401):
            up, lo = fls.memberships(i, xi)
            assert np.all((0.0 <= lo) & (lo <= up) & (up <= 1.0))
            outside = (xi <= c - left) | (xi >= c + right)
            assert np.all(up[:, outside] == 0.0) and np.all(lo[:, outside] == 0.0)
        for j, cj in enumerate(c):
            up, lo = fls.memberships(i, cj)
            assert np.all(up[:, j] == 1.0) and np.all(lo[:, j] == 1.0)


def test_footprint_is_strict_below_top_level():
    """Type-3, not type-1: below sigma = 1 the lower membership is strictly under the upper."""
    fls = T3FLS()
    c, left = fls.centres[0], fls.left[0]
    up, lo = fls.memberships(0, c[1] - 0.5 * left[1])
    below_top = fls.sigma < 1.0
    assert np.all(lo[below_top, 1] < up[below_top, 1])


def test_eq24_learning_cuts_rmse_tenfold_over_scenario_range():
    """Offline learning with eq. 24 of f(x) = -x1 + 3 x2 (1 - x1^2)."""
    fls = T3FLS()

    def f(x):
        return -x[:, 0] + 3.0 * x[:, 1] * (1.0 - x[:, 0] ** 2)

    def points(n):   # the reference's range: x1d 2..22, x2d 0..20, x3d -1.2e5..0
        return np.column_stack([RNG.uniform(2, 22, n), RNG.uniform(0, 20, n),
                                RNG.uniform(-1.2e5, 0, n)])

    def rmse(theta, xs):
        return math.sqrt(np.mean([(fls.output(theta, x)[0] - y) ** 2 for x, y in zip(xs, f(xs))]))

    train, test = points(3000), points(500)
    theta = np.zeros(fls.n_params)
    before = rmse(theta, test)
    for x, y in zip(train, f(train)):
        y_hat, om = fls.output(theta, x)
        fls.learn(theta, om, y - y_hat, 1.0)
    assert rmse(theta, test) < before / 10.0


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="fou"):
        T3FLS(T3FLSConfig(fou=0.5))
    with pytest.raises(ValueError, match="spreads"):
        T3FLS(T3FLSConfig(sets=[([0, 1], [1, 0], [1, 1])] * 3))


# --- the fast path against the plain reference --------------------------------------------
REFERENCE_RNG = np.random.default_rng(19)


def points_within_and_beyond(n):
    """Inputs over the scenario's ranges and well beyond them on every side."""
    return REFERENCE_RNG.uniform([-10.0, -15.0, -3e5], [35.0, 35.0, 2e5], (n, 3))


@pytest.mark.parametrize("sets_per_input", [2, 3, 4, 6])
@pytest.mark.parametrize("n_slices", [1, 2, 3])
def test_regressor_is_the_plain_reference(sets_per_input, n_slices):
    """T3FLS.regressor (index matrices, buffers) equals regressor_reference (loops over rules
    and levels, eqs. 5-23) for several set and slice counts, inside the ranges and beyond."""
    fls = T3FLS(T3FLSConfig(sets_per_input=sets_per_input, n_slices=n_slices))
    points = np.vstack([points_within_and_beyond(60),
                        [c[0] for c in fls.centres], [c[-1] for c in fls.centres]])
    for x in points:
        expected = regressor_reference(fls, x)
        np.testing.assert_allclose(fls.regressor(x), expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("fou", [1.0, 1.5, 4.0])
def test_regressor_is_the_plain_reference_for_other_footprints_and_sets(fou):
    """Uneven explicit sets (other spreads on each side) and other footprints."""
    sets = [([0.0, 1.0, 5.0], [0.7, 1.0, 2.0], [1.0, 4.0, 3.0]),
            ([-4.0, 24.0], [28.0, 28.0], [28.0, 28.0]),
            ([-1e5, -1e3, 0.0, 5e3], [1e5, 9.9e4, 1e3, 5e3], [9.9e4, 1e3, 5e3, 5e3])]
    fls = T3FLS(T3FLSConfig(sets=sets, n_slices=2, fou=fou))
    for x in points_within_and_beyond(100):
        np.testing.assert_allclose(fls.regressor(x), regressor_reference(fls, x),
                                   rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("sets_per_input,n_slices", [(3, 2), (4, 3)])
def test_regressor_reference_is_the_type_reduced_output(sets_per_input, n_slices):
    """theta^T Omega of the reference is eqs. 9-16 computed directly (plain_output): the
    reference is the definition, not a copy of the fast path."""
    fls = T3FLS(T3FLSConfig(sets_per_input=sets_per_input, n_slices=n_slices))
    for x in points_within_and_beyond(20):
        theta = REFERENCE_RNG.normal(0.0, 1e3, fls.n_params)
        om = regressor_reference(fls, x)
        assert np.all(om >= 0.0) and om.sum() == pytest.approx(1.0, abs=1e-12)
        assert theta @ om == pytest.approx(plain_output(fls, theta, x), rel=1e-12, abs=1e-9)


def test_grid_sets_reach_the_neighbouring_centres():
    centres, left, right = grid_sets(-4.0, 24.0, 5)
    np.testing.assert_allclose(centres, [-4.0, 3.0, 10.0, 17.0, 24.0])
    np.testing.assert_allclose(left, [7.0] * 5)
    np.testing.assert_allclose(right, [7.0] * 5)
    np.testing.assert_allclose(centres[1:] - left[1:], centres[:-1])
    np.testing.assert_allclose(centres[:-1] + right[:-1], centres[1:])


def test_levels_are_evenly_spaced_and_interleaved():
    sig_lo, sig_up = T3FLSConfig(n_slices=3).levels()
    np.testing.assert_allclose(sig_lo, [1 / 6, 3 / 6, 5 / 6])
    np.testing.assert_allclose(sig_up, [2 / 6, 4 / 6, 1.0])


# --- the buffers of the fast path -----------------------------------------------------------
BUFFER_RNG = np.random.default_rng(11)


@pytest.mark.parametrize("sets", [2, 3, 5])
def test_regressors_of_two_points_are_each_ones_own(sets):
    """One evaluation for two inputs (T3FLS.workspace(2)) gives, to the bit, what one
    evaluation per input gives, inside the sets' ranges and beyond them."""
    fls = T3FLS(T3FLSConfig(sets_per_input=sets))
    pair = fls.workspace(2)
    for _ in range(200):
        a, b = (tuple(BUFFER_RNG.uniform([-5.0, -10.0, -2e5], [30.0, 30.0, 3e4]))
                for _ in range(2))
        om_a, om_b = pair.regressors(a, b)
        assert np.array_equal(om_a, fls.omega(a)) and np.array_equal(om_b, fls.omega(b))


def test_regressor_is_omega_and_reused_buffer():
    fls = T3FLS(T3FLSConfig(sets_per_input=4))
    first = fls.regressor((3.0, 2.0, -50.0))
    kept = first.copy()
    second = fls.regressor((10.0, 5.0, -7e4))
    assert second is first and not np.array_equal(kept, second)
    assert np.array_equal(fls.omega((3.0, 2.0, -50.0)), kept)
