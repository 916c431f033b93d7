"""Shape catalogue (facts §2.2), custom shapes, relative placement (facts §2.3), mirror images."""

import math

import numpy as np
import pytest

from drystone.sim import ShapeError, catalogue, lattice, make_shape, mirrored_name
from drystone.sim.shapes import match_translation, relative_offset, wide_ground_cells

# facts §2.2: outer sides after anchoring, per orientation in side-id order
FACTS_SIDES = {
    "hexagon": [[(0, 0, 0, 0)], [(0, 1, 0, 1)], [(-1, 1, 0, 2)], [(-1, 2, 1, 0)], [(-1, 1, 1, 1)], [(0, 1, 1, 2)]],
    "linkr": [[(0, 0, 0, 0)], [(0, 1, 0, 1)], [(0, 0, 0, 2), (0, 1, 0, 2)], [(1, 1, 1, 0)], [(1, 0, 1, 1)],
              [(1, 0, 1, 2), (1, 1, 1, 2)]],
    "linkl": [[(1, 0, 0, 0)], [(1, 0, 0, 1), (0, 1, 0, 1)], [(0, 1, 0, 2)], [(-1, 1, 1, 0)],
              [(0, 0, 1, 1), (-1, 1, 1, 1)], [(0, 0, 1, 2)]],
    "linkh": [[(0, 0, 0, 0), (1, 0, 0, 0)], [(1, 0, 0, 1)], [(0, 0, 0, 2)], [(-1, 2, 1, 0), (0, 2, 1, 0)],
              [(-1, 2, 1, 1)], [(0, 2, 1, 2)]],
    "ground_triangle": [[], [], [], [(0, 0, 1, 0)], [(0, 0, 1, 1)], [(0, 0, 1, 2)]],
}


@pytest.mark.parametrize("name", sorted(FACTS_SIDES))
def test_catalogue_side_ids_match_the_thesis_code(name):
    shape = catalogue(name)
    got = [[tuple(int(v) for v in s) for s in shape.sides_by_orientation[o]] for o in range(6)]
    assert got == FACTS_SIDES[name]


def test_wide_ground():
    g = catalogue("wide_ground_4")
    assert g.n_sides.tolist() == [0, 0, 0, 4, 4, 4]
    assert [tuple(s[:2]) for s in g.sides_by_orientation[3]] == [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert not g.connected  # a saw-tooth of down triangles touching at corners
    assert wide_ground_cells(2) == [(0, 0, 1), (1, 0, 1)]


def test_hexagon_geometry():
    h = catalogue("hexagon")
    assert h.n_cells == 6
    pts = {tuple(np.round(p, 6)) for p in lattice.lattice_to_xy(h.boundary_vertices)}
    r3 = math.sqrt(3)
    want = {(0, 0), (1, 0), (1.5, r3 / 2), (1, r3), (0, r3), (-0.5, r3 / 2)}
    assert pts == {tuple(np.round(p, 6)) for p in want}
    assert np.allclose(h.centroid, [0.5, r3 / 2])


@pytest.mark.parametrize("name", ["hexagon", "linkr", "linkl", "linkh"])
def test_six_triangle_shapes(name):
    assert catalogue(name).n_cells == 6
    assert catalogue(name).n_sides.sum() == (6 if name == "hexagon" else 8)


def test_custom_shapes_and_rejections():
    diamond = make_shape([(0, 0, 0), (0, 0, 1)])
    assert diamond.n_cells == 2 and diamond.n_sides.sum() == 4
    with pytest.raises(ShapeError, match="edge-connected"):
        make_shape([(0, 0, 0), (2, 0, 0)])
    with pytest.raises(ShapeError, match="edge-connected"):
        make_shape([(0, 0, 1), (1, 0, 1)])  # touch at a corner only
    with pytest.raises(ShapeError, match="twice"):
        make_shape([(0, 0, 0), (0, 0, 0)])
    with pytest.raises(ShapeError, match="r must be"):
        make_shape([(0, 0, 2)])
    with pytest.raises(ShapeError, match="at least one"):
        make_shape([])
    with pytest.raises(ShapeError, match="unknown shape"):
        catalogue("pentagon")


def test_match_translation_any_order():
    h = catalogue("hexagon")
    cells = (h.cells + np.array([4, 2, 0]))[::-1]
    assert match_translation(h, cells) == (4, 2)
    assert match_translation(catalogue("linkr"), cells) is None


def test_relative_placement_k0_puts_the_block_on_top():
    tri = catalogue("ground_triangle")
    h = catalogue("hexagon")
    off = relative_offset(tri, (10, 0), 0, h, 0, 0)
    cells = h.cells + np.array([off[0], off[1], 0])
    assert (10, 0, 0) in {tuple(c) for c in cells.tolist()}  # bottom side on the triangle's top
    # k=3 puts it below (hexagon side 3 = top): the new block's top side meets the support's bottom
    off3 = relative_offset(h, (0, 5), 0, h, 0, 3)
    assert off3[1] < 5


def test_relative_placement_rejects_missing_side_ids():
    h = catalogue("hexagon")
    with pytest.raises(IndexError):
        relative_offset(h, (0, 0), 1, h, 0, 0)


def test_mirror_images():
    assert mirrored_name("hexagon") == "hexagon"
    assert mirrored_name("linkr") == "linkl"
    assert mirrored_name("linkl") == "linkr"
    assert mirrored_name("linkh") == "linkh"
    assert mirrored_name("triangle_up") == "triangle_up"
