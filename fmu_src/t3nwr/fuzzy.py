"""Type-3 fuzzy logic system (paper section 3, eqs. 5-24), vectorised with numpy.

Structure (the paper's eqs. 5-8 and 20-23 are garbled; this is our reading, see
docs/paper-deviations.md):

* Each input x_i has n sets with centre C, left spread sl and right spread sr.  With the
  normalised distance r = |x - C| / (sl if x <= C else sr), clipped to [0, 1], the type-3 set
  is sliced at secondary levels sigma in (0, 1].  At level sigma its upper and lower
  memberships are
      Z_up(x | sigma) = 1 - r ** (fou ** (1 - sigma))
      Z_lo(x | sigma) = 1 - r ** (fou ** -(1 - sigma))
  (eqs. 5-8: the exponents c and 1/c of the garbled equations).  fou >= 1 sets the width of the
  footprint of uncertainty; at sigma = 1 both collapse to the triangle 1 - r.
* There are n_slices slices; slice i has a lower level sigma_lo[i] and an upper level
  sigma_up[i] (the paper's underline/overline sigma_i).
* Rule firing is the product over inputs (eqs. 9-12), upper memberships give beta_up,
  lower memberships give beta_lo, at each of the 2 * n_slices levels.
* Type reduction (eqs. 14-16) and the same output as f = theta^T Omega (eqs. 17-23).  theta has
  four blocks of n_rules (eq. 19): [theta_lo at sigma_lo, theta_lo at sigma_up,
  theta_up at sigma_lo, theta_up at sigma_up]; it is shared by all slices.
* Learning (eq. 24): theta <- theta + rate * Omega * (y - f).
"""
from dataclasses import dataclass, field

import numpy as np


def grid_sets(lo, hi, n):
    """Centres evenly spaced on [lo, hi]; each spread reaches the neighbouring centre."""
    centres = np.linspace(lo, hi, n)
    gaps = np.diff(centres)
    left = np.concatenate([[gaps[0]], gaps])
    right = np.concatenate([gaps, [gaps[-1]]])
    return centres, left, right


# Ranges of the paper scenario (SCENARIO.md: x1d, x2d grow about 1 per second to ~21.5 and
# ~19.8; x3d falls to about -1.2e5 at 20 s), with margin for the initial errors.
SCENARIO_RANGES = ((0.0, 24.0), (-4.0, 24.0), (-1.4e5, 1.0e4))


@dataclass
class T3FLSConfig:
    ranges: tuple = SCENARIO_RANGES
    sets_per_input: int = 3
    n_slices: int = 2
    fou: float = 2.0
    # Explicit sets override ranges/sets_per_input: a list of (centres, left, right) per input.
    sets: list = field(default=None)

    def input_sets(self):
        if self.sets is not None:
            return [tuple(np.asarray(a, float) for a in s) for s in self.sets]
        return [grid_sets(lo, hi, self.sets_per_input) for lo, hi in self.ranges]

    def levels(self):
        """(sigma_lo, sigma_up): 2 n_slices levels evenly spaced in (0, 1]."""
        m = np.arange(1, 2 * self.n_slices + 1) / (2 * self.n_slices)
        return m[0::2], m[1::2]


