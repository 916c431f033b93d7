"""Structure operators: collision, connection (corner contact), d*, closer, n_sides, branching."""

import numpy as np
import pytest
from conftest import BLOCKS, gap_layout, random_structure, two_triangles

from drystone.sim import PlacementError, PlacementStatus, Structure, catalogue, feasible_placements

H = catalogue("hexagon")


def test_initial_dstar_equals_the_gap():
    for gap in range(1, 10):
        assert gap_layout(gap).dstar[0, 1] == pytest.approx(gap)
        assert not gap_layout(gap).connected


def test_first_hexagon_with_gap_1_is_not_closer():
    s = gap_layout(1)
    p = s.place_relative(1, 0, H, 0, 0)
    assert not p.closer  # facts §3 (verified on the thesis code)
    assert p.region == 1


def test_closer_needs_a_strict_decrease():
    s = two_triangles(3).place_relative(1, 0, H, 0, 0)
    assert s.closer and s.structure.dstar[0, 1] < 3
    # a block stacked on top gets no closer
    up = s.structure.place_relative(2, 0, H, 0, 0)
    assert not up.closer
    assert up.structure.dstar[0, 1] == pytest.approx(s.structure.dstar[0, 1])


def test_connection_by_corner_contact():
    s = two_triangles(3)
    s = s.place_relative(1, 0, H, 0, 0).structure.place_relative(2, 0, H, 0, 5).structure
    assert not s.connected
    p = s.place_relative(3, 0, H, 0, 1)
    assert p.structure.connected
    assert 0 in p.touching  # vertex-only contact with the left ground
    assert p.n_sides.sum() == 1  # ... but only one interface (with its support)


def test_dstar_is_the_corner_distance_of_regions():
    s = gap_layout(1).place_relative(1, 0, H, 0, 0).structure
    # the hexagon's lower-left corner is exactly 1 from the wide ground's last corner: no progress
    assert s.dstar[0, 1] == pytest.approx(1.0)
    assert not s.connected


def test_n_sides_counts_every_contact_side_per_orientation():
    s = two_triangles(2)
    s = s.place(H, (5, 0)).structure.place(H, (8, 0)).structure
    p = s.place(H, (6, 1))  # the keystone: rests on both pillars
    assert p.n_sides.tolist() == [0, 0, 0, 0, 1, 1]
    assert p.structure.connected and p.structure.is_stable()


def test_collision_and_bounds():
    s = gap_layout(3).place_relative(1, 0, H, 0, 0).structure
    with pytest.raises(PlacementError) as e:
        s.place(H, s.block(0).offset)
    assert e.value.status is PlacementStatus.COLLISION
    with pytest.raises(PlacementError) as e:
        s.place(H, (25, 0))
    assert e.value.status is PlacementStatus.OUT_OF_BOUNDS
    assert s.check_cells(np.array([[0, 0, 1]])) is PlacementStatus.COLLISION  # the wide ground
    assert s.check_cells(np.array([[0, 1, 0]])) is PlacementStatus.OK


def test_leave_operator():
    s = two_triangles(3).place_relative(1, 0, H, 0, 0).structure
    s = s.place_relative(2, 0, H, 0, 5, held_by=0).structure
    assert s.leave(1)  # robot 1 holds nothing
    assert not s.leave(0)  # the leaning hexagon falls without its robot
    assert s.holds == (1, -1)
    assert s.release(0).holds == (-1, -1)


def test_hold_validation():
    s = gap_layout(2).place_relative(1, 0, H, 0, 0).structure
    with pytest.raises(ValueError, match="two robots"):
        s.with_holds((0, 0))
    with pytest.raises(ValueError, match="does not exist"):
        s.with_holds((3, -1))
    with pytest.raises(ValueError, match="robot 5"):
        s.place(H, (3, 5), held_by=5)


