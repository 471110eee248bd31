"""Occupancy grid maps (eq. 3.8-3.12, definition 3.2) against an independent set-based model."""

import time

import numpy as np
import pytest

from ssm.grid import Grid
from ssm.occupancy import (
    OccupancyMaps,
    OccupancyModel,
    crossing_steps,
    occupancy_model,
    packed_layout,
    path_value,
    planned_cells,
    uncertainty_trajectory,
)
from ssm.planners import evasive_kernels
from ssm.sensor import NOT_SEEN
from ssm.vehicle import KinematicVehicle, WaypointPath

# ------------------------------------------------------------------ independent reference


def ref_moves(nx, ny, c):
    """N1 of section 3.3.2.1, written out from (i, j) without ssm.grid."""
    i, j = c % nx, c // nx
    out = []
    for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
        if 0 <= a < nx and 0 <= b < ny:
            out.append(b * nx + a)
    return out


def ref_footprint(nx, ny, k, centres):
    cells = set()
    for c in centres:
        i, j = c % nx, c // nx
        for b in range(j - k, j + k + 1):
            for a in range(i - k, i + k + 1):
                if 0 <= a < nx and 0 <= b < ny:
                    cells.add(b * nx + a)
    return cells


def ref_predict(nx, ny, tx, t, cells):
    """Eq. 3.10 with theta of eq. 3.8 (N1 only): spread at t = i T_x."""
    if t >= 1 and t % tx == 0:
        return set(cells) | {d for c in cells for d in ref_moves(nx, ny, c)}
    return set(cells)


def random_walk(rng, nx, ny, steps, m, jump=1):
    """Pursuer cells per step: each vehicle moves up to ``jump`` cells per step in i and j."""
    pos = np.stack([rng.integers(0, nx, m), rng.integers(0, ny, m)], axis=1)
    out = np.empty((steps, m), dtype=np.int64)
    for s in range(steps):
        pos = pos + rng.integers(-jump, jump + 1, size=pos.shape)
        pos[:, 0] = np.clip(pos[:, 0], 0, nx - 1)
        pos[:, 1] = np.clip(pos[:, 1], 0, ny - 1)
        out[s] = pos[:, 1] * nx + pos[:, 0]
    return out


# ------------------------------------------------------------------------------ T_x


def test_crossing_steps_formula_from_the_thesis_settings():
    # h = 4 m, dT = 0.2 s (section 5.6.1): T_x = floor(h / (V_t dT))
    assert crossing_steps(4.0, 2.5, 0.2) == 8  # exactly 8, not 7.999...
    assert crossing_steps(4.0, 3.0, 0.2) == 6
    assert crossing_steps(4.0, 1.0, 0.2) == 20
    assert crossing_steps(4.0, 10.0, 0.2) == 2
    assert crossing_steps(4.0, 20.0, 0.2) == 1