class T3FLS:
    """f(x) = theta^T Omega(x) for a 3-input type-3 fuzzy system."""

    def __init__(self, config=None):
        self.config = config or T3FLSConfig()
        sets = self.config.input_sets()
        if any(len(c) < 1 or np.any(np.diff(c) <= 0) for c, _, _ in sets):
            raise ValueError("fuzzy set centres must be strictly increasing")
        if any(np.any(l <= 0) or np.any(r <= 0) for _, l, r in sets):
            raise ValueError("fuzzy set spreads must be positive")
        if self.config.fou < 1.0:
            raise ValueError("fou must be >= 1")
        self.centres = [c for c, _, _ in sets]
        self.left = [l for _, l, _ in sets]
        self.right = [r for _, _, r in sets]
        self.lo_bound = np.array([c[0] for c in self.centres])
        self.hi_bound = np.array([c[-1] for c in self.centres])
        sig_lo, sig_up = self.config.levels()
        # Level axis k = 0..2n-1, ordered [sigma_lo of every slice, sigma_up of every slice].
        self.sigma = np.concatenate([sig_lo, sig_up])
        self.n_slices = len(sig_lo)
        fou = self.config.fou
        self.p_up = fou ** (1.0 - self.sigma)            # exponents of upper memberships
        self.p_lo = fou ** -(1.0 - self.sigma)           # exponents of lower memberships
        self.shape = tuple(len(c) for c in self.centres)
        self.n_rules = int(np.prod(self.shape))
        self.n_params = 4 * self.n_rules
        self._lo, self._hi = self.lo_bound.tolist(), self.hi_bound.tolist()
        self._one = _Workspace(self, 1)

    def memberships(self, i, xi):
        """Upper and lower memberships of input i at every level: two arrays (levels, sets)."""
        x = self.lo_bound.tolist()
        x[i] = xi
        z = self._one.memberships_at(x)
        cols = slice(sum(self.shape[:i]), sum(self.shape[:i + 1]))
        return z[cols, 0::2].T.copy(), z[cols, 1::2].T.copy()

    def regressor(self, x):
        """Omega(x) (eqs. 18, 20-23), theta^T Omega = type-reduced output (eqs. 14-16), in a
        buffer of this T3-FLS that the next call overwrites."""
        return self._one.regressors(x)[0]

    def workspace(self, points):
        """Buffers of the regressors of `points` inputs at once (one evaluation costs little
        more than one of a single input: numpy's per-call cost is most of it)."""
        return _Workspace(self, points)

    def omega(self, x):
        """Omega(x) as a new array."""
        return self.regressor(x).copy()

    def output(self, theta, x):
        """f = theta^T Omega (eq. 17); returns (f, Omega)."""
        om = self.omega(x)
        return float(theta @ om), om

    @staticmethod
    def learn(theta, om, error, rate):
        """Eq. 24: theta + rate * Omega * (y - y_hat), in place; returns theta."""
        theta += rate * error * om
        return theta


