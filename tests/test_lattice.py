"""Lattice conventions of DESIGN.md §2 / facts §1."""

import itertools
import math

import numpy as np

from drystone.sim import lattice

ALL_SIDES = np.array([(x, y, r, s) for x, y, r, s in itertools.product(range(-2, 3), range(-2, 3), (0, 1), (0, 1, 2))])


def test_lattice_point():
    assert np.allclose(lattice.lattice_to_xy(np.array([[1, 2]])), [[2.0, math.sqrt(3)]])


def test_cell_vertices_and_centroids():
    up = lattice.cell_vertices(np.array([[0, 0, 0]]))[0]
    down = lattice.cell_vertices(np.array([[0, 0, 1]]))[0]
    h = math.sqrt(3) / 2
    assert np.allclose(up, [[0, 0], [1, 0], [0.5, h]])
    assert np.allclose(down, [[0, 0], [1, 0], [0.5, -h]])
    c = lattice.cell_centroids(np.array([[0, 0, 0], [0, 0, 1]]))
    assert np.allclose(c, [[0.5, h / 3], [0.5, -h / 3]])
    # centroid = mean of vertices
    assert np.allclose(c, lattice.cell_vertices(np.array([[0, 0, 0], [0, 0, 1]])).mean(axis=1))


def test_neighbour_rules_of_the_design():
    got = lattice.side_neighbour(np.array([[3, 4, 0, 0], [3, 4, 0, 1], [3, 4, 0, 2], [3, 4, 1, 1], [3, 4, 1, 2]]))
    assert got.tolist() == [[3, 4, 1, 0], [3, 5, 1, 1], [2, 5, 1, 2], [3, 3, 0, 1], [4, 3, 0, 2]]


def test_neighbour_is_an_involution_and_flips_orientation_by_three():
    n = lattice.side_neighbour(ALL_SIDES)
    assert (lattice.side_neighbour(n) == ALL_SIDES).all()
    assert ((lattice.orientation(ALL_SIDES) + 3) % 6 == lattice.orientation(n)).all()


def test_neighbour_is_the_same_segment():
    a = lattice.side_endpoints(ALL_SIDES)
    b = lattice.side_endpoints(lattice.side_neighbour(ALL_SIDES))
    same = np.isclose(a, b).all(axis=(1, 2)) | np.isclose(a, b[:, ::-1]).all(axis=(1, 2))
    assert same.all()


def test_side_segments_are_edges_of_their_cell_and_normals_point_out():
    verts = lattice.cell_vertices(ALL_SIDES[:, :3])
    cent = lattice.cell_centroids(ALL_SIDES[:, :3])
    ends = lattice.side_endpoints(ALL_SIDES)
    for v, e in zip(verts, ends):
        for p in e:
            assert np.isclose(v, p).all(axis=1).any()
    mid = ends.mean(axis=1)
    normals = lattice.SIDE_NORMALS[lattice.orientation(ALL_SIDES)]
    assert (((mid - cent) * normals).sum(axis=1) > 0).all()


def test_mirror_is_an_involution_and_reflects_geometry():
    cells = np.array([(x, y, r) for x in range(-3, 4) for y in range(4) for r in (0, 1)])
    m = lattice.mirror_cells(cells, axis=5)
    assert (lattice.mirror_cells(m, axis=5) == cells).all()
    c0 = lattice.cell_centroids(cells)
    c1 = lattice.cell_centroids(m)
    assert np.allclose(c0[:, 1], c1[:, 1])
    assert np.allclose(c0[:, 0] + c1[:, 0], (c0[0, 0] + c1[0, 0]))


def test_bounds():
    assert lattice.in_bounds(np.array([[0, 0, 0], [19, 14, 1]]), 20, 15)
    assert not lattice.in_bounds(np.array([[20, 0, 0]]), 20, 15)
    assert not lattice.in_bounds(np.array([[0, -1, 1]]), 20, 15)
