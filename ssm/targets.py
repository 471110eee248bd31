"""Randomly moving targets (section 3.3.1.1): the Markov chain of eq. 3.2-3.3.

One table of move probabilities serves twice: as the truth simulator (each target samples its
next cell from it) and as the sparse prediction operator of the probability maps (eq. 3.4).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from ssm.grid import N1_OFFSETS, NEIGHBOUR_OFFSETS, Grid


class TargetPlacement(Protocol):
    """What :func:`initial_cells` reads of a scenario's target table
    (:class:`ssm.scenario.TargetConfig`; a protocol, so that this module, which the planners
    use, does not import the scenario, which imports the planners' registry)."""

    count: int
    initial: Sequence[Sequence[float]] | None

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True, eq=False)
class MoveTable:
    """p(c | c') of eq. 3.2 as a padded table: from cell c' the target stays with p_s or moves
    to ``dest[c', m]`` with probability ``prob[c', m]`` (m over the neighbours that exist).

    Move weights are proportional to 1/distance (1 for N1, 1/sqrt(2) for N2) and normalised
    to 1 - p_s over the neighbours *inside* the grid, so edge and corner cells keep a proper
    distribution. This is eq. 3.3 with its denominator written as |N1| + |N2|/sqrt(2): the
    printed |N1| + sqrt(2)|N2| would make the row sum to less than one (docs/decisions.md).
    """

    grid: Grid
    p_stay: float
    dest: np.ndarray  # (n_cells, 9) destination cells, column 0 = stay; padding repeats stay
    prob: np.ndarray  # (n_cells, 9) probabilities, rows sum to 1
    cumulative: np.ndarray = field(repr=False)  # row-wise cumulative sums of prob

    @property
    def matrix(self) -> sp.csr_matrix:
        """The row-stochastic transition matrix A with A[c', c] = p(c | c')."""
        return _as_matrix(self)

    @property
    def predictor(self) -> sp.csr_matrix:
        """A^T as CSR: ``predictor @ P`` is the Chapman-Kolmogorov prediction (eq. 3.4) of the
        maps in the columns of P."""
        return _predictor(self)

    def step(self, cells: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Move targets in ``cells`` one step, given uniform draws ``u`` in [0, 1)."""
        cum = self.cumulative[cells]
        m = (u[:, None] >= cum).sum(axis=1)
        m = np.minimum(m, cum.shape[1] - 1)  # guard the top of the last bin against rounding
        return self.dest[cells, m]


def move_table(grid: Grid, p_stay: float) -> MoveTable:
    """The move table of eq. 3.2-3.3 for ``grid`` and p_s (cached per grid shape and p_s)."""
    return _move_table(grid.nx, grid.ny, grid.h, grid.k, float(p_stay))


@lru_cache(maxsize=32)
def _move_table(nx: int, ny: int, h: float, k: int, p_stay: float) -> MoveTable:
    if not 0.0 <= p_stay <= 1.0:
        raise ValueError(f"p_stay = {p_stay} is outside [0, 1]")
    grid = Grid(nx, ny, h, k)
    n = grid.n_cells
    i, j = grid.ij(np.arange(n)).T
    dest = np.repeat(np.arange(n)[:, None], 9, axis=1)
    weight = np.zeros((n, 9))
    for m, (di, dj) in enumerate(NEIGHBOUR_OFFSETS, start=1):
        a, b = i + di, j + dj
        inside = (a >= 0) & (a < nx) & (b >= 0) & (b < ny)
        dest[inside, m] = b[inside] * nx + a[inside]
        weight[inside, m] = 1.0 if (di, dj) in N1_OFFSETS else 1.0 / _SQRT2
    prob = np.zeros((n, 9))
    prob[:, 0] = p_stay
    total = weight.sum(axis=1, keepdims=True)
    prob[:, 1:] = (1.0 - p_stay) * weight[:, 1:] / total
    cumulative = np.cumsum(prob, axis=1)
    for arr in (dest, prob, cumulative):
        arr.setflags(write=False)
    return MoveTable(grid, p_stay, dest, prob, cumulative)


@lru_cache(maxsize=32)
def _as_matrix(table: MoveTable) -> sp.csr_matrix:
    n = table.grid.n_cells
    rows = np.repeat(np.arange(n), 9)
    mat = sp.csr_matrix((table.prob.ravel(), (rows, table.dest.ravel())), shape=(n, n))
    mat.sum_duplicates()
    mat.eliminate_zeros()
    return mat


@lru_cache(maxsize=32)
def _predictor(table: MoveTable) -> sp.csr_matrix:
    return _as_matrix(table).T.tocsr()


def scatter_targets(grid: Grid, count: int, rng: np.random.Generator) -> np.ndarray:
    """Initial cells of ``count`` targets scattered uniformly at random (section 4.5.1)."""
    return rng.integers(0, grid.n_cells, size=count)


def initial_cells(targets: TargetPlacement, grid: Grid, rng: np.random.Generator
                  ) -> np.ndarray:
    """The targets' cells at t = 0: where ``targets.initial`` puts them, else scattered
    (:func:`scatter_targets`); ``targets`` is a scenario's target table."""
    if targets.initial is not None:
        return grid.cells_at(np.array(targets.initial))
    return scatter_targets(grid, targets.count, rng)
