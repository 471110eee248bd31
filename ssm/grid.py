"""The grid world of section 3.1 and the footprint geometry of section 3.2.2.

Cells are numbered ``c = j * nx + i`` (i along x/east, j along y/north, both from 0 at the
south-west corner), so a map of values reshapes to ``(ny, nx)`` with row ``j``. Cell (i, j)
has centre ((i + 1/2) h, (j + 1/2) h) (DESIGN.md "Conventions").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

# The eight neighbour offsets (di, dj) of N(c): the first four are N1 (lateral and
# longitudinal), the last four N2 (diagonal). Eq. 3.3 relies on this split.
N1_OFFSETS = ((1, 0), (-1, 0), (0, 1), (0, -1))
N2_OFFSETS = ((1, 1), (1, -1), (-1, 1), (-1, -1))
NEIGHBOUR_OFFSETS = N1_OFFSETS + N2_OFFSETS


@dataclass(frozen=True, eq=False)
class Grid:
    """An ``nx`` x ``ny`` grid of square cells of side ``h`` metres with a (2k+1)^2 footprint."""

    nx: int
    ny: int
    h: float
    k: int
    _ij: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.nx < 1 or self.ny < 1 or self.h <= 0 or self.k < 0:
            raise ValueError(f"bad grid {self.nx} x {self.ny}, h={self.h}, k={self.k}")
        j, i = np.divmod(np.arange(self.nx * self.ny), self.nx)
        ij = np.stack([i, j], axis=1)
        ij.setflags(write=False)
        object.__setattr__(self, "_ij", ij)

    # -------------------------------------------------------------------- cells

    @property
    def n_cells(self) -> int:
        return self.nx * self.ny

    @property
    def footprint_side(self) -> int:
        return 2 * self.k + 1

    @property
    def length(self) -> float:
        return self.nx * self.h

    @property
    def width(self) -> float:
        return self.ny * self.h

    def index(self, i: int | np.ndarray, j: int | np.ndarray) -> int | np.ndarray:
        return j * self.nx + i

    def ij(self, c: int | np.ndarray) -> np.ndarray:
        """(i, j) of cell(s) ``c``."""
        return self._ij[c]

    @cached_property
    def centres(self) -> np.ndarray:
        """(n_cells, 2) cell centres in metres."""
        out = (self._ij + 0.5) * self.h
        out.setflags(write=False)
        return out

    def centre(self, c: int) -> np.ndarray:
        return self.centres[c]

    def cell_at(self, x: float, y: float) -> int:
        """The cell containing point (x, y); points on or past the boundary map to the edge
        cell (what a plan or a trace records; sensing uses :meth:`sensing_centres`)."""
        i = min(max(int(x // self.h), 0), self.nx - 1)
        j = min(max(int(y // self.h), 0), self.ny - 1)
        return j * self.nx + i

    def cells_at(self, xy: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`cell_at` for an (m, 2) array of points."""
        # np.minimum/np.maximum: np.clip's Python wrapper costs more than the work here
        ij = (xy // self.h).astype(np.int64)
        i = np.minimum(np.maximum(ij[:, 0], 0), self.nx - 1)
        j = np.minimum(np.maximum(ij[:, 1], 0), self.ny - 1)
        return j * self.nx + i

    @property
    def centre_pad(self) -> int:
        """How far outside the grid (in cells) a footprint centre is told apart: at k + 1
        cells out a footprint covers nothing, as it does anywhere further."""
        return self.k + 1

    def sensing_centres(self, xy: np.ndarray) -> np.ndarray:
        """Where footprints are centred for vehicles at points ``xy`` (m, 2), as *centre
        codes* (m,): a vehicle over the arena has its cell's index (as :meth:`cells_at`), one
        outside it a negative code of the cell indices (i, j) it is over (:meth:`centre_codes`),
        whose footprint covers only the arena's cells within k of it, or none
        (docs/decisions.md D64). A point on the arena's edge is over its edge cell."""
        xy = np.asarray(xy, dtype=float)
        over = (xy >= 0.0) & (xy <= (self.length, self.width))
        if over.all():
            return self.cells_at(xy)
        ij = np.floor(xy / self.h).astype(np.int64)
        top = (self.nx - 1, self.ny - 1)
        return self.centre_codes(np.where(over, np.minimum(ij, top), ij))

    def centre_codes(self, ij: np.ndarray) -> np.ndarray:
        """Centre codes of cell indices ``ij`` (m, 2): ``j nx + i`` inside the grid, and
        ``-1 - ((j + P) (nx + 2P) + i + P)`` outside it with (i, j) clamped to P =
        :attr:`centre_pad` cells beyond the edge (the same footprint: none). One int per
        vehicle, so per-step arrays of centres keep the shape (steps, m) they have inside."""
        ij = np.asarray(ij, dtype=np.int64).reshape(-1, 2)
        i, j = ij[:, 0], ij[:, 1]
        inside = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        p = self.centre_pad
        ic = np.clip(i, -p, self.nx - 1 + p) + p
        jc = np.clip(j, -p, self.ny - 1 + p) + p
        return np.where(inside, j * self.nx + i, -1 - (jc * (self.nx + 2 * p) + ic))

    def centres_ij(self, centres: np.ndarray) -> np.ndarray:
        """(m, 2) cell indices of footprint centres given as centre codes (m,)
        (:meth:`sensing_centres`; cells are their own codes)."""
        c = np.atleast_1d(np.asarray(centres, dtype=np.int64))
        if (c >= 0).all():
            return self._ij[c]
        p = self.centre_pad
        q = -1 - c
        out = np.stack([q % (self.nx + 2 * p) - p, q // (self.nx + 2 * p) - p], axis=1)
        inside = c >= 0
        out[inside] = self._ij[c[inside]]
        return out

    # -------------------------------------------------------------- neighbours

    def _offset_cells(self, c: int, offsets) -> list[int]:
        i, j = self._ij[c]
        out = []
        for di, dj in offsets:
            a, b = i + di, j + dj
            if 0 <= a < self.nx and 0 <= b < self.ny:
                out.append(int(b * self.nx + a))
        return out

    def neighbours(self, c: int) -> list[int]:
        """N(c): the up-to-eight neighbouring cells inside the grid (section 3.1)."""
        return self._offset_cells(c, NEIGHBOUR_OFFSETS)

    def n1(self, c: int) -> list[int]:
        """N1(c): lateral and longitudinal neighbours (section 3.3.1.1)."""
        return self._offset_cells(c, N1_OFFSETS)

    def n2(self, c: int) -> list[int]:
        """N2(c): diagonal neighbours (section 3.3.1.1)."""
        return self._offset_cells(c, N2_OFFSETS)

    # --------------------------------------------------------------- footprint

    @cached_property
    def _footprint_table(self) -> tuple[np.ndarray, ...]:
        k = self.k
        table = []
        for c in range(self.n_cells):
            i, j = self._ij[c]
            ii = np.arange(max(i - k, 0), min(i + k, self.nx - 1) + 1)
            jj = np.arange(max(j - k, 0), min(j + k, self.ny - 1) + 1)
            cells = (jj[:, None] * self.nx + ii[None, :]).ravel()
            cells.setflags(write=False)
            table.append(cells)
        return tuple(table)

    def footprint(self, c: int) -> np.ndarray:
        """The sensor footprint Delta of a vehicle in cell ``c`` (section 3.2.2), which is also
        F(x_hat) of definition 3.1: the (2k+1)^2 block centred on ``c``, clipped to the grid."""
        return self._footprint_table[c]

    def footprint_union(self, cells: np.ndarray) -> np.ndarray:
        """Delta for several vehicles: the union of their footprints, sorted; ``cells`` are
        footprint centres (centre codes, :meth:`sensing_centres`; cells are their own)."""
        c = np.asarray(cells, dtype=np.int64)
        if (c < 0).any():
            blocks = [self._footprint_table[int(x)] if x >= 0 else self._block(*ij)
                      for x, ij in zip(c, self.centres_ij(c))]
            return np.unique(np.concatenate(blocks))
        if len(c) == 1:
            return self._footprint_table[int(c[0])]
        return np.unique(np.concatenate([self._footprint_table[int(x)] for x in c]))

    def _block(self, i: int | np.integer, j: int | np.integer) -> np.ndarray:
        """The (2k+1)^2 block centred on cell indices (i, j), clipped to the grid (empty
        when it lies wholly outside)."""
        k = self.k
        ii = np.arange(max(i - k, 0), min(i + k, self.nx - 1) + 1)
        jj = np.arange(max(j - k, 0), min(j + k, self.ny - 1) + 1)
        return (jj[:, None] * self.nx + ii[None, :]).ravel()

    def in_footprint(self, cells: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """For each cell in ``cells``: is it inside the footprint of any of ``centres``
        (centre codes, :meth:`sensing_centres`)?"""
        a = self._ij[cells][:, None, :]
        b = self.centres_ij(centres)[None, :, :]
        return (np.abs(a - b).max(axis=2) <= self.k).any(axis=1)

    def detecting_agent(self, cell: int, centres: np.ndarray) -> int:
        """The first agent whose footprint contains ``cell`` (-1 if none); ``centres`` are
        the agents' footprint centres (centre codes, :meth:`sensing_centres`)."""
        hits = np.flatnonzero(np.all(np.abs(self.centres_ij(centres) - self.ij(cell)) <= self.k,
                                     axis=1))
        return int(hits[0]) if len(hits) else -1

    @cached_property
    def search_cells(self) -> np.ndarray:
        """C_s: the centres of the footprint-sized blocks that tile the grid (section 3.2.2);
        a vehicle visiting all of them sweeps the whole arena with its footprint."""
        side = self.footprint_side
        ii = np.arange(self.k, self.nx, side)
        jj = np.arange(self.k, self.ny, side)
        cells = (jj[:, None] * self.nx + ii[None, :]).ravel()
        cells.setflags(write=False)
        return cells

    def centre_cell(self) -> int:
        """c*, the cell at the centre of the grid (used for the degrade function, eq. 3.13)."""
        return self.index(self.nx // 2, self.ny // 2)


def grid_for(scenario) -> Grid:
    """The grid of a :class:`ssm.scenario.Scenario`."""
    a = scenario.arena
    return Grid(a.nx, a.ny, a.cell_size, scenario.sensor.k)


def distance_outside(xy: np.ndarray, length: float, width: float) -> np.ndarray:
    """How far each position (n, 2) is outside the arena [0, length] x [0, width] (m; 0
    inside or on its edge)."""
    x, y = xy[..., 0], xy[..., 1]
    dx = np.maximum(np.maximum(-x, x - length), 0.0)
    dy = np.maximum(np.maximum(-y, y - width), 0.0)
    return np.hypot(dx, dy)
