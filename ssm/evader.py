"""The foresight evader (definition 5.1, Lemma 5.2, Theorem 5.4, section 5.6.1).

Each evader knows where the pursuers will be at every future step of their current plans
(*knowledge and foresight*) and moves by the worst-case model of eq. 3.8 -- at most one N1 move,
and only at the steps ``t = i T_x`` -- so that it is detected as late as possible (its objective,
eq. 5.1). Its policy comes from the same occupancy-map reasoning as the pursuer's:

* forward reachability: ``R_0 = {x}``, ``R_s = spread_s(R_{s-1}) minus Delta_s``, the cells it can
  be in at step s without having been seen at steps 1..s (the recursion in Theorem 5.4's proof);
* the last step s* with ``R_s*`` non-empty is the latest possible detection time minus one;
  backtracking from a cell of ``R_s*`` through predecessors in ``R_{s-1}`` gives a fixed path that
  is never seen before s* + 1 (Theorem 5.4's chi_lambda).

When it is seen (section 5.6.1: "the target will try to get out of sensor footprint of the
agent as soon as possible when being measured") the recursion allows the footprint until the
first step at which a cell outside it is reachable, and from then on avoids it: the evader
leaves as early as it can and, among the ways of leaving then, takes the one that is seen
again last. It re-plans whenever a pursuer re-plans, after each detection and escape (the
"incidents" of Lemma 5.2), and when the pursuers are not where their plan said.

Sets are single-map bit fields of :class:`ssm.occupancy.PackedLayout` (``n_targets = 1``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssm.occupancy import OccupancyModel, packed_layout


@dataclass(frozen=True)
class EvasionPlan:
    """An evader's fixed path: ``cells[s]`` is its cell at step ``t0 + s`` (``cells[0]`` is where
    it is now). ``detected_at`` is the first step at which the pursuers' plan finds it when it
    follows this path (None: not within the known plan); ``escape_at`` is the step at which it
    is first outside the footprint when it starts seen (None: never, or it was not seen)."""

    t0: int
    cells: np.ndarray
    detected_at: int | None
    escape_at: int | None

    def cell_at(self, t: int) -> int:
        """Where the plan puts the evader at step t (it stays put past the plan's end)."""
        s = min(max(t - self.t0, 0), len(self.cells) - 1)
        return int(self.cells[s])


def evasion_path(
    model: OccupancyModel,
    start: int,
    t0: int,
    pursuer_cells: np.ndarray,
    *,
    seen: bool = False,
    rng: np.random.Generator | None = None,
) -> EvasionPlan:
    """The foresight evader's path from ``start`` at step ``t0`` against the pursuers'
    footprint centres ``pursuer_cells[s - 1]`` (shape (H,) or (H, m); centre codes,
    :meth:`ssm.grid.Grid.sensing_centres`) at steps t0+1..t0+H.

    ``seen``: the evader is inside the footprint now and first leaves it as soon as it can.
    Ties (several cells survive equally long) go to the cell farthest (Chebyshev) from the
    pursuers at the last step considered, then to ``rng`` (or the lowest cell index), so that
    the evader also keeps away from where the plan ends.
    """
    grid = model.grid
    layout = packed_layout(model, 1)
    centres = np.asarray(pursuer_cells, dtype=np.int64)
    if centres.ndim == 1:
        centres = centres[:, None]
    masks = layout.step_masks(centres)
    w = grid.nx + 1
    tx = model.tx

    def bit(c: int) -> int:
        return (c // grid.nx) * w + c % grid.nx

    reach = [1 << bit(int(start))]
    escaped = not seen
    escape_at: int | None = None
    detected_at: int | None = None
    t = t0
    for clear, _ in masks:
        t += 1
        r = reach[-1]
        if t % tx == 0:
            r = r | (r << 1) | (r >> 1) | (r << w) | (r >> w)
        outside = r & clear
        if escaped:
            if not outside:
                detected_at = t  # every reachable cell is in the footprint: pushed to clear
                break
            reach.append(outside)
        elif outside:
            escaped, escape_at = True, t
            reach.append(outside)
        else:
            reach.append(r & layout.valid)  # still seen: anywhere it can reach, all inside Delta

    # choose the final cell, then backtrack (Theorem 5.4: a fixed path inside the reachable area)
    last = len(reach) - 1
    if detected_at is not None:
        ref = centres[detected_at - t0 - 1]  # where it will be found: stand farthest from them
    elif last >= 1:
        ref = centres[last - 1]  # the pursuers at the end of their known plan
    else:
        ref = None
    candidates = _cells_of(reach[last], grid)
    cell = int(start) if ref is None else _farthest(grid, candidates, ref, rng)
    cells = [cell]
    for s in range(last, 0, -1):
        prev = reach[s - 1]
        options = [cell]
        if (t0 + s) % tx == 0:
            options += grid.n1(cell)
        # prefer staying put (fewer moves), then the fixed N1 order; all options are valid
        cell = next(o for o in options if prev >> bit(o) & 1)
        cells.append(cell)
    cells.reverse()
    return EvasionPlan(t0, np.array(cells, dtype=np.int64), detected_at, escape_at)


def _cells_of(field: int, grid) -> np.ndarray:
    w = grid.nx + 1
    out = []
    b = field
    while b:
        low = b & -b
        idx = low.bit_length() - 1
        out.append((idx // w) * grid.nx + idx % w)
        b ^= low
    return np.array(out, dtype=np.int64)


def _farthest(grid, cells: np.ndarray, ref: np.ndarray, rng: np.random.Generator | None) -> int:
    d = np.abs(grid.ij(cells)[:, None, :] - grid.centres_ij(ref)[None, :, :]).max(axis=2)
    d = d.min(axis=1)
    best = cells[d == d.max()]
    if rng is not None and len(best) > 1:
        return int(rng.choice(best))
    return int(best.min())


class ForesightEvaders:
    """The evasive targets of a mission, each following its :func:`evasion_path`.

    The closed loop calls, per step t = 1, 2, ...:

    1. :meth:`move` -- the evaders' cells at step t (before sensing);
    2. sense with those cells, then :meth:`observe` with who was seen and the vehicles' cells;
    3. after every (re)plan of the pursuers, :meth:`set_pursuer_plan` with the cells the plan
       puts the vehicles in at the next steps (:func:`ssm.occupancy.planned_cells`).

    At t = 0 call :meth:`observe` (the initial sensing) before the first
    :meth:`set_pursuer_plan`.
    """

    def __init__(
        self,
        model: OccupancyModel,
        cells: np.ndarray,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.model = model
        self.cells = np.asarray(cells, dtype=np.int64).copy()
        self.rng = rng
        self.seen = np.zeros(len(self.cells), dtype=bool)
        self.plans: list[EvasionPlan | None] = [None] * len(self.cells)
        self._t_plan = 0
        self._pursuer: np.ndarray | None = None  # (H, m) cells at steps t_plan+1...
        self.replans = 0

    def set_pursuer_plan(self, t: int, pursuer_cells: np.ndarray) -> None:
        """The pursuers re-planned at step ``t``: ``pursuer_cells[s - 1]`` are their cells at
        step t + s. Every evader re-plans (definition 5.1: it knows the new plan at once)."""
        cells = np.asarray(pursuer_cells, dtype=np.int64)
        self._pursuer = cells[:, None] if cells.ndim == 1 else cells
        self._t_plan = int(t)
        for lam in range(len(self.cells)):
            self._replan(lam, t)

    def move(self, t: int) -> np.ndarray:
        """The evaders' cells at step ``t`` (they follow their plans; past a plan's end they
        stay)."""
        for lam, plan in enumerate(self.plans):
            if plan is not None:
                self.cells[lam] = plan.cell_at(t)
        return self.cells.copy()

    def observe(self, t: int, seen: np.ndarray, agent_cells: np.ndarray | None = None) -> None:
        """What happened at step ``t``: ``seen[lam]`` -- the evader is inside a footprint; with
        ``agent_cells``, the vehicles' actual cells (a vehicle off its plan, e.g. a Dubins
        turn, makes every evader re-plan from where it is)."""
        seen = np.asarray(seen, dtype=bool)
        off_plan = False
        if agent_cells is not None and self._pursuer is not None:
            s = t - self._t_plan
            if 1 <= s <= len(self._pursuer):
                off_plan = not np.array_equal(
                    np.sort(self._pursuer[s - 1]), np.sort(np.asarray(agent_cells))
                )
        for lam in range(len(self.cells)):
            # an incident of Lemma 5.2: seen now (detected, or still under the footprint) or
            # seen before and not now (escaped)
            incident = bool(seen[lam]) or bool(self.seen[lam])
            self.seen[lam] = seen[lam]
            if self._pursuer is not None and (incident or off_plan):
                self._replan(lam, t)

    def _replan(self, lam: int, t: int) -> None:
        if self._pursuer is None:
            return
        s = t - self._t_plan  # steps of the pursuers' plan already flown
        future = self._pursuer[s:]
        if len(future) == 0:
            self.plans[lam] = None  # nothing known about the pursuers' future: stay put
            return
        self.plans[lam] = evasion_path(
            self.model, int(self.cells[lam]), t, future, seen=bool(self.seen[lam]), rng=self.rng
        )
        self.replans += 1