class _Workspace:
    """Constant matrices and buffers for the regressors of `points` inputs at once, which
    allocate nothing: the controller evaluates them four times per RK4 step
    (harness/bench.py measures it).

    Rows of the membership and firing arrays run over (point, level, side): point 0's up at
    level 0, its lo at level 0, its up at level 1, ..., then point 1's.  Every step is an
    elementwise operation on arrays of one shape or a product with a constant 0/1 matrix
    (exact: it adds zeros), because on arrays this small numpy's broadcasting costs more than
    the arithmetic.
    """

    def __init__(self, fls, points):
        n_lev = len(fls.sigma)
        n_rows = points * 2 * n_lev
        self.fls = fls
        owner = np.repeat(np.arange(3), fls.shape)
        centre = np.concatenate(fls.centres)
        n_sets = len(centre)
        # [x of every point, 1] -> d = x - C for every set at every row, twice; divided by
        # -left and by right, the larger of the two is r = |d| over the spread on d's side
        # (the division comes after the product, so that r is exactly 1 at a neighbouring
        # centre)
        pick = np.zeros((n_sets, points, 2 * n_lev, 3 * points + 1))
        for q in range(points):
            pick[:, q, :, 3 * q:3 * q + 3] = np.eye(3)[owner][:, None, :]
        pick[..., -1] = -centre[:, None, None]
        pick = pick.reshape(n_sets * n_rows, 3 * points + 1)
        self._distance = np.vstack([pick, pick])
        self._spread = np.concatenate([np.repeat(-np.concatenate(fls.left), n_rows),
                                       np.repeat(np.concatenate(fls.right), n_rows)])
        self._x = np.ones(3 * points + 1)                  # [clipped x of every point, 1]
        size = n_sets * n_rows
        self._both = np.empty(2 * size)
        self._left_side, self._right_side = self._both[:size], self._both[size:]
        self._ones = np.ones(size)
        self._r = self._left_side.reshape(n_sets, n_rows)
        exponents = np.column_stack([fls.p_up, fls.p_lo]).reshape(1, -1)
        self._p = np.tile(exponents, (n_sets, points))
        self._z = np.empty((n_sets, n_rows))               # memberships: (set, row)
        self._z_flat = self._z.reshape(size)
        # z[gather] = [membership in input 1's set of each rule; input 2's; input 3's],
        # one (rules, rows) block each
        n_rules = fls.n_rules
        sets = np.indices(fls.shape).reshape(3, -1)        # rule -> set index per input
        first = np.concatenate([[0], np.cumsum(fls.shape)[:-1]])
        self._gather = np.concatenate([first[i] + sets[i] for i in range(3)])
        self._factors = np.empty((3 * n_rules, n_rows))
        self._f1, self._f2, self._f3 = (self._factors[i * n_rules:(i + 1) * n_rules]
                                        for i in range(3))
        self._beta_t = np.empty((n_rules, n_rows))         # firing: (rule, row)
        self._beta_flat = self._beta_t.reshape(n_rules * n_rows)
        # firings -> the sum of upper and lower firings of each row's level over all rules
        # (eqs. 15, 16), one product: (rule, row) -> row, summed by levels
        self._level_sum = np.tile(np.kron(np.eye(points * n_lev), np.ones((2, 2))), (n_rules, 1))
        self._per_level = np.empty(n_rows)
        # sigma_i / sum(sigma) of eq. 14, for both rows of level i
        self._weight = np.tile(np.repeat(fls.sigma / np.sum(fls.sigma), 2), points)
        self._coef = np.empty(n_rows)
        # Omega = blocks @ beta: per point, block rows [lo at sig_lo, lo at sig_up, up at
        # sig_lo, up at sig_up] (eq. 19: theta is the same for all slices, so the slices of a
        # side add up) over that point's rows; blocks = pattern * coef, written as a product
        # with a 0/1 matrix
        n = fls.n_slices
        pattern = np.zeros((4, n_lev, 2))                  # (block, level, up/lo)
        pattern[0, :n, 1] = pattern[1, n:, 1] = pattern[2, :n, 0] = pattern[3, n:, 0] = 1.0
        pattern = pattern.reshape(4, 2 * n_lev)
        self._scatter = np.zeros((points * 4, n_rows, n_rows))
        for q in range(points):
            rows = q * 2 * n_lev + np.arange(2 * n_lev)
            for b in range(4):
                self._scatter[4 * q + b, rows, rows] = pattern[b]
        self._scatter = self._scatter.reshape(points * 4 * n_rows, n_rows)
        self._blocks = np.empty(points * 4 * n_rows)
        self._blocks_2d = self._blocks.reshape(points * 4, n_rows)
        self._omega = np.empty(points * fls.n_params)
        self._omega_2d = self._omega.reshape(points * 4, n_rules)
        self.omegas = tuple(self._omega[q * fls.n_params:(q + 1) * fls.n_params]
                            for q in range(points))

    def memberships_at(self, x):
        """Memberships of every set at every row into self._z; x: the inputs of every point,
        one after the other (clipped)."""
        self._x[:-1] = x
        both = self._both
        self._distance.dot(self._x, both)
        np.divide(both, self._spread, both)
        r = np.maximum(self._left_side, self._right_side, out=self._left_side)
        np.minimum(r, self._ones, out=r)
        z = np.power(self._r, self._p, self._z)            # r ** p for every row at once
        np.subtract(self._ones, self._z_flat, self._z_flat)
        return z

    def regressors(self, *points):
        """Omega at each of the points (three inputs each), as views of one buffer."""
        (lo1, lo2, lo3), (hi1, hi2, hi3) = self.fls._lo, self.fls._hi
        clipped = []
        for x in points:            # written out: a comprehension costs a third more
            clipped += (min(max(x[0], lo1), hi1), min(max(x[1], lo2), hi2),
                        min(max(x[2], lo3), hi3))
        self.memberships_at(clipped)
        # rule firing, the product over the inputs (eqs. 9-12), for every row
        self._z.take(self._gather, 0, self._factors, mode="wrap")   # raise would buffer
        beta_t = np.multiply(self._f1, self._f2, self._beta_t)
        np.multiply(beta_t, self._f3, beta_t)
        # sigma_i / sum(sigma) / (sum of upper + lower firings at level i) (eqs. 14-16)
        self._beta_flat.dot(self._level_sum, self._per_level)
        np.divide(self._weight, self._per_level, self._coef)
        self._scatter.dot(self._coef, self._blocks)
        self._blocks_2d.dot(beta_t.T, self._omega_2d)
        return self.omegas
