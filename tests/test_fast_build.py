"""The one-pass builder (``Structure.place_all`` / ``Structure.build`` / ``fileio.build``) against the
block-by-block one, the fast parse against the validating one, and the cheaper failure points."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import gap_layout, random_structure, two_triangles
from hypothesis import given, settings
from hypothesis import strategies as st

from drystone.cli import main
from drystone.sim import Physics, StaticsModel, StaticsSolver, Structure, catalogue, fileio, lattice
from drystone.sim.shapes import make_shape, match_translation
from drystone.sim.structure import BlockPlacement, PlacementError, PlacementStatus

FLATS = ("col_start", "row_index", "value", "_rows", "_blocks", "_iface")


def incremental(spec: fileio.StructureSpec) -> Structure:
    """The structure of ``spec`` built block by block (what ``fileio.build`` did before)."""
    s = Structure.empty(spec.width, spec.height, spec.physics)
    for cells, fr in zip(spec.grounds, spec.ground_friction):
        s = s.add_ground(list(cells), friction=fr)
    holds = [-1] * spec.physics.robots
    for i, b in enumerate(spec.blocks):
        s = s.place(b.shape, b.offset, friction=b.friction).structure
        if b.held_by is not None:
            holds[b.held_by] = i
    return s.with_holds(tuple(holds))


def assert_same_model(m: StaticsModel, n: StaticsModel) -> None:
    assert (m.n_blocks, m.n_interfaces, m.n_cols, m.n_rows, m.nnz) == (n.n_blocks, n.n_interfaces, n.n_cols, n.n_rows, n.nnz)
    for name in FLATS:
        a, b = getattr(m, name).array, getattr(n, name).array
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert np.array_equal(a, b), name
    for holds in ((-1,) * 2, (0, -1), (m.n_blocks - 1, 0)):
        if m.n_blocks and all(h < m.n_blocks for h in holds) and len({h for h in holds if h >= 0}) == sum(h >= 0 for h in holds):
            for x, y in zip(m.full_matrix(holds), n.full_matrix(holds)):
                assert x.dtype == y.dtype and np.array_equal(x, y)


def assert_same(a: Structure, b: Structure) -> None:
    """Every observable (and internal) part of two structures is equal."""
    assert (a.width, a.height, a.physics, a.n_grounds, a.holds) == (b.width, b.height, b.physics, b.n_grounds, b.holds)
    assert len(a.elements) == len(b.elements)
    for x, y in zip(a.elements, b.elements):
        assert x.shape.key == y.shape.key and x.shape.name == y.shape.name
        assert x.offset == y.offset and x.friction == y.friction and x.is_ground == y.is_ground
        assert x.cells.dtype == y.cells.dtype and np.array_equal(x.cells, y.cells) and not x.cells.flags.writeable
    assert np.array_equal(a.occupancy(), b.occupancy()) and np.array_equal(a._occ, b._occ)
    assert a.contacts == b.contacts and a._component == b._component and a.connected == b.connected
    ra, rb = a._regions(), b._regions()
    assert ra[0] == rb[0] and np.array_equal(a.region, b.region)
    assert len(ra[1]) == len(rb[1]) and all(np.array_equal(p.xy(), q.xy()) for p, q in zip(ra[1], rb[1]))
    assert np.array_equal(a.dstar, b.dstar) and not a.dstar.flags.writeable
    assert np.array_equal(a.obstacles, b.obstacles)
    assert_same_model(a.model, b.model)


def assert_same_verdict(a: Structure, b: Structure) -> None:
    ra, rb = a.stability(StaticsSolver(), forces=True), b.stability(StaticsSolver(), forces=True)
    assert ra.status == rb.status
    if ra.stable:
        assert np.array_equal(ra.robot_values, rb.robot_values) and np.array_equal(ra.contact_values, rb.contact_values)
    else:
        assert a.failure_points(StaticsSolver()) == b.failure_points(StaticsSolver())


def random_base(rng: np.random.Generator) -> Structure:
    kind = int(rng.integers(4))
    physics = Physics(friction=float(rng.choice([0.3, 0.5, 0.7])), kernel=float(rng.choice([0.0, 0.2])),
                      robots=int(rng.integers(1, 4)))
    if kind == 0:
        return two_triangles(int(rng.integers(1, 6)), physics=physics)
    if kind == 1:  # three grounds, the middle one with its own friction
        s = Structure.empty(20, 15, physics).add_ground([(i, 0, 1) for i in range(5)])
        return s.add_ground([(9, 0, 1), (10, 0, 1)], friction=0.9).add_ground([(19, 0, 1)])
    return gap_layout(int(rng.integers(1, 12)), physics=physics)


def random_file_structure(seed: int, n_blocks: int) -> Structure:
    rng = np.random.default_rng(seed)
    s = random_structure(rng, n_blocks, random_base(rng))
    # some blocks with their own friction and a custom shape on top, as files may have them
    if s.n_blocks and rng.random() < 0.5:
        blocks = [BlockPlacement(b.shape, b.offset, None, float(rng.choice([0.1, 0.9])) if rng.random() < 0.3 else None)
                  for b in s.blocks]
        custom = make_shape([(0, 0, 0), (0, 1, 1), (1, 0, 0)])
        top = max(int(b.cells[:, 1].max()) for b in s.blocks) + 1
        if top < s.height - 2:
            blocks.append(BlockPlacement(custom, (2, top), None, None))
        base = Structure.empty(s.width, s.height, s.physics)
        for g in s.grounds:
            base = base.add_ground(g.cells, friction=g.friction)
        s = base.place_all(blocks).with_holds(s.holds)
    return s


@pytest.mark.parametrize("seed", range(60))
def test_one_pass_file_build_equals_block_by_block(seed: int) -> None:
    s = random_file_structure(seed, int(np.random.default_rng(seed).integers(0, 31)))
    spec = fileio.parse_structure(json.loads(json.dumps(fileio.structure_to_dict(s))))
    built = fileio.build(spec)
    assert built.structure is not None and not built.collision and not built.out_of_bounds
    reference = incremental(spec)
    assert_same(built.structure, reference)
    assert_same_verdict(built.structure, reference)
    assert fileio.verdict(spec, StaticsSolver()) == _verdict_of(reference)


def _verdict_of(s: Structure) -> dict[str, object]:
    """fileio.verdict computed on an already built structure (the block-by-block one)."""
    original = fileio.build
    try:
        fileio.build = lambda spec: fileio.Built(s, False, False)  # type: ignore[assignment]
        return fileio.verdict(fileio.parse_structure(fileio.structure_to_dict(s)), StaticsSolver())
    finally:
        fileio.build = original


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 30), split=st.floats(0, 1))
def test_place_all_on_any_prefix_equals_place_one_by_one(seed: int, n: int, split: float) -> None:
    """place_all from any intermediate structure (also one with blocks: the LP arrays are extended)
    gives the structure that placing the rest one by one gives, holds included."""
    rng = np.random.default_rng(seed)
    s = random_structure(rng, n, random_base(rng), hold_prob=0)
    robots = len(s.holds)
    items = [BlockPlacement(b.shape, b.offset, int(rng.integers(robots)) if rng.random() < 0.4 else None, None)
             for b in s.blocks]
    k = int(split * len(items))
    prefix = Structure.empty(s.width, s.height, s.physics)
    for g in s.grounds:
        prefix = prefix.add_ground(g.cells, friction=g.friction)
    for it in items[:k]:
        prefix = prefix.place(it.shape, it.offset, held_by=it.held_by).structure
    one_by_one = prefix
    for it in items[k:]:
        one_by_one = one_by_one.place(it.shape, it.offset, held_by=it.held_by).structure
    at_once = prefix.place_all(items[k:])
    assert_same(at_once, one_by_one)
    assert_same_verdict(at_once, one_by_one)


def test_place_all_keeps_the_parent_and_warm_starts() -> None:
    s = random_structure(np.random.default_rng(3), 12, gap_layout(5), hold_prob=0)
    items = [BlockPlacement(b.shape, b.offset) for b in s.blocks]
    base = gap_layout(5)
    half = base.place_all(items[:6])
    before = (half.occupancy().copy(), half.model.n_cols, half.model.row_index.array.copy(), half.dstar.copy())
    solver = StaticsSolver(warm_min_blocks=0)  # (small models are loaded from scratch by default)
    half.stability(solver)
    more = half.place_all(items[6:8])
    assert more.model.lineage() == half.model.lineage()  # extends the parent's arrays: a warm start
    assert more.stability(solver).status == more.stability(StaticsSolver()).status
    assert solver.cold_loads == 1
    full = half.place_all(items[6:])
    assert full.stability(solver).status == full.stability(StaticsSolver()).status
    assert (half.occupancy() == before[0]).all() and half.model.n_cols == before[1]
    assert (half.model.row_index.array == before[2]).all() and (half.dstar == before[3]).all()
    assert half.n_blocks == 6 and full.n_blocks == 12


def test_place_all_from_a_shared_grounds_structure_writes_nothing_into_it() -> None:
    base = gap_layout(4)
    items = [BlockPlacement(catalogue("hexagon"), (2, 1)), BlockPlacement(catalogue("hexagon"), (8, 1))]
    a = base.place_all(items[:1])
    b = base.place_all(items[1:])
    assert base.model.n_blocks == 0 and base.model.row_index.array.size == 0
    assert a.model.n_blocks == b.model.n_blocks == 1
    assert not np.array_equal(a.model.value.array, b.model.value.array) or a.model.n_cols == 0
    assert_same(a, base.place(*items[0][:2]).structure)
    assert_same(b, base.place(*items[1][:2]).structure)


def test_place_all_raises_as_the_first_failing_place() -> None:
    hexagon = catalogue("hexagon")
    base = gap_layout(3)
    ok = BlockPlacement(hexagon, (2, 1))
    base.place_all([ok])
    with pytest.raises(PlacementError) as info:
        base.place_all([ok, BlockPlacement(hexagon, (2, 1))])  # two new blocks on the same cells
    assert info.value.status is PlacementStatus.COLLISION
    with pytest.raises(PlacementError) as info:
        base.place_all([ok, BlockPlacement(hexagon, (2, 2))])  # overlapping, not equal
    assert info.value.status is PlacementStatus.COLLISION
    with pytest.raises(PlacementError) as info:
        base.place_all([ok, BlockPlacement(hexagon, (base.width, 1))])
    assert info.value.status is PlacementStatus.OUT_OF_BOUNDS
    with pytest.raises(PlacementError) as info:
        base.place_all([BlockPlacement(catalogue("triangle_down"), (1, 0))])  # into the ground
    assert info.value.status is PlacementStatus.COLLISION
    with pytest.raises(ValueError, match="robot 5 does not exist"):
        base.place_all([ok, BlockPlacement(hexagon, (8, 1), held_by=5)])
    assert base.place_all([]) is base


def test_place_all_with_obstacles_and_vertex_only_touches() -> None:
    s = Structure.empty(12, 10).add_ground([(0, 0, 1), (1, 0, 1)]).add_ground([(6, 0, 1)])
    s = s.add_obstacle([(3, 0, 0), (3, 0, 1)])
    tri = catalogue("triangle_up")
    items = [BlockPlacement(tri, (x, 0)) for x in (0, 2, 4, 5)] + [BlockPlacement(catalogue("hexagon"), (1, 1))]
    one_by_one = s
    for it in items:
        one_by_one = one_by_one.place(it.shape, it.offset).structure
    assert_same(s.place_all(items), one_by_one)


def test_lazy_regions_then_place_and_preview_match() -> None:
    """A structure from place_all computes regions and d* when first needed; placing on it or
    previewing from it gives what the block-by-block structure gives."""
    s = random_structure(np.random.default_rng(11), 15, gap_layout(6), hold_prob=0)
    items = [BlockPlacement(b.shape, b.offset) for b in s.blocks]
    lazy = gap_layout(6).place_all(items)
    assert lazy._pending is not None
    shape = catalogue("linkh")
    from drystone.sim import feasible_placements

    fp = feasible_placements(s, [shape])
    for q in range(0, len(fp), max(1, len(fp) // 8)):
        off = (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
        pa, pb = lazy.preview(shape, off), s.preview(shape, off)
        assert (pa.closer, pa.region, pa.touching, pa.connected) == (pb.closer, pb.region, pb.touching, pb.connected)
        assert np.array_equal(pa.dstar, pb.dstar) and np.array_equal(pa.n_sides, pb.n_sides)
    assert lazy._pending is None
    off = (int(fp.offset[0, 0]), int(fp.offset[0, 1]))
    assert_same(gap_layout(6).place_all(items).place(shape, off).structure, s.place(shape, off).structure)


@pytest.mark.parametrize("seed", range(5))
def test_batch_and_single_block_columns_are_identical(seed: int) -> None:
    """StaticsModel.add_blocks_columns (one pass) against add_block (absolute sides, one block at a time)."""
    s = random_structure(np.random.default_rng(seed), 12, gap_layout(5), hold_prob=0)
    occ = s.occupancy()
    g = s.n_grounds
    single = StaticsModel()
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("mass", "centroid", "mu", "q", "sides", "sup")}
    for b, blk in enumerate(s.blocks):
        across = lattice.side_neighbour(blk.sides)
        inside = (across[:, 0] >= 0) & (across[:, 0] < s.width) & (across[:, 1] >= 0) & (across[:, 1] < s.height)
        owner = np.full(len(across), -1)
        owner[inside] = occ[across[inside, 0], across[inside, 1], across[inside, 2]]
        earlier = (owner >= 0) & (owner < g + b)
        sup = owner[earlier]
        single = single.add_block(6.0, blk.centroid, 0.5, across[earlier], sup, np.where(sup >= g, sup - g, -1), 0.2)
        parts["q"].append(np.array([len(sup)]))
        parts["sides"].append(across[earlier])
        parts["sup"].append(sup)
        parts["centroid"].append(blk.centroid[None])
    from drystone.sim.physics import column_coefficients, contact_geometry

    sides = np.concatenate(parts["sides"])
    normals, tangents, points = contact_geometry(sides, 0.2)
    sup = np.concatenate(parts["sup"])
    n = s.n_blocks
    batch = StaticsModel().add_blocks_columns(
        np.full(n, 6.0), np.concatenate(parts["centroid"]), np.full(n, 0.5), np.concatenate(parts["q"]),
        column_coefficients(normals, tangents, points), normals, tangents, points, sup, np.where(sup >= g, sup - g, -1),
    )
    assert_same_model(batch, single)  # exactly: one pass = block by block, same inputs
    # Structure.place translates per-shape tables instead (equal up to rounding)
    np.testing.assert_allclose(batch.value.array, s.model.value.array, atol=1e-12)
    assert np.array_equal(batch.row_index.array, s.model.row_index.array)
    assert np.array_equal(batch.col_start.array, s.model.col_start.array)


def test_failure_points_on_a_reused_instance_equal_a_fresh_solver() -> None:
    solver = StaticsSolver()
    seen = 0
    for seed in range(40):
        s = random_structure(np.random.default_rng(seed), 8, gap_layout(5), hold_prob=0.7)
        if s.stability(solver).stable:
            continue
        seen += 1
        assert solver.failure_points(s.model, s.holds, s.physics) == StaticsSolver().failure_points(s.model, s.holds, s.physics)
    assert seen >= 10


# ---------------------------------------------------------------------------------------------- parse
def _doc(cells: list[object], shape: object = "hexagon") -> dict[str, object]:
    return {"format": fileio.FORMAT, "grid": [20, 15], "grounds": [{"cells": [[0, 0, 1], [1, 0, 1]]}],
            "blocks": [{"shape": shape, "cells": cells}]}


HEX = [list(c) for c in catalogue("hexagon").cells.tolist()]


@pytest.mark.parametrize(
    ("cell", "message"),
    [
        ([1, 2], "is not an [x, y, r] integer triple"),
        ([1, 2, True], "is not an [x, y, r] integer triple"),
        ([1.0, 2, 0], "is not an [x, y, r] integer triple"),
        ("abc", "is not an [x, y, r] integer triple"),
        ([1, 2, 2], "has r=2; r must be 0 (up) or 1 (down)"),
        ([1, 2, -1], "has r=-1"),
        ([10**7, 2, 0], "is too far out"),
        ([1, -(10**7), 0], "is too far out"),
    ],
)
def test_bad_cells_keep_their_messages(cell: object, message: str) -> None:
    with pytest.raises(fileio.StructureFileError) as info:
        fileio.parse_structure(_doc([cell, *HEX[1:]]))
    assert str(info.value).startswith("block 0: cell ") and message in str(info.value)


def test_catalogue_cells_in_any_order_and_wrong_ones() -> None:
    moved = [[x + 3, y + 1, r] for x, y, r in HEX]
    spec = fileio.parse_structure(_doc(moved[::-1]))
    assert spec.blocks[0].offset == (3, 1) and spec.blocks[0].shape is catalogue("hexagon")
    bad = [*moved[:-1], [moved[-1][0] + 5, moved[-1][1], moved[-1][2]]]
    with pytest.raises(fileio.StructureFileError, match="cells do not form a 'hexagon'"):
        fileio.parse_structure(_doc(bad))
    with pytest.raises(fileio.StructureFileError, match="a cell is listed twice"):
        fileio.parse_structure(_doc([*moved[:-1], moved[0]]))
    with pytest.raises(fileio.StructureFileError, match="cells do not form a 'linkr'"):
        fileio.parse_structure(_doc(moved, "linkr"))
    with pytest.raises(fileio.StructureFileError, match="edge-connected"):
        fileio.parse_structure(_doc([[2, 2, 0], [5, 5, 0]], None))


@settings(max_examples=200, deadline=None)
@given(
    name=st.sampled_from(["hexagon", "linkr", "linkl", "linkh", "triangle_up", "triangle_down"]),
    dx=st.integers(-50, 50), dy=st.integers(-50, 50), perm_seed=st.integers(0, 1000),
    nudge=st.integers(-1, 2), which=st.integers(0, 5),
)
def test_translation_matches_match_translation(name: str, dx: int, dy: int, perm_seed: int, nudge: int, which: int) -> None:
    shape = catalogue(name)
    cells = [(x + dx, y + dy, r) for x, y, r in shape.cells.tolist()]
    rng = np.random.default_rng(perm_seed)
    cells = [cells[i] for i in rng.permutation(len(cells))]
    i = which % len(cells)
    x, y, r = cells[i]
    cells[i] = (x + nudge, y, r) if nudge != 2 else (x, y, 1 - r)
    assert fileio._translation(name, tuple(cells)) == match_translation(shape, cells)


def test_custom_blocks_share_a_cached_shape_equal_to_make_shape() -> None:
    cells = [[4, 4, 0], [4, 5, 1], [5, 4, 0]]
    doc = _doc(cells, None)
    doc["blocks"].append({"cells": [[7, 4, 0], [7, 5, 1], [8, 4, 0]]})  # type: ignore[attr-defined]
    spec = fileio.parse_structure(doc)
    a, b = spec.blocks
    assert a.shape is b.shape and a.offset == (4, 4) and b.offset == (7, 4)
    ref = make_shape([tuple(c) for c in cells])
    assert np.array_equal(a.shape.cells, ref.cells) and np.array_equal(a.shape.sides, ref.sides)
    assert np.array_equal(a.shape.boundary_vertices, ref.boundary_vertices)


# ------------------------------------------------------------------------------------------------ CLI
def test_failure_points_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    hexagon = catalogue("hexagon")
    s = gap_layout(3).place(hexagon, (2, 1)).structure.place(hexagon, (9, 5)).structure  # floating: unstable
    path = tmp_path / "s.json"
    path.write_text(json.dumps(fileio.structure_to_dict(s)))
    assert main(["check", str(path), "--json", "--failure-points"]) == 0
    full = json.loads(capsys.readouterr().out)
    assert full["stable"] is False and full["failure_points"]
    assert main(["check", str(path), "--json"]) == 0  # the default: no failure points
    short = json.loads(capsys.readouterr().out)
    assert short["failure_points"] is None
    assert {**full, "failure_points": None} == short
    assert main(["check", str(path), "--no-failure-points"]) == 0
    assert "UNSTABLE" in capsys.readouterr().out


def _replay(seed: int) -> tuple[Structure, list[Structure]]:
    """A random structure's blocks placed one by one on its grounds (every intermediate kept)."""
    s = random_file_structure(seed, 14)
    base = Structure.empty(s.width, s.height, s.physics)
    for g in s.grounds:
        base = base.add_ground(g.cells, friction=g.friction)
    out, t = [], base
    for b in s.blocks:
        t = t.place(b.shape, b.offset, friction=b.friction).structure
        out.append(t)
    return base, out