@pytest.mark.parametrize("speed", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_speed_is_a_one_line_error(speed):
    with pytest.raises(ValueError) as exc:
        crossing_steps(4.0, speed, 0.2)
    msg = str(exc.value)
    assert "\n" not in msg
    assert "V_t" in msg and "allowed" in msg and f"= {speed:g} m/s" in msg
    assert "not a positive number" in msg


def test_tx_below_one_step_is_a_one_line_error():
    with pytest.raises(ValueError) as exc:
        occupancy_model(Grid(20, 20, 4.0, 2), 25.0, 0.2)
    msg = str(exc.value)
    assert "\n" not in msg
    assert "V_t (targets.speed) = 25 m/s" in msg and "below one step" in msg
    assert "V_t <= h/dT = 20 m/s" in msg
    with pytest.raises(ValueError, match="below one step"):
        OccupancyModel(Grid(20, 20, 4.0, 2), 0)


# --------------------------------------------------------------- loop maps vs sets


@pytest.mark.parametrize(
    ("nx", "ny", "k", "tx", "m", "seed"),
    [(20, 20, 2, 8, 1, 0), (12, 9, 1, 3, 2, 1), (7, 11, 0, 1, 1, 2), (15, 15, 2, 2, 3, 3)],
)
def test_loop_update_matches_set_based_reachability(nx, ny, k, tx, m, seed):
    rng = np.random.default_rng(seed)
    grid = Grid(nx, ny, 4.0, k)
    model = OccupancyModel(grid, tx)
    n, steps = 4, 160
    truth = rng.integers(0, grid.n_cells, n)
    maps = OccupancyMaps.at_cells(model, truth)
    ref = [{int(c)} for c in truth]
    pursuer = random_walk(rng, nx, ny, steps, m, jump=2)
    detections = 0
    for t in range(1, steps + 1):
        # truth moves by the worst-case model (any allowed move), so reports are consistent
        if t % tx == 0:
            for lam in range(n):
                opts = [int(truth[lam]), *ref_moves(nx, ny, int(truth[lam]))]
                truth[lam] = opts[rng.integers(len(opts))]
        delta_set = ref_footprint(nx, ny, k, pursuer[t - 1])
        delta = grid.footprint_union(pursuer[t - 1])
        assert set(delta.tolist()) == delta_set
        reports = np.array([int(c) if int(c) in delta_set else NOT_SEEN for c in truth])
        maps.predict(t)
        maps.correct(delta, reports)
        for lam in range(n):
            pred = ref_predict(nx, ny, tx, t, ref[lam])
            if reports[lam] != NOT_SEEN:
                ref[lam] = {int(reports[lam])}  # eq. 3.11 + 3.12
                detections += 1
            else:
                ref[lam] = pred - delta_set  # eq. 3.11
            got = set(np.flatnonzero(maps.maps[lam]).tolist())
            assert got == ref[lam], (t, lam)
            assert int(truth[lam]) in got  # the map always holds the truth
        assert list(maps.uncertainty()) == [len(r) for r in ref]
        assert maps.reward() == -sum(len(r) for r in ref)
    assert detections > 0  # the comparison exercised the collapse too


def test_inconsistent_miss_restarts_the_map_outside_the_footprint():
    grid = Grid(10, 10, 4.0, 1)
    maps = OccupancyMaps.at_cells(OccupancyModel(grid, 5), [grid.index(4, 4)])
    delta = grid.footprint(grid.index(4, 4))
    maps.correct(delta, np.array([NOT_SEEN]))  # a false negative: the map would be empty
    assert maps.uncertainty()[0] == grid.n_cells - len(delta)
    assert not maps.maps[0, delta].any()


# ------------------------------------------------------------- packed evaluation (5.2)


def ref_trajectory(nx, ny, k, tx, t0, sets, pursuer, detect):
    sets = [set(s) for s in sets]
    out = []
    for s, centres in enumerate(pursuer, start=1):
        t = t0 + s
        delta = ref_footprint(nx, ny, k, np.atleast_1d(centres))
        for lam, cells in enumerate(sets):
            pred = ref_predict(nx, ny, tx, t, cells)
            rest = pred - delta
            sets[lam] = rest if (rest or not detect) else pred & delta
        out.append(sum(len(c) for c in sets))
    return out, sets


@pytest.mark.parametrize(
    ("nx", "ny", "k", "tx", "m", "seed"),
    [(20, 20, 2, 8, 1, 0), (9, 13, 1, 2, 2, 1), (25, 25, 2, 3, 1, 2), (6, 6, 0, 1, 3, 3)],
)
@pytest.mark.parametrize("detect", [True, False])
def test_packed_trajectory_matches_set_based_prediction(nx, ny, k, tx, m, seed, detect):
    rng = np.random.default_rng(seed)
    grid = Grid(nx, ny, 4.0, k)
    model = OccupancyModel(grid, tx)
    n = 5
    maps = rng.random((n, grid.n_cells)) < rng.choice([0.01, 0.1, 0.5], size=(n, 1))
    maps[np.arange(n), rng.integers(0, grid.n_cells, n)] = True
    layout = packed_layout(model, n)
    state = layout.pack(maps)
    assert np.array_equal(layout.unpack(state), maps)
    assert list(layout.sizes(state)) == list(maps.sum(axis=1))
    for _trial in range(6):
        pursuer = random_walk(rng, nx, ny, 60, m)
        if m == 1:
            pursuer = pursuer[:, 0]
        t0 = int(rng.integers(0, 3 * tx))
        got, final = layout.trajectory(state, layout.step_masks(pursuer), t0, detect=detect)
        sets = [set(np.flatnonzero(row).tolist()) for row in maps]
        want, want_sets = ref_trajectory(nx, ny, k, tx, t0, sets, pursuer, detect)
        assert list(got) == want
        assert [set(np.flatnonzero(r).tolist()) for r in layout.unpack(final)] == want_sets
        assert list(layout.uncertainty_trajectory(state, pursuer, t0, detect=detect)) == want
        loop_maps = OccupancyMaps(model, maps)
        assert list(uncertainty_trajectory(loop_maps, pursuer, t0, detect=detect)) == want
        assert np.array_equal(loop_maps.maps, maps)  # pure


@pytest.mark.parametrize(
    ("nx", "ny", "k", "tx", "m", "seed"),
    [(20, 20, 2, 8, 1, 0), (9, 13, 1, 2, 2, 1), (6, 6, 0, 1, 3, 3),
     (64, 5, 2, 1, 1, 4), (70, 6, 1, 2, 2, 5), (130, 3, 1, 3, 3, 6),  # 1, 2 and 3 words a row
     (20, 20, 2, 8, 5, 7), (25, 25, 2, 4, 7, 8), (70, 9, 2, 2, 5, 9)],  # overlapping footprints
)
def test_compiled_eq_5_2_matches_set_based_prediction(nx, ny, k, tx, m, seed):
    """The planner's compiled kernel (rows of 64-bit words) against the Python sets."""
    rng = np.random.default_rng(seed)
    grid = Grid(nx, ny, 4.0, k)
    n = 4
    maps = rng.random((n, grid.n_cells)) < rng.choice([0.01, 0.1, 0.5], size=(n, 1))
    maps[np.arange(n), rng.integers(0, grid.n_cells, n)] = True
    rows = evasive_kernels.pack_rows(maps, nx, ny)
    before = rows.copy()
    bits = np.unpackbits(rows.view(np.uint8), axis=2, bitorder="little")
    assert np.array_equal(bits[:, :, :nx].reshape(n, -1), maps)
    assert not bits[:, :, nx:].any()
    out = np.empty(60, dtype=np.int64)
    for _trial in range(6):
        pursuer = random_walk(rng, nx, ny, 60, m)
        t0 = int(rng.integers(0, 3 * tx))
        evasive_kernels.uncertainty_steps(rows, pursuer, t0, tx, nx, k, out)
        sets = [set(np.flatnonzero(row).tolist()) for row in maps]
        want, _ = ref_trajectory(nx, ny, k, tx, t0, sets, pursuer, True)
        assert list(out) == want
    assert np.array_equal(rows, before)  # pure


def test_masks_of_cell_sets_equal_footprint_masks():
    grid = Grid(12, 12, 4.0, 1)
    layout = packed_layout(OccupancyModel(grid, 2), 3)
    centres = [5, 77, 143]
    sets = [grid.footprint(c) for c in centres]
    assert layout.masks_of_cell_sets(sets) == layout.step_masks(np.array(centres))


def test_planned_cells_are_where_the_kinematic_vehicle_is():
    grid = Grid(20, 20, 4.0, 2)
    path = WaypointPath(np.array([[2.0, 2.0], [70.0, 10.0], [30.0, 75.0], [5.0, 40.0]]), 20.0)
    v = KinematicVehicle(20.0)
    v.reset(2.0, 2.0, 0.0)
    v.follow(path)
    steps = 80  # beyond the path's end: it holds at the last vertex
    want = [grid.cell_at(*v.advance(0.2).position) for _ in range(steps)]
    got = planned_cells(grid, [path], 0.2, steps)
    assert got.shape == (steps, 1)
    assert list(got[:, 0]) == want


def test_path_value_is_the_average_negative_uncertainty():
    assert path_value(np.array([10, 20, 30]), 0.2, 0.6) == pytest.approx(-20.0)


def test_trajectory_is_fast_enough_for_the_planner():
    # section 5.6.1's setting: 20 x 20 cells, 5 x 5 footprint, n = 5, T = 10 s = 50 steps
    rng = np.random.default_rng(7)
    grid = Grid(20, 20, 4.0, 2)
    model = occupancy_model(grid, 2.5, 0.2)
    layout = packed_layout(model, 5)
    maps = OccupancyMaps.at_cells(model, rng.integers(0, 400, 5))
    for t in range(1, 200):  # grow realistic maps
        maps.predict(t)
    state = layout.pack(maps)
    masks = layout.step_masks(random_walk(rng, 20, 20, 50, 1)[:, 0])
    best = float("inf")
    for _ in range(5):
        c0 = time.perf_counter()
        for _ in range(200):
            layout.trajectory(state, masks, 0)
        best = min(best, (time.perf_counter() - c0) / 200)
    assert best < 1e-3  # ~0.05 ms measured; generous against slow CI machines