def test_place_with_a_robot_moves_its_hold():
    s = gap_layout(3).place_relative(1, 0, H, 0, 0, held_by=0).structure
    s = s.place_relative(2, 0, H, 0, 5, held_by=0).structure
    assert s.holds == (1, -1)


def test_branching_does_not_change_the_parent():
    rng = np.random.default_rng(3)
    base = random_structure(rng, 6, gap_layout(5), hold_prob=0.0)
    shapes = [catalogue(n) for n in BLOCKS]
    fp = feasible_placements(base, shapes)
    before = (base.occupancy().copy(), base.model.n_cols, base.model.row_index.array.copy(), base.dstar.copy())
    children = [base.place(shapes[int(fp.shape[q])], tuple(int(v) for v in fp.offset[q])).structure for q in range(0, len(fp), 7)]
    assert base.occupancy().tolist() == before[0].tolist()
    assert base.model.n_cols == before[1]
    assert (base.model.row_index.array == before[2]).all()
    assert (base.dstar == before[3]).all()
    # every child equals the same placement built from scratch
    for q, child in zip(range(0, len(fp), 7), children):
        fresh = Structure.empty(base.width, base.height, base.physics)
        for g in base.grounds:
            fresh = fresh.add_ground(g.cells.tolist())
        for b in (*base.blocks, child.blocks[-1]):
            fresh = fresh.place(b.shape, b.offset).structure
        assert (fresh.model.value.array == child.model.value.array).all()
        assert (fresh.model.row_index.array == child.model.row_index.array).all()
        assert fresh.is_stable() == child.is_stable()


def test_three_grounds_dstar_is_relaxed():
    s = Structure.empty(30, 10)
    s = s.add_ground([(2, 0, 1)]).add_ground([(10, 0, 1)]).add_ground([(18, 0, 1)])
    d = s.dstar
    assert d[0, 2] <= d[0, 1] + d[1, 2] + 1e-12
    s = s.place_relative(1, 0, H, 0, 0).structure
    assert s.n_grounds == 3 and not s.connected


def test_obstacles_block_placements_but_touch_nothing():
    s = two_triangles(3).add_obstacle([(6, 2, 0), (6, 2, 1)])
    with pytest.raises(PlacementError) as e:
        s.place(H, (6, 1))  # a hexagon covering (6, 2, 1)
    assert e.value.status is PlacementStatus.COLLISION
    assert s.element_of_cell(6, 2, 0) == -2
    p = s.place_relative(1, 0, H, 0, 0)
    assert all(t >= 0 for t in p.touching)
    with pytest.raises(ValueError, match="before any block"):
        p.structure.add_obstacle([(0, 5, 0)])


def test_contacts_record_side_and_vertex_touches():
    s = two_triangles(3).place_relative(1, 0, H, 0, 0).structure
    s = s.place_relative(2, 0, H, 0, 5).structure.place_relative(3, 0, H, 0, 1).structure
    assert set(s.contacts) == {(1, 2), (2, 3), (3, 4), (0, 4)}


@pytest.mark.parametrize("seed", range(6))
def test_preview_agrees_with_place(seed):
    rng = np.random.default_rng(seed)
    shapes = [catalogue(n) for n in BLOCKS]
    s = random_structure(rng, int(rng.integers(0, 12)), gap_layout(int(rng.integers(1, 8))), hold_prob=0)
    fp = feasible_placements(s, shapes)
    for q in range(0, len(fp), 3):
        shape, off = shapes[int(fp.shape[q])], (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
        pv = s.preview(shape, off)
        placed = s.place(shape, off)
        assert pv.connected == placed.structure.connected
        assert pv.closer == placed.closer and pv.region == placed.region and pv.touching == placed.touching
        assert (pv.n_sides == placed.n_sides).all()
        np.testing.assert_allclose(pv.dstar, placed.structure.dstar)
        np.testing.assert_allclose(pv.centroid, placed.structure.block(placed.block).centroid)
