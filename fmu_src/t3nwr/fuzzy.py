"""Type-3 fuzzy logic system (paper section 3, eqs. 5-24).

The paper's eqs. 5-8 and 20-23 are garbled; this is our reading (docs/paper-deviations.md,
defect 5).  The plain form of it is `regressor_reference`, which follows the equations rule
by rule and slice by slice; `T3FLS.regressor` computes the same Omega(x) with constant index
matrices and buffers made once (`_Workspace`), which the controller evaluates four times per
RK4 step.  The tests pin the two to each other.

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
import itertools

import numpy as np

from .paper import FUZZY_RANGES


def grid_sets(lo, hi, n):
    """Evenly spaced fuzzy sets of one input, each reaching its neighbours' centres.

    Parameters
    ----------
    lo, hi : float
        The first and the last centre.
    n : int
        Number of sets (at least 2).

    Returns
    -------
    centres, left, right : numpy.ndarray
        The centres C, evenly spaced on [lo, hi], and the left and right spreads sl, sr of
        eqs. 5-8: each the gap to the neighbouring centre (the outer sets' outer spreads
        copy their inner ones).
    """
    centres = np.linspace(lo, hi, n)
    gaps = np.diff(centres)
    left = np.concatenate([[gaps[0]], gaps])
    right = np.concatenate([gaps, [gaps[-1]]])
    return centres, left, right


@dataclass
class T3FLSConfig:
    """The structure of a T3-FLS.

    Parameters
    ----------
    ranges : tuple of (float, float)
        Per input, the first and last centre of its evenly spaced sets (default
        ``t3nwr.paper.FUZZY_RANGES``).
    sets_per_input : int
        Number of sets per input; the rules are every combination, sets_per_input ** 3.
    n_slices : int
        Number of slices of the secondary membership, each with a lower and an upper level.
    fou : float
        Width of the footprint of uncertainty, >= 1 (eqs. 5-8; 1: type-1 sets).
    sets : list, optional
        Explicit sets, overriding `ranges` and `sets_per_input`: per input a tuple
        (centres, left spreads, right spreads).
    """
    ranges: tuple = FUZZY_RANGES
    sets_per_input: int = 3
    n_slices: int = 2
    fou: float = 2.0
    # Explicit sets override ranges/sets_per_input: a list of (centres, left, right) per input.
    sets: list = field(default=None)

    def input_sets(self):
        """The sets of every input.

        Returns
        -------
        list of tuple of numpy.ndarray
            Per input, (centres, left spreads, right spreads).
        """
        if self.sets is not None:
            return [tuple(np.asarray(a, float) for a in s) for s in self.sets]
        return [grid_sets(lo, hi, self.sets_per_input) for lo, hi in self.ranges]

    def levels(self):
        """The secondary levels of the slices (the sigma_i of eqs. 14-16).

        Returns
        -------
        sigma_lo, sigma_up : numpy.ndarray
            The lower and the upper level of each slice: the 2 n_slices levels
            1 / (2 n_slices), ..., 1 evenly spaced in (0, 1], alternately.
        """
        m = np.arange(1, 2 * self.n_slices + 1) / (2 * self.n_slices)
        return m[0::2], m[1::2]


def regressor_reference(fls, x):
    """Omega(x) of a T3-FLS by the plain equations, one rule and one level at a time.

    The reference form of `T3FLS.regressor`, which computes the same with index matrices.
    The inputs are clipped to the outermost centres, so that some rule always fires.  For
    each of the 2 n_slices levels sigma (the slices' lower levels, then their upper ones):

    1. memberships (eqs. 5-8): with r = min(|x_i - C| / spread on x_i's side of C, 1),
       Z_up = 1 - r ** (fou ** (1 - sigma)) and Z_lo = 1 - r ** (fou ** -(1 - sigma));
    2. firing (eqs. 9-12): beta_up and beta_lo of rule l, the products over the three
       inputs of the memberships of the rule's sets;
    3. type reduction (eqs. 14-16): the level's weight
       sigma / sum(sigma) / sum_l (beta_up + beta_lo);
    4. regressor blocks (eqs. 17-23): the weighted beta_lo goes into block 0 (theta_lo at
       the slices' lower levels) or 1 (at their upper levels), beta_up into block 2 or 3;
       theta is shared by the slices (eq. 19), so the slices of a block add up.

    Parameters
    ----------
    fls : T3FLS
        The system (its sets, levels and fou).
    x : sequence of float
        The three inputs.

    Returns
    -------
    numpy.ndarray
        Omega(x), 4 n_rules entries with theta^T Omega the type-reduced output (eq. 17);
        the entries are >= 0 and sum to 1.
    """
    x = [min(max(float(x[i]), fls.centres[i][0]), fls.centres[i][-1]) for i in range(3)]
    fou, n_rules, n_slices = fls.config.fou, fls.n_rules, fls.n_slices
    rules = list(itertools.product(*(range(len(c)) for c in fls.centres)))  # C order
    omega = np.zeros(4 * n_rules)
    sigma_sum = float(np.sum(fls.sigma))
    for k, sigma in enumerate(fls.sigma.tolist()):
        p_up, p_lo = fou ** (1.0 - sigma), fou ** -(1.0 - sigma)
        # eqs. 5-8: the memberships of every set of every input at this level
        z_up, z_lo = [], []
        for i in range(3):
            up_i, lo_i = [], []
            for c, left, right in zip(fls.centres[i], fls.left[i], fls.right[i]):
                r = min(abs(x[i] - c) / (left if x[i] <= c else right), 1.0)
                up_i.append(1.0 - r ** p_up)
                lo_i.append(1.0 - r ** p_lo)
            z_up.append(up_i)
            z_lo.append(lo_i)
        # eqs. 9-12: the firing of every rule, the product over the inputs
        beta_up = [z_up[0][a] * z_up[1][b] * z_up[2][c] for a, b, c in rules]
        beta_lo = [z_lo[0][a] * z_lo[1][b] * z_lo[2][c] for a, b, c in rules]
        # eqs. 14-16: the level's share of the type-reduced output
        weight = sigma / sigma_sum / (sum(beta_up) + sum(beta_lo))
        # eqs. 17-23: into the blocks of theta at this kind of level (eq. 19)
        upper_level = k >= n_slices
        lo_block, up_block = (1, 3) if upper_level else (0, 2)
        for l in range(n_rules):
            omega[lo_block * n_rules + l] += weight * beta_lo[l]
            omega[up_block * n_rules + l] += weight * beta_up[l]
    return omega


class T3FLS:
    """A three-input type-3 fuzzy system, f(x) = theta^T Omega(x) (section 3, eq. 17).

    Parameters
    ----------
    config : T3FLSConfig, optional
        Sets, slices and footprint (default: ``T3FLSConfig()``, 3 sets per input over the
        scenario's ranges, 2 slices, fou 2).

    Attributes
    ----------
    centres, left, right : list of numpy.ndarray
        Per input, the centres and the left and right spreads of its sets.
    sigma : numpy.ndarray
        The 2 n_slices levels: the slices' lower levels, then their upper ones.
    n_rules : int
        The number of rules, one per combination of sets.
    n_params : int
        The length of theta and Omega, 4 n_rules (eq. 19).

    Raises
    ------
    ValueError
        If centres are not strictly increasing, a spread is not positive or fou < 1.
    """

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
        """The memberships of one input's sets at every level (eqs. 5-8).

        Parameters
        ----------
        i : int
            The input, 0, 1 or 2.
        xi : float
            Its value, not clipped (far enough beyond the outermost centres every
            membership is 0).

        Returns
        -------
        upper, lower : numpy.ndarray
            Shape (2 n_slices, sets of input i): Z_up and Z_lo at each level of `sigma`.
        """
        x = self.lo_bound.tolist()
        x[i] = xi
        z = self._one.memberships_at(x)
        cols = slice(sum(self.shape[:i]), sum(self.shape[:i + 1]))
        return z[cols, 0::2].T.copy(), z[cols, 1::2].T.copy()

    def regressor(self, x):
        """Omega(x) (eqs. 18-23) into a buffer of this T3-FLS.

        theta^T Omega is the type-reduced output of eqs. 14-16.  `regressor_reference` is
        the same computation written plainly; this one allocates nothing.

        Parameters
        ----------
        x : sequence of float
            The three inputs (clipped to the outermost centres).

        Returns
        -------
        numpy.ndarray
            Omega(x), n_params entries, in a buffer that the next call overwrites.
        """
        return self._one.regressors(x)[0]

    def workspace(self, points):
        """Buffers to evaluate the regressors of several inputs at once.

        One evaluation of several points costs little more than one of a single point:
        numpy's per-call cost is most of it.

        Parameters
        ----------
        points : int
            How many inputs each evaluation takes.

        Returns
        -------
        _Workspace
            Its ``regressors(x_1, ..., x_points)`` gives Omega at each, as views of one
            buffer.
        """
        return _Workspace(self, points)

    def omega(self, x):
        """Omega(x) (eqs. 18-23) as a new array.

        Parameters
        ----------
        x : sequence of float
            The three inputs.

        Returns
        -------
        numpy.ndarray
            A copy of `regressor` (x).
        """
        return self.regressor(x).copy()

    def output(self, theta, x):
        """The fuzzy system's output f = theta^T Omega(x) (eq. 17).

        Parameters
        ----------
        theta : numpy.ndarray
            The rule consequents, n_params entries (eq. 19).
        x : sequence of float
            The three inputs.

        Returns
        -------
        f : float
            The output, in the unit of theta.
        omega : numpy.ndarray
            Omega(x), a new array.
        """
        om = self.omega(x)
        return float(theta @ om), om

    @staticmethod
    def learn(theta, om, error, rate):
        """One learning step of eq. 24, theta <- theta + rate Omega (y - y_hat), in place.

        Parameters
        ----------
        theta : numpy.ndarray
            The rule consequents, updated in place.
        om : numpy.ndarray
            Omega at the input learnt.
        error : float
            y - y_hat, the target minus the output.
        rate : float
            The learning rate (the paper's epsilon of eq. 24).

        Returns
        -------
        numpy.ndarray
            theta.
        """
        theta += rate * error * om
        return theta


class _Workspace:
    """Constant matrices and buffers for the regressors of `points` inputs at once.

    The fast form of `regressor_reference`: it allocates nothing, because the controller
    evaluates it four times per RK4 step.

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
        """The memberships of every set at every row (eqs. 5-8), into a buffer.

        Parameters
        ----------
        x : sequence of float
            The inputs of every point, one point after the other (clipped already).

        Returns
        -------
        numpy.ndarray
            Shape (sets, rows): 1 - r ** p for the row's level and side.
        """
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
        """Omega (eqs. 9-23) at each of the points.

        Parameters
        ----------
        *points : sequence of float
            `points` inputs of three values each (clipped here to the outermost centres).

        Returns
        -------
        tuple of numpy.ndarray
            Omega at each point, views of one buffer that the next call overwrites.
        """
        (lo1, lo2, lo3), (hi1, hi2, hi3) = self.fls._lo, self.fls._hi
        clipped = []
        for x in points:            # written out: faster than a comprehension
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