@pytest.mark.parametrize("seed", range(8))
def test_offset_cache_cold_warm_and_evicted_give_the_same_structures(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Structure.place reads a shape's tables translated to the offset from a per-offset cache: a
    cold cache (tables rebuilt), a warm one and one that keeps evicting build identical structures."""
    from drystone.sim import structure as sm

    sm._shape_tables.cache_clear()
    _, cold = _replay(seed)
    _, warm = _replay(seed)
    monkeypatch.setattr(sm, "_TRANSLATED_PER_SHAPE", 1)
    sm._shape_tables.cache_clear()
    _, evicted = _replay(seed)
    assert len(cold) == len(warm) == len(evicted)
    for a, b, c in zip(cold, warm, evicted):
        assert_same(a, b)
        assert_same(a, c)
    assert all(len(t.at) <= 1 for t in [sm._shape_tables(b.shape, c.physics.kernel, c._occ.shape[1] * 2) for c in evicted[-1:] for b in c.blocks])


def test_translated_tables_are_the_shape_tables_moved() -> None:
    """The cached translation of a shape's tables: cells, probe and vertices moved by the offset,
    moments gaining shift × direction, contact points the shift, directions unchanged."""
    from drystone.sim import structure as sm

    s = gap_layout(4)
    shape = catalogue("linkr")
    stride = s._occ.shape[1] * 2
    tab = sm._shape_tables(shape, s.physics.kernel, stride)
    dx, dy = 5, 3
    at = sm._translated(tab, dx, dy, stride)
    assert sm._translated(tab, dx, dy, stride) is at
    sx, sy = dx + 0.5 * dy, np.sqrt(3) / 2 * dy
    assert np.allclose(at.shift, (sx, sy)) and not at.columns.flags.writeable
    base = (dx + 2) * stride + (dy + 2) * 2
    assert np.array_equal(at.cells, tab.cell_flat + base) and np.array_equal(at.probe, tab.probe + base)
    assert np.allclose(at.points, lattice.lattice_to_xy(shape.boundary_vertices + (dx, dy)))
    own = tab.own.copy()
    own[..., 2] += sx * tab.moment_x - sy * tab.moment_y
    assert np.allclose(at.columns[:, 0:18].reshape(-1, 6, 3), own)
    assert np.array_equal(at.columns[:, 18:34], tab.columns[:, 18:34])
    assert np.allclose(at.columns[:, 34:38], tab.columns[:, 34:38] + (sx, sy, sx, sy))


def test_element_is_immutable_pickles_and_computes_its_cells() -> None:
    """Element: cells = shape cells + offset (read-only, computed when first read), no attribute can
    be set, pickle and weak references work."""
    import pickle
    import weakref

    from drystone.sim.structure import Element

    hexagon = catalogue("hexagon")
    e = Element.at(hexagon, (3, 4))
    assert e._cells is None
    assert np.array_equal(e.cells, hexagon.cells + (3, 4, 0)) and not e.cells.flags.writeable
    assert e.cells is e.cells
    with pytest.raises(AttributeError, match="immutable"):
        e.offset = (0, 0)  # type: ignore[misc]
    with pytest.raises(AttributeError, match="immutable"):
        del e.friction
    f = pickle.loads(pickle.dumps(e))
    assert (f.shape.key, f.offset, f.friction, f.is_ground) == (hexagon.key, (3, 4), None, False)
    assert np.array_equal(f.cells, e.cells)
    assert weakref.ref(e)() is e
    s = gap_layout(3).place(hexagon, (2, 0)).structure
    assert np.array_equal(s.blocks[0].cells, hexagon.cells + (2, 0, 0))


def test_buffers_keep_their_lineage_when_they_grow_and_branch_after() -> None:
    """A Flat outgrowing its capacity moves to a larger buffer of the same lineage; appending to a
    view of the old buffer afterwards branches (a new lineage) and leaves the grown one intact."""
    from drystone.sim._buffers import Flat

    a = Flat.empty(np.int64, capacity=4).extend([1, 2, 3, 4])
    b = a.extend([5])  # past the capacity: moved
    assert b.store_id == a.store_id and b.array.tolist() == [1, 2, 3, 4, 5]
    c = a.extend([9])  # a's old buffer is closed: a branch
    assert c.store_id != a.store_id and c.array.tolist() == [1, 2, 3, 4, 9]
    assert b.array.tolist() == [1, 2, 3, 4, 5] and a.array.tolist() == [1, 2, 3, 4]
    d, rows = b.reserve(2)
    rows[:] = [6, 7]
    assert d.store_id == b.store_id and d.array.tolist() == [1, 2, 3, 4, 5, 6, 7]
    e = b.extend([0])  # b is no longer the longest view: a branch
    assert e.store_id != b.store_id and d.array.tolist() == [1, 2, 3, 4, 5, 6, 7]


def test_occupancy_view_is_the_occupancy_with_empty_guard_cells() -> None:
    s = random_structure(np.random.default_rng(5), 6, gap_layout(4), hold_prob=0)
    assert np.array_equal(s.occupancy_view(), s.occupancy()) and s.occupancy_view().dtype == np.int32
    v = s.occupancy_view(2)
    assert v.shape == (s.width + 2, s.height + 2, 2) and not v.flags.writeable
    assert np.array_equal(v[: s.width, : s.height], s.occupancy())
    assert (v[s.width :] == -1).all() and (v[:, s.height :] == -1).all()
    with pytest.raises(ValueError, match="extra must be in 0..2"):
        s.occupancy_view(3)


@pytest.mark.parametrize("flags", [["--json"], ["--json", "--failure-points"], ["--failure-points"]])
def test_two_thread_check_prints_what_one_thread_prints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, flags: list[str]
) -> None:
    """With several files and two cores, ``check`` builds in one thread and solves in another, up to
    ``_AHEAD`` files ahead: the same lines in the same order (stdout and stderr), the same exit status,
    as the one-thread path — over more files than the window, with repeated texts and malformed files."""
    from drystone.commands import check

    paths = []
    for seed in range(90):
        s = random_file_structure(seed, int(np.random.default_rng(seed).integers(0, 16)))
        path = tmp_path / f"{seed:03d}.json"
        path.write_text(json.dumps(fileio.structure_to_dict(s)))
        paths.append(str(path))
    (tmp_path / "bad.json").write_text('{"format": "drystone.structure/1"')
    paths[10:10] = [str(tmp_path / "bad.json"), paths[3], str(tmp_path / "missing.json")]
    paths.append(paths[0])

    def run(cores: int) -> tuple[int, str, str]:
        monkeypatch.setattr(check, "available_cores", lambda: cores)
        code = main(["check", *flags, *paths])
        out = capsys.readouterr()
        return code, out.out, out.err

    one, two = run(1), run(2)
    assert one == two
    assert one[0] == 2 and one[1].count("\n") >= 90


def test_an_interrupted_two_thread_check_stops_its_thread(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C while ``check`` builds file 20 of 40 (the LP thread may have files queued): exit status
    130, the 19 files read before it are printed in order (their LPs are finished on the way out),
    and no solver thread is left."""
    import threading

    from drystone.commands import check

    monkeypatch.setattr(check, "available_cores", lambda: 2)
    paths = []
    for seed in range(40):
        path = tmp_path / f"{seed:03d}.json"
        path.write_text(json.dumps(fileio.structure_to_dict(random_file_structure(seed, 6))))
        paths.append(str(path))
    real, calls = fileio.build, []

    def interrupted(spec: fileio.StructureSpec) -> fileio.Built:
        calls.append(1)
        if len(calls) == 20:
            raise KeyboardInterrupt
        return real(spec)

    monkeypatch.setattr(fileio, "build", interrupted)
    assert main(["check", "--json", *paths]) == 130
    out = capsys.readouterr()
    assert "interrupted" in out.err
    printed = [json.loads(line)["file"] for line in out.out.splitlines()]
    assert printed == paths[:19]
    assert not [t for t in threading.enumerate() if t.name.startswith("drystone-check")]
