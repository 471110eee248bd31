"""The planning model of chapter 4 as arrays for the compiled kernels, built from the loop's
:class:`~ssm.planners.base.PlanningState` (sections 4.3.2 and 4.4.1).

A base trajectory is a sequence of *candidate* indices: the search cells C_s followed by the
monitoring cells {x_hat_lambda} of the known targets (simplification 5). It starts at the
vehicle and is timed along straight segments at V_p; where it is shorter than the horizon
the complement rule fills it (section 4.3.3.4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssm.planners import kernels
from ssm.planners.base import PlanningState, degrade_over, known_ages


@dataclass(frozen=True, eq=False)
class PlanModel:
    """Everything the kernels need for one agent's plan, frozen at planning time t_i."""

    H: int  # steps in the horizon, T / dT
    step: float  # V_p dT, metres flown per step
    dt: float
    h: float
    nx: int
    ny: int
    k: int  # footprint half-width in cells
    pu: np.ndarray  # P_u frozen (simplification 3)
    covered0: np.ndarray  # cells already sensed at t_i (the current footprint)
    bstar: np.ndarray  # B*(s), zero where below the loss threshold
    cumb: np.ndarray  # cumb[s] = sum_{r < s} bstar[r]
    ti: np.ndarray  # x_hat column of each known target
    tj: np.ndarray  # x_hat row
    anchor0: np.ndarray  # step of each known target's last detection (<= 0)
    alive0: np.ndarray  # all True: every known target is known at t_i
    targets: tuple[int, ...]  # known-target index -> target id
    cand_x: np.ndarray
    cand_y: np.ndarray
    cand_kind: np.ndarray  # kernels.SEARCH or the known-target index
    cand_cell: np.ndarray
    x0: float  # the (first) planning agent's position
    y0: float
    xs: np.ndarray | None = None  # every planned agent's position (joint plans, chapter 6)
    ys: np.ndarray | None = None
    th0: float = 0.0  # the (first) planning agent's course, rad
    ths: np.ndarray | None = None  # every planned agent's course
    rc: float = 0.0  # turning radius of the vehicle path model (m); 0: agile (the thesis's)

    @classmethod
    def from_state(cls, state: PlanningState, loss_threshold: float, agent: int = 0,
                   agents: tuple[int, ...] | None = None, turn_radius: float = 0.0
                   ) -> PlanModel:
        """The model for ``agent`` alone, or for the joint plan of ``agents``: then the
        current footprints of all of them count as sensed. ``turn_radius`` > 0: the vehicle
        path model, routes valued on the flight at that radius from the agents' courses
        (D63, D66)."""
        grid = state.grid
        group = (agent,) if agents is None else tuple(agents)
        H = state.horizon_steps
        ages = known_ages(state)
        d = degrade_over(state, ages)
        bstar = np.where(d >= loss_threshold, d, 0.0)
        cumb = np.concatenate(([0.0], np.cumsum(bstar)))
        pos = np.ascontiguousarray(state.positions[list(group)], dtype=float)
        heads = np.ascontiguousarray(np.asarray(state.headings, dtype=float)[list(group)])
        x0, y0 = float(pos[0, 0]), float(pos[0, 1])
        covered = np.zeros(grid.n_cells, dtype=bool)
        for px, py in pos:
            covered[grid.footprint(grid.cell_at(float(px), float(py)))] = True
        cells = np.array([kt.cell for kt in state.known], dtype=np.int64)
        search = np.asarray(grid.search_cells, dtype=np.int64)
        cand_cell = np.concatenate([search, cells])
        kinds = np.concatenate([np.full(len(search), kernels.SEARCH), np.arange(len(cells))])
        centres = grid.centres[cand_cell]
        return cls(
            H=H, step=state.speed * state.dt, dt=state.dt, h=grid.h, nx=grid.nx, ny=grid.ny, k=grid.k,
            pu=np.ascontiguousarray(state.p_unknown, dtype=float), covered0=covered,
            bstar=bstar, cumb=cumb,
            ti=(cells % grid.nx).astype(np.int64), tj=(cells // grid.nx).astype(np.int64),
            anchor0=-ages, alive0=np.ones(len(cells), dtype=bool),
            targets=tuple(int(kt.target) for kt in state.known),
            cand_x=np.ascontiguousarray(centres[:, 0]), cand_y=np.ascontiguousarray(centres[:, 1]),
            cand_kind=kinds.astype(np.int64), cand_cell=cand_cell, x0=x0, y0=y0,
            xs=np.ascontiguousarray(pos[:, 0]), ys=np.ascontiguousarray(pos[:, 1]),
            th0=float(heads[0]), ths=heads, rc=float(turn_radius),
        )

    @property
    def n_agents(self) -> int:
        return 1 if self.xs is None else len(self.xs)

    def for_agent(self, a: int) -> PlanModel:
        """The same frozen state seen by planned agent ``a`` alone (its start, all the
        sensed cells): what a non-cooperative agent plans with."""
        from dataclasses import replace

        return replace(self, x0=float(self.xs[a]), y0=float(self.ys[a]),
                       xs=self.xs[a:a + 1].copy(), ys=self.ys[a:a + 1].copy(),
                       th0=float(self.ths[a]), ths=self.ths[a:a + 1].copy())

    def joint_value(self, seqs: list[np.ndarray], mode: int,
                    uniforms: np.ndarray | None = None) -> float:
        """The joint FSOA (mode 0) or joint reactive (mode 1) value of one candidate
        sequence per planned agent, per step (no reward counted twice)."""
        packed, n = pack(seqs)
        u = self._uniforms_for(mode, uniforms)
        return float(kernels.evaluate_joint(
            mode, packed, n, self.cand_x, self.cand_y, self.cand_kind, self.xs, self.ys, 0,
            self.H, self.step, self.h, self.nx, self.ny, self.k, self.pu, self.covered0,
            self.bstar, self.cumb, self.ti, self.tj, self.anchor0, self.alive0,
            np.zeros(1, dtype=np.int64), 0, u, self.ths, self.rc))

    @property
    def n_known(self) -> int:
        return len(self.targets)

    @property
    def n_cand(self) -> int:
        return len(self.cand_cell)

    def _common(self):
        return (self.x0, self.y0, 0, self.H, self.step, self.h, self.nx, self.ny, self.k,
                self.pu, self.covered0, self.bstar, self.cumb, self.ti, self.tj, self.anchor0,
                self.alive0)

    def value(self, seq: np.ndarray, mode: int, uniforms: np.ndarray | None = None) -> float:
        """The FSOA (mode 0, exact) or heuristic reactive (mode 1, Monte-Carlo) value of a
        candidate sequence, per step."""
        seq = np.ascontiguousarray(seq, dtype=np.int64)
        u = self._uniforms_for(mode, uniforms)
        (x0, y0, u0, H, step, h, nx, ny, k, pu, cov, bstar, cumb, ti, tj, anchor,
         alive) = self._common()
        return float(kernels.evaluate(
            mode, seq, len(seq), self.cand_x, self.cand_y, self.cand_kind, x0, y0, u0, H,
            step, h, nx, ny, k, pu, cov, bstar, cumb, ti, tj, anchor, alive,
            np.zeros(1, dtype=np.int64), 0, u, self.th0, self.rc))

    def _uniforms_for(self, mode: int, uniforms: np.ndarray | None) -> np.ndarray:
        if mode == 0:
            return self.no_uniforms() if uniforms is None else uniforms
        need = self.H * max(self.n_known, 1)
        if (uniforms is None or uniforms.ndim != 2 or uniforms.shape[0] < 1
                or uniforms.shape[1] < need):
            raise ValueError(f"the reactive value needs rollout uniforms of shape (m >= 1, "
                             f">= {need}); use rollout_uniforms(rng, m)")
        return uniforms

    def no_uniforms(self) -> np.ndarray:
        return np.zeros((1, 1))

    def rollout_uniforms(self, rng: np.random.Generator, samples: int) -> np.ndarray:
        """One row of uniforms per rollout, enough for a check per target per step."""
        return rng.random((samples, self.H * max(self.n_known, 1) + 1))

    def vertices(self, seq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The flown vertices of ``seq`` (complement included): points (k, 2), kinds and
        candidate indices -- the waypoints of the plan, for either path model."""
        return route(self, seq, self.x0, self.y0, self.th0, self.alive0, self.H * self.step)

    def monitoring_candidates(self) -> np.ndarray:
        return np.flatnonzero(self.cand_kind >= 0)

    def candidate_of(self, cell: int, target: int | None) -> int | None:
        """The candidate index of a vertex (a search cell, or the x_hat of ``target``)."""
        if target is not None:
            if target in self.targets:
                return int(self.monitoring_candidates()[self.targets.index(target)])
            return None
        hits = np.flatnonzero((self.cand_cell == cell) & (self.cand_kind < 0))
        return int(hits[0]) if len(hits) else None

    def vertices_from(self, seq: np.ndarray, x: float, y: float, th: float = 0.0
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`vertices` for a sequence flown from (x, y) on course ``th`` (another
        planned agent)."""
        return route(self, seq, float(x), float(y), float(th), self.alive0, self.H * self.step)

    def nearest_tour(self, allowed: np.ndarray | None = None, along_curve: bool = False
                     ) -> np.ndarray:
        """A cheap first base trajectory: nearest unvisited candidate next (among
        ``allowed``, default all; with ``along_curve``, nearest by the turning vehicle's
        shortest way), until the path is as long as the horizon."""
        mask = np.zeros(self.n_cand, dtype=bool)
        mask[np.arange(self.n_cand) if allowed is None else allowed] = True
        if along_curve and self.rc > 0.0:
            from ssm.planners.curve_kernels import reach

            return kernels.nearest_tour(self.cand_x, self.cand_y, mask, self.x0, self.y0,
                                        self.H * self.step, 64, self.th0, self.rc,
                                        reach(self.k, self.h, self.rc))
        return kernels.nearest_tour(self.cand_x, self.cand_y, mask, self.x0, self.y0,
                                    self.H * self.step, 64)


def route(model: PlanModel, seq: np.ndarray, x: float, y: float, th: float,
          alive: np.ndarray, need: float, flown_steps: int = 0
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The route of ``seq`` flown from (x, y, th), at least ``need`` metres when the
    complement rule can make it so: its waypoints (k, 2), kinds and candidate indices (what
    the vehicle is handed). With ``flown_steps`` and the vehicle path model, the prediction
    of the vehicle's flight of them over that many steps instead (what the kernels value,
    D66)."""
    seq = np.ascontiguousarray(seq, dtype=np.int64)
    cap = 2 * len(seq) + 2 * model.H + 8
    vx, vy = np.empty(cap), np.empty(cap)
    vk, vc = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    m = kernels.build_path(seq, len(seq), model.cand_x, model.cand_y, model.cand_kind, alive,
                           x, y, need, vx, vy, vk, vc)
    if model.rc > 0.0:
        nv = np.array([m])
        vx, vy, vk, vc = kernels.flights(
            np.array([x]), np.array([y]), np.array([th]), model.rc, model.step, flown_steps,
            vx[None, :], vy[None, :], vk[None, :], vc[None, :], nv)
        vx, vy, vk, vc, m = vx[0], vy[0], vk[0], vc[0], int(nv[0])
    return np.column_stack([vx[:m], vy[:m]]), vk[:m].copy(), vc[:m].copy()


def pack(seqs: list[np.ndarray], cap: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Candidate sequences of several agents as one (m, cap) array and their lengths."""
    n = np.array([len(s) for s in seqs], dtype=np.int64)
    width = max(int(n.max(initial=1)), 1) if cap is None else cap
    out = np.zeros((len(seqs), width), dtype=np.int64)
    for a, s in enumerate(seqs):
        out[a, : len(s)] = s
    return out, n
