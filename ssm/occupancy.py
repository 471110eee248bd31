"""Worst-case occupancy grid maps of evasive targets (section 3.3.2, eq. 3.8-3.12) and their
uncertainty (definition 3.2, section 3.4.3).

An evader moves at most one lateral/longitudinal cell (N1, section 3.3.2.1) every ``T_x`` time
steps, and only at the steps ``t = i T_x`` (eq. 3.8). The pursuers keep one boolean map per
target, ``M[lam, c] = 1`` iff target ``lam`` may be in cell ``c``:

* prediction (eq. 3.10): at a step ``t`` that is a multiple of ``T_x`` every occupied cell
  spreads to its N1 neighbours, otherwise the map is unchanged;
* correction by observation (eq. 3.11): the cells of the footprint Delta take the
  measurement, 0 where the target is not seen and 1 at the cell where it is seen;
* correction by inference (eq. 3.12): a detected target's map is zero outside Delta.

So an undetected target's map loses Delta, and a detected target's map collapses to the cell
where it was seen. The uncertainty is ``E_lam = |M_lam|`` and the pursuers' reward is
``R = -sum_lam E_lam`` (section 5.3.1).

Two implementations share the model:

* :class:`OccupancyMaps` -- numpy boolean arrays ``(n_targets, n_cells)`` for the closed loop
  (cells ``c = j * nx + i`` as in :mod:`ssm.grid`);
* :class:`PackedLayout` -- every target's map as one bit field of a single Python integer, for
  eq. 5.2: the planner evaluates the trajectory of ``sum E`` along a candidate path thousands of
  times per plan, and a handful of big-integer operations per step is much cheaper than numpy
  calls on a few hundred cells (measured in ``docs/evasive.md``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ssm.grid import Grid
from ssm.sensor import NOT_SEEN
from ssm.validation import ConfigError
from ssm.vehicle import WaypointPath

# Floating tolerance of the T_x rounding: 4 m / (2.5 m/s * 0.2 s) must give 8 steps, not 7.
_EPS = 1e-9


def crossing_steps(cell_size: float, evader_speed: float, dt: float) -> int:
    """T_x of eq. 3.8: the number of steps an evader at speed V_t needs to reach a neighbour.

    The thesis (section 3.3.2.1) says a target at V_t "can reach a neighbouring cell in T_x
    time steps"; eq. 3.8 needs a whole number, so ``T_x = floor(h / (V_t dT))``. Rounding down
    keeps the model a worst case: the modelled evader is never slower than V_t. A T_x below one
    step (V_t > h / dT) would need more than one cell per step, which eq. 3.8 cannot express.
    """
    numeric = isinstance(evader_speed, numbers.Real) and not isinstance(evader_speed, bool)
    speed = float(evader_speed) if numeric else math.nan
    shown = f"{speed:g}" if numeric else repr(evader_speed)
    if not (math.isfinite(speed) and speed > 0):
        raise ConfigError(
            f"evader speed V_t (targets.speed) = {shown} m/s is not a positive number; "
            "allowed: a finite number > 0 m/s"
        )
    if not (cell_size > 0 and dt > 0):
        raise ConfigError(f"cell size {cell_size!r} m and dT {dt!r} s must both be positive")
    ratio = cell_size / (speed * dt)
    tx = math.floor(ratio + _EPS)
    if tx < 1:
        raise ConfigError(
            f"evader speed V_t (targets.speed) = {shown} m/s gives T_x = h/(V_t dT) = "
            f"{ratio:.3g} steps, below one step; allowed: V_t <= h/dT = "
            f"{cell_size / dt:g} m/s (h = {cell_size:g} m, dT = {dt:g} s)"
        )
    return tx


@dataclass(frozen=True, eq=False)
class OccupancyModel:
    """The worst-case motion model of eq. 3.8 on ``grid``: N1 moves at the steps ``t = i T_x``."""

    grid: Grid
    tx: int

    def __post_init__(self) -> None:
        if not (isinstance(self.tx, int | np.integer) and self.tx >= 1):
            raise ConfigError(f"T_x = {self.tx!r} steps is below one step; allowed: an integer >= 1")

    def spreads_at(self, t: int) -> bool:
        """theta(c | c', t) of eq. 3.8 lets the target move at step t (t >= 1, t = i T_x)."""
        return t >= 1 and t % self.tx == 0

    def spread(self, maps: np.ndarray) -> np.ndarray:
        """One N1 dilation of boolean maps of shape (..., n_cells) (the sign(sum theta M) of
        eq. 3.10 at a move step)."""
        g = self.grid
        m = maps.reshape((*maps.shape[:-1], g.ny, g.nx))
        out = m.copy()
        out[..., :, 1:] |= m[..., :, :-1]
        out[..., :, :-1] |= m[..., :, 1:]
        out[..., 1:, :] |= m[..., :-1, :]
        out[..., :-1, :] |= m[..., 1:, :]
        return out.reshape(maps.shape)


def occupancy_model(grid: Grid, evader_speed: float, dt: float) -> OccupancyModel:
    """The model for evaders of speed V_t on ``grid`` with time step dT (validated, see
    :func:`crossing_steps`)."""
    return OccupancyModel(grid, crossing_steps(grid.h, evader_speed, dt))


class OccupancyMaps:
    """One occupancy grid map per target, ``maps[lam, c]`` (section 3.3.2.2).

    The loop calls :meth:`predict` with the step index, then :meth:`correct` with the union
    footprint and the sensor's reports (:func:`ssm.sensor.SensorModel.measure`).
    """

    def __init__(self, model: OccupancyModel, maps: np.ndarray) -> None:
        maps = np.asarray(maps, dtype=bool)
        if maps.ndim != 2 or maps.shape[1] != model.grid.n_cells:
            raise ValueError(
                f"maps must have shape (n_targets, {model.grid.n_cells}); got {maps.shape}"
            )
        self.model = model
        self.maps = maps.copy()

    @classmethod
    def at_cells(cls, model: OccupancyModel, cells: Sequence[int] | np.ndarray) -> OccupancyMaps:
        """Maps of targets whose cells are known (section 5.6.1: "initial locations are known to
        the pursuer")."""
        cells = np.asarray(cells, dtype=np.int64)
        maps = np.zeros((len(cells), model.grid.n_cells), dtype=bool)
        maps[np.arange(len(cells)), cells] = True
        return cls(model, maps)

    @classmethod
    def everywhere(cls, model: OccupancyModel, n_targets: int) -> OccupancyMaps:
        """Maps of targets that may be anywhere (no prior knowledge)."""
        return cls(model, np.ones((n_targets, model.grid.n_cells), dtype=bool))

    @property
    def n_targets(self) -> int:
        return self.maps.shape[0]

    def predict(self, t: int) -> None:
        """Eq. 3.10 for step ``t``: spread at t = i T_x, otherwise unchanged."""
        if self.model.spreads_at(t):
            self.maps = self.model.spread(self.maps)

    def correct(self, delta: np.ndarray, reports: np.ndarray) -> None:
        """Eq. 3.11-3.12 for all targets, given the footprint cells ``delta`` and each target's
        report (a cell in ``delta``, or NOT_SEEN).

        A target that is not seen loses Delta; a seen target's map becomes its reported cell.
        The worst-case model ignores false negatives (section 3.3.2.2). If a map would become
        empty -- impossible when the truth follows the model and the sensor is perfect, possible
        after a missed detection -- the target is somewhere we did not look, so the map restarts
        as every cell outside Delta rather than claiming zero uncertainty forever.
        """
        reports = np.asarray(reports)
        if reports.shape != (self.n_targets,):
            raise ValueError(f"{reports.shape} reports for {self.n_targets} targets")
        m = self.maps
        m[:, delta] = False
        seen = np.flatnonzero(reports != NOT_SEEN)
        if len(seen):
            m[seen] = False
            m[seen, reports[seen]] = True
        empty = ~m.any(axis=1)
        if empty.any():
            m[empty] = True
            m[np.ix_(np.flatnonzero(empty), delta)] = False

    def uncertainty(self) -> np.ndarray:
        """E_lam(t) = sum_c M_lam(c, t | Y_t) (definition 3.2), one value per target."""
        return self.maps.sum(axis=1)

    def reward(self) -> float:
        """R = -sum_lam E_lam (section 5.3.1)."""
        return -float(self.maps.sum())

    def copy(self) -> OccupancyMaps:
        return OccupancyMaps(self.model, self.maps)


# ----------------------------------------------------------------- bit-packed evaluation


@dataclass(frozen=True, eq=False)
class PackedLayout:
    """Bit layout of ``n_targets`` maps in one Python integer, for fast evaluation of eq. 5.2.

    Target ``lam``'s cell (i, j) is bit ``lam * S + j * W + i`` with ``W = nx + 1`` and
    ``S = (ny + 1) W``: one spare column and one spare row per map absorb the carries of the
    shifts, so a 4-neighbour dilation is ``M | M<<1 | M>>1 | M<<W | M>>W`` for all targets at
    once and the footprint masks (which have no spare bits) wipe the spill on the next AND.
    """

    model: OccupancyModel
    n_targets: int
    clear: tuple[int, ...] = field(repr=False)  # per cell: all valid bits outside F(c), tiled
    seen: tuple[int, ...] = field(repr=False)  # per cell: the bits of F(c), tiled
    blocks: tuple[int, ...] = field(repr=False)  # per target: its valid bits
    valid: int = field(repr=False)  # all valid bits of all targets
    guard: int = field(repr=False)  # the top (spare) bit of every target's field
    low: int = field(repr=False)  # all bits below the top bit of every field

    @property
    def width(self) -> int:
        return self.model.grid.nx + 1

    @property
    def stride(self) -> int:
        return (self.model.grid.ny + 1) * self.width

    # -- conversion

    def pack(self, maps: np.ndarray | OccupancyMaps) -> int:
        """The packed state of boolean maps (n_targets, n_cells)."""
        if isinstance(maps, OccupancyMaps):
            maps = maps.maps
        g = self.model.grid
        maps = np.asarray(maps, dtype=bool)
        if maps.shape != (self.n_targets, g.n_cells):
            raise ValueError(f"maps of shape {maps.shape}; expected ({self.n_targets}, {g.n_cells})")
        padded = np.zeros((self.n_targets, g.ny + 1, g.nx + 1), dtype=bool)
        padded[:, : g.ny, : g.nx] = maps.reshape(self.n_targets, g.ny, g.nx)
        return int.from_bytes(np.packbits(padded.ravel(), bitorder="little").tobytes(), "little")

    def unpack(self, state: int) -> np.ndarray:
        """Boolean maps (n_targets, n_cells) of a packed state (spare bits ignored)."""
        g = self.model.grid
        nbits = self.n_targets * self.stride
        raw = np.frombuffer(state.to_bytes((nbits + 7) // 8, "little"), dtype=np.uint8)
        bits = np.unpackbits(raw, bitorder="little")[:nbits].astype(bool)
        return bits.reshape(self.n_targets, g.ny + 1, g.nx + 1)[:, : g.ny, : g.nx].reshape(
            self.n_targets, g.n_cells
        )

    def sizes(self, state: int) -> np.ndarray:
        """E_lam of each target of a packed state."""
        return np.array([(state & b).bit_count() for b in self.blocks], dtype=np.int64)

    # -- the footprints of a path

    def step_masks(self, centres: np.ndarray | Sequence) -> list[tuple[int, int]]:
        """(clear, seen) masks of each step of a pursuer path given as the footprint centres
        of the vehicles per step (centre codes, :meth:`ssm.grid.Grid.sensing_centres`):
        shape (steps,) for one pursuer or (steps, m) for m pursuers (union footprint Delta of
        section 3.2.2)."""
        centres = np.asarray(centres, dtype=np.int64)
        clear, seen = self.clear, self.seen
        if (centres < 0).any():  # a vehicle outside the arena (D64): its masks on demand
            g, n = self.model.grid, self.n_targets
            clear, seen = _CentreMasks(clear, g, n, 0), _CentreMasks(seen, g, n, 1)
        if centres.ndim == 1:
            return [(clear[c], seen[c]) for c in centres.tolist()]
        out = []
        for row in centres.tolist():
            k, s = self.valid, 0
            for c in row:
                k &= clear[c]
                s |= seen[c]
            out.append((k, s))
        return out

    def masks_of_cell_sets(self, cell_sets: Sequence[Sequence[int]]) -> list[tuple[int, int]]:
        """(clear, seen) masks of arbitrary footprint cell sets, one set per step."""
        rep = self._repeat
        out = []
        for cells in cell_sets:
            one = np.zeros(self.model.grid.n_cells, dtype=bool)
            one[np.asarray(list(cells), dtype=np.int64)] = True
            s = _pack_single(self.model.grid, one) * rep
            out.append((self.valid & ~s, s))
        return out

    @property
    def _repeat(self) -> int:
        return sum(1 << (lam * self.stride) for lam in range(self.n_targets))

    # -- eq. 5.2

    def trajectory(
        self,
        state: int,
        masks: Sequence[tuple[int, int]],
        t0: int,
        *,
        detect: bool = True,
    ) -> tuple[np.ndarray, int]:
        """sum_lam E_lam at steps t0+1, ..., t0+len(masks) along a fixed pursuer path, and the
        packed state after the last step (so a planner can cache prefixes).

        The prediction is the deterministic map evolution of Theorem 5.4's proof: spread at
        t = i T_x (eq. 3.10), clear Delta (eq. 3.11). With ``detect`` (the default) a map that
        would lose all its cells is the foresight evader being found (definition 5.3, "pushed
        to clear"): the target must then be in the part of the map inside Delta, and the
        planner, who does not know which cell the sensor will report, keeps that part (an
        upper bound of the single cell the loop will keep, eq. 3.12). ``detect=False`` gives
        the plain clearing of guaranteed search (a map may become empty).
        """
        tx = self.model.tx
        w = self.model.grid.nx + 1
        stride = self.stride
        blocks, guard, low = self.blocks, self.guard, self.low
        counts = []
        m = state
        t = t0
        # The hot loop of the dynamic planner: plain ints and local names only. A map is
        # empty iff adding low (all ones below its field's top spare bit) leaves that spare
        # bit clear, so one addition tests every target at once.
        for clear, seen in masks:
            t += 1
            if t % tx == 0:
                m = m | (m << 1) | (m >> 1) | (m << w) | (m >> w)
            r = m & clear
            if detect:
                alive = (r + low) & guard
                if alive != guard:  # some map was pushed to clear: keep its part inside Delta
                    missing = guard ^ alive
                    while missing:
                        bit = missing & -missing
                        r |= m & seen & blocks[(bit.bit_length() - 1) // stride]
                        missing ^= bit
            m = r
            counts.append(m.bit_count())
        return np.array(counts, dtype=np.int64), m

    def uncertainty_trajectory(
        self, state: int, centres: np.ndarray | Sequence, t0: int, *, detect: bool = True
    ) -> np.ndarray:
        """:meth:`trajectory` for a path given as vehicle cells per step; the E trajectory only."""
        return self.trajectory(state, self.step_masks(centres), t0, detect=detect)[0]


def _pack_single(grid: Grid, one: np.ndarray) -> int:
    padded = np.zeros((grid.ny + 1, grid.nx + 1), dtype=bool)
    padded[: grid.ny, : grid.nx] = one.reshape(grid.ny, grid.nx)
    return int.from_bytes(np.packbits(padded.ravel(), bitorder="little").tobytes(), "little")


def packed_layout(model: OccupancyModel, n_targets: int) -> PackedLayout:
    """The packed layout for ``n_targets`` maps of ``model`` (masks cached per grid and n)."""
    g = model.grid
    clear, seen, blocks, valid = _masks(g.nx, g.ny, g.h, g.k, int(n_targets))
    stride = (g.ny + 1) * (g.nx + 1)
    guard = sum(1 << (lam * stride + stride - 1) for lam in range(n_targets))
    low = sum(((1 << (stride - 1)) - 1) << (lam * stride) for lam in range(n_targets))
    return PackedLayout(model, int(n_targets), clear, seen, blocks, valid, guard, low)


@lru_cache(maxsize=64)
def _masks(nx: int, ny: int, h: float, k: int, n: int):
    if n < 1:
        raise ValueError(f"n_targets = {n}; allowed: an integer >= 1")
    grid = Grid(nx, ny, h, k)
    stride = (ny + 1) * (nx + 1)
    rep = sum(1 << (lam * stride) for lam in range(n))
    valid_one = _pack_single(grid, np.ones(grid.n_cells, dtype=bool))
    valid = valid_one * rep  # disjoint fields: the product tiles without carries
    clear, seen = [], []
    for c in range(grid.n_cells):
        one = np.zeros(grid.n_cells, dtype=bool)
        one[grid.footprint(c)] = True
        s = _pack_single(grid, one) * rep
        seen.append(s)
        clear.append(valid & ~s)
    blocks = tuple(valid_one << (lam * stride) for lam in range(n))
    return tuple(clear), tuple(seen), blocks, valid


class _CentreMasks:
    """The (clear, seen)[which] masks of footprint centres by centre code: the layout's
    table for cells, :func:`_outside_masks` for codes outside the grid."""

    def __init__(self, table: tuple[int, ...], grid: Grid, n: int, which: int) -> None:
        self.table, self.grid, self.n, self.which = table, grid, n, which

    def __getitem__(self, c: int) -> int:
        if c >= 0:
            return self.table[c]
        g = self.grid
        return _outside_masks(g.nx, g.ny, g.h, g.k, self.n, c)[self.which]


@lru_cache(maxsize=4096)
def _outside_masks(nx: int, ny: int, h: float, k: int, n: int, code: int) -> tuple[int, int]:
    grid = Grid(nx, ny, h, k)
    _, _, _, valid = _masks(nx, ny, h, k, n)
    one = np.zeros(grid.n_cells, dtype=bool)
    one[grid.footprint_union(np.array([code]))] = True
    stride = (ny + 1) * (nx + 1)
    s = _pack_single(grid, one) * sum(1 << (lam * stride) for lam in range(n))
    return valid & ~s, s


# ----------------------------------------------------------------- plans -> cells per step


def planned_cells(
    grid: Grid, paths: Sequence[WaypointPath], dt: float, steps: int
) -> np.ndarray:
    """The cells of the vehicles at steps 1..steps after the plan starts, shape (steps, m).

    This is the kinematic vehicle of section 3.2.1 flying each path from its first point at the
    path's speed and holding at its end -- the "fixed trajectory chi_rho" that the planner
    evaluates (eq. 5.2) and that the foresight evader knows (definition 5.1).
    """
    out = np.empty((steps, len(paths)), dtype=np.int64)
    for a, path in enumerate(paths):
        s = np.minimum(np.arange(1, steps + 1) * dt * path.speed, path.length)
        cum = path.cumulative_length
        x = np.interp(s, cum, path.points[:, 0])
        y = np.interp(s, cum, path.points[:, 1])
        out[:, a] = grid.cells_at(np.stack([x, y], axis=1))
    return out


def path_value(e_trajectory: np.ndarray, dt: float, horizon: float) -> float:
    """The pursuer's objective (section 5.3.1): -(dT/T) sum_t sum_lam E_lam(t) over the steps
    of the horizon (the current state's term is the same for every candidate and is left out)."""
    return -dt / horizon * float(np.sum(e_trajectory))


def uncertainty_trajectory(
    maps: OccupancyMaps,
    pursuer_cells: np.ndarray | Sequence,
    t0: int,
    *,
    detect: bool = True,
) -> np.ndarray:
    """Eq. 5.2's reward trajectory in one call: sum_lam E_lam at steps t0+1.. of the maps
    ``maps`` (at step t0) along the pursuer cells per step (shape (H,) or (H, m)).

    Pure: ``maps`` is not changed. Planners that evaluate many candidates should keep the
    :class:`PackedLayout` and the packed state and call :meth:`PackedLayout.trajectory`.
    """
    layout = packed_layout(maps.model, maps.n_targets)
    return layout.uncertainty_trajectory(layout.pack(maps), pursuer_cells, t0, detect=detect)


def predicted_seen(
    maps: OccupancyMaps, pursuer_cells: np.ndarray | Sequence, t0: int
) -> np.ndarray:
    """(H, n) booleans: is target ``lam`` predicted to be seen at step ``t0 + s`` (row
    ``s - 1``) along the pursuer cells per step -- its map pushed to clear, i.e. no cell left
    outside the footprint after the prediction (Theorem 5.4) -- by the same deterministic
    evolution as :meth:`PackedLayout.trajectory` with ``detect=True``. The loop compares it
    with what the sensor sees to re-plan on an *unpredicted* detection or evasion (section
    5.6.1)."""
    model, grid = maps.model, maps.model.grid
    cells = np.asarray(pursuer_cells, dtype=np.int64)
    if cells.ndim == 1:
        cells = cells[:, None]
    m = maps.maps.copy()
    out = np.zeros((len(cells), maps.n_targets), dtype=bool)
    inside = np.zeros(grid.n_cells, dtype=bool)
    for s, row in enumerate(cells):
        if model.spreads_at(t0 + s + 1):
            m = model.spread(m)
        inside[:] = False
        inside[grid.footprint_union(row)] = True
        rest = m & ~inside
        pushed = ~rest.any(axis=1)
        out[s] = pushed
        m = np.where(pushed[:, None], m & inside, rest)
    return out
