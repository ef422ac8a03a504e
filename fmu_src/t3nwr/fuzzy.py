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
        # Flat copies of all inputs' sets, so memberships of every input take one numpy pass.
        self._workspace()

    def _workspace(self):
        """Constant matrices and buffers for regressor(), which allocates nothing: the
        controller evaluates it four times per RK4 step (harness/bench.py measures it).

        Rows of the membership and firing arrays run over (level, side): up at level 0, lo
        at level 0, up at level 1, ...  Every step is an elementwise operation on arrays of
        one shape or a product with a constant 0/1 matrix (exact: it adds zeros), because on
        arrays this small numpy's broadcasting and keyword out= cost more than the arithmetic.
        """
        n_lev, n_rows = len(self.sigma), 2 * len(self.sigma)
        owner = np.repeat(np.arange(3), self.shape)
        centre = np.concatenate(self.centres)
        n_sets = len(centre)
        # [x, 1] -> d = x - C for every set, repeated for every row, twice; divided by -left
        # and by right, the larger of the two is r = |d| over the spread on d's side (the
        # division comes after the product, so that r is exactly 1 at a neighbouring centre)
        pick = np.repeat(np.hstack([np.eye(3)[owner], -centre[:, None]]), n_rows, axis=0)
        self._distance = np.vstack([pick, pick])
        self._spread = np.concatenate([np.repeat(-np.concatenate(self.left), n_rows),
                                       np.repeat(np.concatenate(self.right), n_rows)])
        self._x = np.ones(4)                               # [clipped x, 1]
        self._lo, self._hi = self.lo_bound.tolist(), self.hi_bound.tolist()
        size = n_sets * n_rows
        self._both = np.empty(2 * size)
        self._left_side, self._right_side = self._both[:size], self._both[size:]
        self._ones = np.ones(size)
        self._r = self._left_side.reshape(n_sets, n_rows)
        self._p = np.tile(np.column_stack([self.p_up, self.p_lo]).reshape(1, n_rows), (n_sets, 1))
        self._z = np.empty((n_sets, n_rows))               # memberships: (set, row)
        self._z_flat = self._z.reshape(size)
        # z[gather] = [membership in input 1's set of each rule; input 2's; input 3's],
        # one (rules, rows) block each
        sets = np.indices(self.shape).reshape(3, -1)       # rule -> set index per input
        first = np.concatenate([[0], np.cumsum(self.shape)[:-1]])
        self._gather = np.concatenate([first[i] + sets[i] for i in range(3)])
        self._factors = np.empty((3 * self.n_rules, n_rows))
        self._f1, self._f2, self._f3 = (self._factors[i * self.n_rules:(i + 1) * self.n_rules]
                                        for i in range(3))
        self._beta_t = np.empty((self.n_rules, n_rows))    # firing: (rule, row)
        self._beta_flat = self._beta_t.reshape(self.n_rules * n_rows)
        # firings -> the sum of upper and lower firings of each row's level over all rules
        # (eqs. 15, 16), one product: (rule, row) -> row, summed by levels
        self._level_sum = np.tile(np.kron(np.eye(n_lev), np.ones((2, 2))), (self.n_rules, 1))
        self._per_level = np.empty(n_rows)
        # sigma_i / sum(sigma) of eq. 14, for both rows of level i
        self._weight = np.repeat(self.sigma / np.sum(self.sigma), 2)
        self._coef = np.empty(n_rows)
        # Omega = blocks @ beta: block rows [lo at sig_lo, lo at sig_up, up at sig_lo, up at
        # sig_up] (eq. 19: theta is the same for all slices, so the slices of a side add up);
        # blocks = pattern * coef, written as a product with a 0/1 matrix
        n = self.n_slices
        pattern = np.zeros((4, n_lev, 2))                  # (block, level, up/lo)
        pattern[0, :n, 1] = pattern[1, n:, 1] = pattern[2, :n, 0] = pattern[3, n:, 0] = 1.0
        pattern = pattern.reshape(4, n_rows)
        self._scatter = np.zeros((4 * n_rows, n_rows))
        for b in range(4):
            self._scatter[b * n_rows + np.arange(n_rows), np.arange(n_rows)] = pattern[b]
        self._blocks = np.empty(4 * n_rows)
        self._blocks_2d = self._blocks.reshape(4, n_rows)
        self._omega = np.empty(self.n_params)
        self._omega_2d = self._omega.reshape(4, self.n_rules)

    def _memberships_at(self, x4):
        """Memberships of every set at every row into self._z; x4 = [x1, x2, x3, 1]."""
        both = self._both
        self._distance.dot(x4, both)
        np.divide(both, self._spread, both)
        r = np.maximum(self._left_side, self._right_side, out=self._left_side)
        np.minimum(r, self._ones, out=r)
        z = np.power(self._r, self._p, self._z)            # r ** p for every row at once
        np.subtract(self._ones, self._z_flat, self._z_flat)
        return z

    def memberships(self, i, xi):
        """Upper and lower memberships of input i at every level: two arrays (levels, sets)."""
        x4 = np.append(self.lo_bound, 1.0)
        x4[i] = xi
        z = self._memberships_at(x4)
        cols = slice(sum(self.shape[:i]), sum(self.shape[:i + 1]))
        return z[cols, 0::2].T.copy(), z[cols, 1::2].T.copy()

    def regressor(self, x):
        """Omega(x) (eqs. 18, 20-23), theta^T Omega = type-reduced output (eqs. 14-16), in a
        buffer of this T3-FLS that the next call overwrites."""
        lo, hi = self._lo, self._hi
        self._x[:3] = (min(max(x[0], lo[0]), hi[0]), min(max(x[1], lo[1]), hi[1]),
                       min(max(x[2], lo[2]), hi[2]))
        self._memberships_at(self._x)
        # rule firing, the product over the inputs (eqs. 9-12), for every row
        self._z.take(self._gather, 0, self._factors, mode="wrap")   # raise would buffer
        beta_t = np.multiply(self._f1, self._f2, self._beta_t)
        np.multiply(beta_t, self._f3, beta_t)
        # sigma_i / sum(sigma) / (sum of upper + lower firings at level i) (eqs. 14-16)
        self._beta_flat.dot(self._level_sum, self._per_level)
        np.divide(self._weight, self._per_level, self._coef)
        self._scatter.dot(self._coef, self._blocks)
        self._blocks_2d.dot(beta_t.T, self._omega_2d)
        return self._omega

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
