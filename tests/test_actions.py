"""Feasible relative placements (facts §2.6) and the vectorised collision check."""

import numpy as np
import pytest
from conftest import BLOCKS, gap_layout, random_structure

from drystone.sim import PlacementStatus, catalogue, feasible_placements

SHAPES = [catalogue(n) for n in BLOCKS]


def test_candidate_counts_of_the_thesis():
    s = gap_layout(3)
    assert len(feasible_placements(s, SHAPES, supports=[1], remove_colliding=False)) == 15
    fits = feasible_placements(s, SHAPES, supports=[1], remove_colliding=False).fits
    assert fits.sum() <= 5  # only k = 0 can stay above y = 0
    s = s.place_relative(1, 0, SHAPES[0], 0, 0).structure
    assert len(feasible_placements(s, SHAPES, supports=[2], remove_colliding=False)) == 30
    for link in SHAPES[1:]:
        t = s.place_relative(2, 0, link, 0, 0).structure
        assert len(feasible_placements(t, SHAPES, supports=[3], remove_colliding=False)) == 40


@pytest.mark.parametrize("seed", range(8))
def test_fits_agrees_with_the_simulator(seed):
    s = random_structure(np.random.default_rng(seed), 12, gap_layout(6), hold_prob=0)
    fp = feasible_placements(s, SHAPES, remove_colliding=False)
    for q in range(len(fp)):
        shape = SHAPES[int(fp.shape[q])]
        cells = shape.cells + np.array([fp.offset[q, 0], fp.offset[q, 1], 0])
        assert fp.fits[q] == (s.check_cells(cells) is PlacementStatus.OK)
        off = s.relative_offset(int(fp.support[q]), int(fp.support_side[q]), shape, int(fp.new_side[q]), int(fp.k[q]))
        assert off == (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
    kept = feasible_placements(s, SHAPES)
    assert len(kept) == int(fp.fits.sum()) and kept.fits.all()


def test_every_fitting_placement_touches_its_support():
    s = random_structure(np.random.default_rng(11), 8, gap_layout(4), hold_prob=0)
    fp = feasible_placements(s, SHAPES)
    for q in range(0, len(fp), 5):
        p = s.place(SHAPES[int(fp.shape[q])], (int(fp.offset[q, 0]), int(fp.offset[q, 1])))
        assert int(fp.support[q]) in p.touching
        assert p.n_sides.sum() >= 1
