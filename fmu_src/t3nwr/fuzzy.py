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
        self._c = np.concatenate(self.centres)
        self._l = np.concatenate(self.left)
        self._r = np.concatenate(self.right)
        self._owner = np.repeat(np.arange(3), self.shape)
        self._split = np.cumsum(self.shape)[:-1]
        self._p = np.concatenate([self.p_up, self.p_lo])[:, None]   # (2 levels, 1)

    def memberships(self, i, xi):
        """Upper and lower memberships of input i at every level: two arrays (levels, sets)."""
        x = np.array(self.lo_bound, float)
        x[i] = xi
        up, lo = self._all_memberships(x)
        return np.split(up, self._split, axis=1)[i], np.split(lo, self._split, axis=1)[i]

    def _all_memberships(self, x):
        d = x[self._owner] - self._c
        r = np.abs(d) / np.where(d <= 0.0, self._l, self._r)
        np.minimum(r, 1.0, out=r)
        with np.errstate(divide="ignore"):
            z = 1.0 - np.exp(self._p * np.log(r))        # r ** p for every level at once
        n = len(self.sigma)
        return z[:n], z[n:]

    def firing(self, x):
        """Rule firing (eqs. 9-12): beta_up, beta_lo, each (levels, n_rules)."""
        x = np.clip(np.asarray(x, float), self.lo_bound, self.hi_bound)
        up, lo = self._all_memberships(x)
        n = len(self.sigma)
        a, b = self._split
        both = np.stack([up, lo])                           # (2, levels, sets)
        prod = (both[:, :, :a, None, None] * both[:, :, None, a:b, None]
                * both[:, :, None, None, b:])
        prod = prod.reshape(2, n, -1)
        return prod[0], prod[1]

    def omega(self, x):
        """Regressor Omega (eqs. 18, 20-23) with theta^T Omega = type-reduced output (14-16)."""
        up, lo = self.firing(x)
        per_level = np.sum(up + lo, axis=1, keepdims=True)   # denominators of eqs. 15, 16
        weight = (self.sigma / np.sum(self.sigma))[:, None]   # sigma_i / sum(sigma) of eq. 14
        w_up = weight * up / per_level
        w_lo = weight * lo / per_level
        n = self.n_slices
        # Sum the slices that share a side (eq. 19: theta is the same for all slices).
        return np.concatenate([w_lo[:n].sum(0), w_lo[n:].sum(0), w_up[:n].sum(0), w_up[n:].sum(0)])

    def output(self, theta, x):
        """f = theta^T Omega (eq. 17); returns (f, Omega)."""
        om = self.omega(x)
        return float(theta @ om), om

    @staticmethod
    def learn(theta, om, error, rate):
        """Eq. 24: theta + rate * Omega * (y - y_hat), in place; returns theta."""
        theta += rate * error * om
        return theta
