"""D64: a vehicle outside the arena senses only the arena cells its footprint overlaps."""

from __future__ import annotations

import numpy as np

from ssm.grid import Grid
from ssm.sensor import NOT_SEEN, SensorModel

GRID = Grid(25, 25, 4.0, 2)  # the chapter 4 arena: 100 m, 4 m cells, 5 x 5 footprint


def test_over_the_arena_the_centres_are_the_cells():
    xy = np.array([[0.0, 0.0], [99.9, 50.0], [100.0, 100.0], [37.3, 12.0]])
    assert np.array_equal(GRID.sensing_centres(xy), GRID.cells_at(xy))


def test_just_outside_only_the_overlapped_edge_cells_are_sensed():
    centres = GRID.sensing_centres(np.array([[-5.0, 50.0]]))  # cell column i = -2
    assert centres[0] < 0 and GRID.centres_ij(centres).tolist() == [[-2, 12]]
    delta = GRID.footprint_union(centres)
    i, j = delta % 25, delta // 25
    assert set(i.tolist()) == {0} and set(j.tolist()) == {10, 11, 12, 13, 14}
    # the clamped rule sensed a full 3-column block of edge cells from there
    assert len(GRID.footprint(GRID.cell_at(-5.0, 50.0))) == 15


def test_far_outside_nothing_is_sensed_and_nothing_is_seen():
    centres = GRID.sensing_centres(np.array([[-30.0, 50.0], [50.0, 140.0]]))
    delta = GRID.footprint_union(centres)
    assert len(delta) == 0
    cells = np.array([0, 12 * 25, 624])
    assert not GRID.in_footprint(cells, centres).any()
    # even a sensor that always reports a ghost cannot report one from no footprint, and it
    # draws the same random numbers as anywhere else
    rng, twin = np.random.default_rng(1), np.random.default_rng(1)
    reports = SensorModel(false_positive=1.0, false_negative=0.0).measure(
        cells, np.zeros(3, dtype=bool), delta, rng)
    assert (reports == NOT_SEEN).all()
    twin.random((2, 3))
    assert rng.random() == twin.random()


def test_one_vehicle_outside_and_one_inside_sense_their_own_overlaps():
    xy = np.array([[-5.0, 50.0], [50.0, 50.0]])
    centres = GRID.sensing_centres(xy)
    assert centres.shape == (2,) and centres[0] < 0 and centres[1] == GRID.cell_at(50, 50)
    delta = GRID.footprint_union(centres)
    expected = np.union1d(GRID.footprint_union(centres[:1]), GRID.footprint(GRID.cell_at(50, 50)))
    assert np.array_equal(delta, expected)
