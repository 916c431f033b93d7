"""From plan to workshop (issue 17): cutting templates and assembly sheets, read back from the files."""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drystone.cli import main
from drystone.game import replay
from drystone.render.workshop import (
    G,
    assembly_plan,
    best_rotation,
    nest,
    newtons_per_unit,
    outline,
    parse_length,
    parse_mass,
    parse_sheet,
    piece_groups,
    same_piece,
)
from drystone.sim import EpisodeRecorder, Physics, Structure, catalogue, lattice, load_episode

ROOT = Path(__file__).resolve().parents[1]
ARCH = ROOT / "examples" / "episodes" / "arch-gap3.json"
SVG_NS = {"svg": "http://www.w3.org/2000/svg"}
SQ3_4 = math.sqrt(3.0) / 4.0


# ---------------------------------------------------------------------------------------- helpers


def _ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return poly if area > 0 else poly[::-1]


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return abs(0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def _shrink(poly: np.ndarray, d: float) -> np.ndarray:
    """The polygon whose sides are those of ``poly`` moved ``d`` inwards (line intersections): the
    piece a cut of kerf 2d along ``poly`` leaves."""
    p = _ccw(np.asarray(poly, dtype=float))
    n = len(p)
    lines = []
    for i in range(n):
        a, b = p[i], p[(i + 1) % n]
        t = (b - a) / np.linalg.norm(b - a)
        inward = np.array([-t[1], t[0]])  # left of travel: inside a CCW polygon
        lines.append((a + d * inward, t))
    out = []
    for i in range(n):
        (p1, t1), (p2, t2) = lines[i - 1], lines[i]
        m = np.array([t1, -t2]).T
        s = np.linalg.solve(m, p2 - p1)
        out.append(p1 + s[0] * t1)
    return np.array(out)


def _check_piece(cut: np.ndarray, side: float, kerf: float, n_cells: int) -> None:
    """The cut path, shrunk by kerf/2, has sides that are whole multiples of ``side`` and the area of
    ``n_cells`` triangles; and each cut side is kerf/2 from the piece's side."""
    piece = _shrink(cut, kerf / 2)
    sides = np.linalg.norm(np.roll(piece, -1, axis=0) - piece, axis=1)
    multiples = sides / side
    np.testing.assert_allclose(multiples, np.round(multiples), atol=1e-4)
    assert (np.round(multiples) >= 1).all()
    assert _area(piece) == pytest.approx(n_cells * SQ3_4 * side**2, rel=1e-6)
    if kerf > 0:
        assert _area(cut) > _area(piece)


def _svg_scale(root: ET.Element) -> tuple[float, float]:
    """(mm per user unit, height in user units) of a written SVG."""
    vb = [float(v) for v in root.attrib["viewBox"].split()]
    width_mm = float(root.attrib["width"].removesuffix("mm"))
    return width_mm / vb[2], vb[3]


def _svg_paths(path: Path, prefix: str) -> dict[str, list[np.ndarray]]:
    """``{gid: [loop [v, 2] mm, ...]}`` of the groups whose id starts with ``prefix``."""
    root = ET.parse(path).getroot()
    mm, height = _svg_scale(root)
    out: dict[str, list[np.ndarray]] = {}
    for g in root.iter("{http://www.w3.org/2000/svg}g"):
        gid = g.attrib.get("id", "")
        if not gid.startswith(prefix):
            continue
        d = g.find("svg:path", SVG_NS).attrib["d"]
        loops = []
        for sub in re.findall(r"M([^z]*)z", d):
            nums = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", sub)]
            pts = np.array(nums).reshape(-1, 2)
            pts[:, 1] = height - pts[:, 1]
            if np.allclose(pts[0], pts[-1]):  # the closing point repeats the first
                pts = pts[:-1]
            loops.append(pts * mm)
        out[gid] = loops
    return out


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    got = capsys.readouterr()
    return code, got.out, got.err


# ---------------------------------------------------------------------------------------- units


def test_units_parse_and_reject() -> None:
    assert parse_length("40mm") == 40.0
    assert parse_length("4 cm") == 40.0
    assert parse_length("1.5in") == pytest.approx(38.1)
    assert parse_length("0mm", allow_zero=True) == 0.0
    assert parse_mass("50g") == pytest.approx(0.05)
    assert parse_mass("0.2kg") == pytest.approx(0.2)
    assert parse_sheet("600x400mm") == (600.0, 400.0)
    assert parse_sheet("60cm x 40cm") == (600.0, 400.0)
    for bad in ("40", "40 furlongs", "-40mm", "0mm", "mm", "nanmm", ""):
        with pytest.raises(ValueError):
            parse_length(bad)
    for bad in ("50", "50lb", "0g", "-1g"):
        with pytest.raises(ValueError):
            parse_mass(bad)
    for bad in ("600x400", "600mm", "600x", "axbmm"):
        with pytest.raises(ValueError):
            parse_sheet(bad)


def test_pieces_the_same_turned_or_flipped() -> None:
    names = ["hexagon", "linkr", "linkl", "linkh", "triangle_up", "triangle_down"]
    assert piece_groups([catalogue(n) for n in names]) == [
        ["hexagon"], ["linkr", "linkl", "linkh"], ["triangle_up", "triangle_down"]
    ]
    assert not same_piece(catalogue("hexagon"), catalogue("linkr"))


# ---------------------------------------------------------------------------------------- outlines


@pytest.mark.parametrize("name", ["hexagon", "linkr", "linkl", "linkh", "triangle_down"])
@pytest.mark.parametrize("kerf", [0.0, 0.15, 1.0])
def test_outline_geometry(name: str, kerf: float) -> None:
    shape = catalogue(name)
    o = outline(shape, 40.0, kerf)
    assert o.area_mm2() == pytest.approx(shape.n_cells * SQ3_4 * 1600)
    _check_piece(o.cut[0], 40.0, kerf, shape.n_cells)
    # each cut side lies kerf/2 outside the nominal side, parallel to it
    a, b = o.nominal[0], np.roll(o.nominal[0], -1, axis=0)
    t = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    right = np.stack([t[:, 1], -t[:, 0]], axis=1)
    np.testing.assert_allclose(((o.cut[0] - a) * right).sum(axis=1), kerf / 2, atol=1e-9)


def test_custom_ring_has_a_hole_that_the_kerf_shrinks() -> None:
    from drystone.sim import make_shape

    # the 18 triangles around a hexagon (centroids between 0.6 and 1.6 side lengths from its centre)
    grid = np.array([(x, y, r) for x in range(-3, 5) for y in range(-2, 5) for r in (0, 1)])
    dist = np.linalg.norm(lattice.cell_centroids(grid) - lattice.lattice_to_xy(np.array([[1, 1]])), axis=1)
    ring = make_shape(grid[(dist > 0.6) & (dist < 1.6)], name="ring")
    assert ring.n_cells == 18
    o = outline(ring, 20.0, 0.4)
    assert len(o.cut) == 2  # the outer loop and the hexagonal hole
    hole_nominal, hole_cut = o.nominal[1], o.cut[1]
    assert _area(hole_cut) < _area(hole_nominal) == pytest.approx(6 * SQ3_4 * 400)
    assert o.area_mm2() == pytest.approx(ring.n_cells * SQ3_4 * 400)


def test_pinched_shape_is_rejected() -> None:
    from drystone.sim import make_shape
    from drystone.sim.shapes import ShapeError

    # edge-connected, but two of its triangles also meet at one corner across a notch
    shape = make_shape([(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, -1, 0), (0, -1, 1), (1, -2, 0), (1, 0, 0),
                        (1, -1, 1), (1, 0, 1)])
    with pytest.raises(ShapeError, match="single corner at lattice point"):
        outline(shape, 10.0)


# ---------------------------------------------------------------------------------------- files


@pytest.mark.parametrize("kerf", ["0mm", "0.15mm", "0.8mm"])
def test_svg_outlines_have_the_side_after_kerf(tmp_path: Path, capsys: pytest.CaptureFixture[str], kerf: str) -> None:
    out = tmp_path / "blocks.svg"
    code, stdout, err = _run(capsys, "templates", "--shapes", "hexagon,linkr:2,linkl,linkh", "--side", "40mm",
                             "--kerf", kerf, "-o", str(out))
    assert code == 0, err
    assert "5 pieces" in stdout
    k = parse_length(kerf, allow_zero=True)
    cuts = _svg_paths(out, "cut-")
    assert sorted(cuts) == ["cut-1-hexagon-1", "cut-1-linkh-1", "cut-1-linkl-1", "cut-1-linkr-1", "cut-1-linkr-2"]
    for loops in cuts.values():
        assert len(loops) == 1
        _check_piece(loops[0], 40.0, k, 6)
    root = ET.parse(out).getroot()
    assert root.attrib["width"].endswith("mm")
    assert any(g.attrib.get("id", "").startswith("engrave-1-hexagon-1") for g in root.iter("{http://www.w3.org/2000/svg}g"))
    assert any(g.attrib.get("id", "") == "key" or g.attrib.get("id", "").startswith("key-") for g in root.iter("{http://www.w3.org/2000/svg}g"))


@pytest.mark.parametrize("kerf", [0.0, 0.3])
def test_dxf_outlines_have_the_side_after_kerf(tmp_path: Path, capsys: pytest.CaptureFixture[str], kerf: float) -> None:
    ezdxf = pytest.importorskip("ezdxf")
    out = tmp_path / "blocks.dxf"
    code, _, err = _run(capsys, "templates", "--shapes", "hexagon:3,linkh:2,triangle_up", "--side", "25mm",
                             "--kerf", f"{kerf}mm", "--sheet", "150x100mm", "-o", str(out))
    assert code == 0, err
    doc = ezdxf.readfile(out)
    assert doc.units == ezdxf.units.MM
    msp = doc.modelspace()
    cuts = [e for e in msp.query("LWPOLYLINE") if e.dxf.layer == "CUT"]
    texts = [e for e in msp.query("TEXT") if e.dxf.layer == "ENGRAVE"]
    assert len(cuts) == 6 and len(texts) == 6
    assert sorted(t.dxf.text for t in texts) == ["hexagon 1", "hexagon 2", "hexagon 3", "linkh 1", "linkh 2",
                                                   "triangle_up 1"]
    areas = []
    for e in cuts:
        assert e.closed
        poly = np.array(list(e.get_points("xy")), dtype=float)
        n_cells = 1 if len(poly) == 3 else 6
        _check_piece(poly, 25.0, kerf, n_cells)
        areas.append(n_cells)
    assert sorted(areas) == [1, 6, 6, 6, 6, 6]
    assert {e.dxf.layer for e in msp} <= {"CUT", "ENGRAVE", "SHEET", "KEY"}


def test_pdf_has_a_page_per_sheet_and_a_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "blocks.pdf"
    code, stdout, err = _run(capsys, "templates", "--shapes", "all", "--count", "3", "--side", "40mm",
                             "--sheet", "300x200mm", "-o", str(out))
    assert code == 0, err
    n_sheets = int(re.search(r"on (\d+) sheets?", stdout).group(1))
    data = out.read_bytes()
    assert data.startswith(b"%PDF")
    assert len(re.findall(rb"/Type\s*/Page\b", data)) == n_sheets + 1


# ---------------------------------------------------------------------------------------- nesting


def _seg_dist(a: np.ndarray, b: np.ndarray) -> float:
    """Least distance between the boundaries of closed polygons ``a`` and ``b`` (0 when they cross)."""
    sa = np.stack([a, np.roll(a, -1, axis=0)], axis=1)
    sb = np.stack([b, np.roll(b, -1, axis=0)], axis=1)

    def cross(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0])

    p1, p2 = sa[:, None, 0], sa[:, None, 1]
    q1, q2 = sb[None, :, 0], sb[None, :, 1]
    d1, d2 = cross(q1, q2, p1), cross(q1, q2, p2)
    d3, d4 = cross(p1, p2, q1), cross(p1, p2, q2)
    if ((d1 * d2 < 0) & (d3 * d4 < 0)).any():
        return 0.0

    def point_seg(p: np.ndarray, s: np.ndarray) -> float:
        a0, a1 = s[:, 0], s[:, 1]
        ab = a1 - a0
        t = np.clip(((p[:, None] - a0[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0, 1)
        proj = a0[None] + t[..., None] * ab[None]
        return float(np.linalg.norm(p[:, None] - proj, axis=-1).min())

    return min(point_seg(a, sb), point_seg(b, sa))


def _inside(poly: np.ndarray, p: np.ndarray) -> bool:
    from matplotlib.path import Path as MplPath

    return bool(MplPath(poly).contains_point(p))


SHAPES = ["hexagon", "linkr", "linkl", "linkh", "triangle_up", "triangle_down"]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    picks=st.lists(st.tuples(st.sampled_from(SHAPES), st.integers(1, 6)), min_size=1, max_size=4,
                   unique_by=lambda t: t[0]),
    side=st.floats(5.0, 80.0),
    kerf_frac=st.floats(0.0, 0.19),
    sheet=st.tuples(st.floats(30.0, 700.0), st.floats(30.0, 700.0)),
    margin=st.floats(0.0, 10.0),
    spacing=st.floats(0.0, 5.0),
)
def test_nesting_never_overlaps_and_stays_on_the_sheet(picks, side, kerf_frac, sheet, margin, spacing) -> None:
    requests = [(outline(catalogue(n), side, kerf_frac * side), c) for n, c in picks]
    room = (sheet[0] - 2 * margin, sheet[1] - 2 * margin)
    try:
        result = nest(requests, sheet, margin=margin, spacing=spacing)
    except ValueError as exc:
        assert "cannot hold" in str(exc)
        # some piece really fits no rotation tried
        assert any(best_rotation(o, room) is None for o, _ in requests) or min(room) <= 0
        return
    assert len(result.pieces) == sum(c for _, c in picks)
    assert result.counts() == {n: c for n, c in picks}
    for p in result.pieces:
        pts = np.concatenate(p.cut)
        assert pts[:, 0].min() >= margin - 1e-6 and pts[:, 0].max() <= sheet[0] - margin + 1e-6
        assert pts[:, 1].min() >= margin - 1e-6 and pts[:, 1].max() <= sheet[1] - margin + 1e-6
        # turning and moving keep the piece's size, and the label is inside it
        assert _area(p.nominal[0]) == pytest.approx(_area(result.outlines[p.name].nominal[0]), rel=1e-9)
        assert _inside(p.nominal[0], np.array(p.label_at))
    for s in range(result.n_sheets):
        on = result.on_sheet(s)
        assert on, "no empty sheet"
        for i in range(len(on)):
            for j in range(i + 1, len(on)):
                a, b = on[i].cut[0], on[j].cut[0]
                assert _seg_dist(a, b) >= spacing - 1e-6
                # neither contains the other (a point well inside each piece: its label's)
                assert not _inside(a, np.array(on[j].label_at)) and not _inside(b, np.array(on[i].label_at))


def test_sheet_too_small_for_one_block() -> None:
    with pytest.raises(ValueError, match="cannot hold one hexagon"):
        nest([(outline(catalogue("hexagon"), 40.0), 1)], (70.0, 70.0), margin=5.0)
    # just large enough turned: a hexagon of side 40 is 80 x 69.3 mm
    got = nest([(outline(catalogue("hexagon"), 40.0), 1)], (71.0, 82.0), margin=0.5)
    assert got.n_sheets == 1 and got.pieces[0].rotation in (30.0, 90.0, 150.0)


# ---------------------------------------------------------------------------------------- sheets


def _corner(cells: np.ndarray, side: float, origin: np.ndarray) -> tuple[float, float]:
    v = (lattice.cell_vertices(cells).reshape(-1, 2) - origin) * side
    low = v[np.isclose(v[:, 1], v[:, 1].min())]
    c = low[np.argmin(low[:, 0])]
    return float(c[0]), float(c[1])


def _gap_origin(spec) -> np.ndarray:
    """O by hand: the top corner of ground 0 on ground 1's side."""
    v0 = lattice.cell_vertices(np.array(spec.grounds[0])).reshape(-1, 2)
    v1 = lattice.cell_vertices(np.array(spec.grounds[1])).reshape(-1, 2)
    top = v0[np.isclose(v0[:, 1], v0[:, 1].max())]
    x = top[:, 0].max() if v1[:, 0].mean() > v0[:, 0].mean() else top[:, 0].min()
    return np.array([x, top[0, 1]])


def _mixed_episode() -> EpisodeRecorder:
    setup = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    rec = EpisodeRecorder(setup)
    rec.place(0, catalogue("linkh"), (8, 0)).stay(1).place(1, catalogue("hexagon"), (7, 0))
    rec.release(0).place(0, catalogue("linkh"), (5, 0))
    return rec


@pytest.mark.parametrize("side", ["40mm", "2.5cm"])
def test_sheet_has_one_panel_per_placement_with_the_cells_coordinates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], side: str
) -> None:
    from drystone.sim import write_episode

    ep_path = tmp_path / "mixed.json"
    write_episode(_mixed_episode().spec(title="mixed"), ep_path)
    out = tmp_path / "build.svg"
    code, stdout, err = _run(capsys, "sheet", str(ep_path), "--side", side, "--block-mass", "50g", "-o", str(out))
    assert code == 0, err
    assert "3 steps" in stdout
    text = out.read_text()
    panels = sorted(set(re.findall(r'id="panel-(\d+)"', text)), key=int)
    spec = load_episode(ep_path)
    placements = [a for a in spec.actions if a.kind.value == "place"]
    assert panels == [str(k) for k in range(1, len(placements) + 1)]
    s = parse_length(side)
    origin = _gap_origin(spec)
    root = ET.parse(out).getroot()
    lines = {g.attrib["id"]: "".join(g.itertext()) for g in root.iter("{http://www.w3.org/2000/svg}g")
             if g.attrib.get("id", "").startswith("panel-") and "-c" in g.attrib["id"]}
    for k, a in enumerate(placements, start=1):
        cells = a.placement.cells
        cx, cy = _corner(cells, s, origin)
        got = [float(v) for v in re.findall(r"-?\d+\.\d", lines[f"panel-{k}-corner"])]
        assert got == pytest.approx([round(cx, 1), round(cy, 1)], abs=0.051)
        centre = (lattice.cell_centroids(cells).mean(axis=0) - origin) * s
        got = [float(v) for v in re.findall(r"-?\d+\.\d", lines[f"panel-{k}-centre"])]
        assert got == pytest.approx([round(float(centre[0]), 1), round(float(centre[1]), 1)], abs=0.051)


def test_assembly_plan_holds_releases_and_let_go() -> None:
    plan = assembly_plan(replay(_mixed_episode().spec()), 40.0)
    assert [s.step for s in plan.steps] == [1, 3, 5]  # stay and release steps have no panel
    assert [(s.hand, s.block, s.shape) for s in plan.steps] == [(0, 0, "linkh"), (1, 1, "hexagon"), (0, 2, "linkh")]
    first, second, third = plan.steps
    assert [(h.hand, h.block, h.until) for h in first.holds] == [(0, 0, 3)]
    assert [(h.hand, h.block, h.until) for h in second.holds] == [(0, 0, 3), (1, 1, 3)]
    assert third.released_before == ((0, 0),)  # the release step is listed before panel 3
    assert third.success and plan.outcome == "success"
    assert {(h.hand, h.block) for h in third.holds} == {(0, 2), (1, 1)}
    assert plan.bill == {"linkh": 2, "hexagon": 1}
    assert plan.origin == (6.0, 0.0)  # ground (5, 0, 1)'s top right corner, facing ground 1
    # "could let go now" is the structure's verdict without that hand
    rep = replay(_mixed_episode().spec())
    for step in plan.steps[:2]:
        s = rep.frames[step.step].structure
        assert [h.may_let_go for h in step.holds] == [s.release(h.hand).is_stable() for h in step.holds]
    assert [h.may_let_go for h in first.holds] == [False]  # the linkh alone would topple


@pytest.mark.parametrize("density", [1.0, 2.5])
def test_forces_in_newtons_for_a_block_held_in_the_air(density: float) -> None:
    setup = Structure.empty(15, 10, Physics(density=density)).add_ground([(1, 0, 1)])
    rec = EpisodeRecorder(setup).place(0, catalogue("hexagon"), (7, 4))  # touches nothing
    plan = assembly_plan(replay(rec.spec()), 40.0, block_mass=0.05)
    (force,) = plan.steps[0].forces
    assert force.newtons == pytest.approx((0.0, 0.05 * G), abs=1e-9)  # the hand carries its weight
    assert force.block_weights == pytest.approx((0.0, 1.0), abs=1e-12)
    assert force.units == pytest.approx((0.0, 6 * density), abs=1e-9)
    plan_cell = assembly_plan(replay(rec.spec()), 40.0, cell_mass=0.05 / 6)
    assert plan_cell.steps[0].forces[0].newtons == pytest.approx(force.newtons)
    assert newtons_per_unit(0.01, 2.0) == pytest.approx(0.01 * G / 2.0)
    with pytest.raises(ValueError, match="not both"):
        assembly_plan(replay(rec.spec()), 40.0, block_mass=0.05, cell_mass=0.01)


def test_block_mass_needs_blocks_of_one_size() -> None:
    setup = Structure.empty(15, 10).add_ground([(1, 0, 1)])
    rec = EpisodeRecorder(setup).place(0, catalogue("hexagon"), (7, 4)).place(1, catalogue("triangle_up"), (2, 5))
    with pytest.raises(ValueError, match="cell-mass"):
        assembly_plan(replay(rec.spec()), 40.0, block_mass=0.05)
    assert assembly_plan(replay(rec.spec()), 40.0, cell_mass=0.008).outcome == "incomplete"


def test_sheet_pdf_and_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pdf, png = tmp_path / "build.pdf", tmp_path / "page.png"
    code, stdout, err = _run(capsys, "sheet", str(ARCH), "-o", str(pdf))
    assert code == 0, err
    pages = int(re.search(r"\((\d+) A4 pages\)", stdout).group(1))
    assert pages == 1 + 2  # the cover, then 3 panels at 2 a page
    assert len(re.findall(rb"/Type\s*/Page\b", pdf.read_bytes())) == pages
    code, _, err = _run(capsys, "sheet", str(ARCH), "-o", str(png), "--page", "2", "--dpi", "40")
    assert code == 0, err
    from PIL import Image

    with Image.open(png) as im:
        assert im.size[0] == pytest.approx(210 / 25.4 * 40, abs=1)
        assert im.size[1] == pytest.approx(297 / 25.4 * 40, abs=1)


# ---------------------------------------------------------------------------------------- bad input


def _structure_file(tmp_path: Path) -> str:
    p = tmp_path / "in" / "structure.json"
    p.parent.mkdir()
    p.write_text(json.dumps({"format": "drystone.structure/1", "grid": [5, 5], "grounds": [], "blocks": []}))
    return str(p)


def _failing_episode(tmp_path: Path) -> str:
    return str(ROOT / "examples" / "episodes" / "cantilever-fails.json")


BAD_TEMPLATES = [
    ["--shapes", "hexagon,pentagon", "--side", "40mm"],
    ["--side=-40mm"],
    ["--side", "0mm"],
    ["--side", "40"],
    ["--side", "40 parsecs"],
    ["--side", "40mm", "--kerf", "0.15"],
    ["--side", "40mm", "--kerf=-1mm"],
    ["--side", "40mm", "--kerf", "9mm"],
    ["--side", "40mm", "--sheet", "60x60mm"],
    ["--side", "40mm", "--sheet", "600x400"],
    ["--side", "40mm", "--shapes", "hexagon:0"],
    ["--side", "40mm", "--shapes", "hexagon:many"],
    ["--side", "40mm", "--count", "0"],
    ["--side", "40mm", "--custom", "bow=[[0,0,0],[1,0,0]]", "--shapes", "bow"],
    ["--side", "40mm", "--custom", "bow=[[0,0", "--shapes", "bow"],
    ["--side", "40mm", "--shapes", "wide_ground_3"],
]


@pytest.mark.parametrize("args", BAD_TEMPLATES, ids=lambda a: " ".join(a))
@pytest.mark.parametrize("suffix", ["svg", "dxf"])
def test_bad_templates_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], suffix: str) -> None:
    out = tmp_path / "out" / f"blocks.{suffix}"
    code, stdout, err = _run(capsys, "templates", *args, "-o", str(out))
    assert code == 2
    assert err.startswith("drystone templates: ") and err.count("\n") == 1, err
    assert stdout == ""
    assert not out.parent.exists() or not any(out.parent.iterdir())


def test_bad_templates_suffix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "blocks.png"
    code, _, err = _run(capsys, "templates", "--side", "40mm", "-o", str(out))
    assert code == 2 and err.count("\n") == 1 and ".svg" in err
    assert list(tmp_path.iterdir()) == []


BAD_SHEETS = [
    (lambda tmp: [str(ARCH), "--side=-4cm"]),
    (lambda tmp: [str(ARCH), "--side", "40"]),
    (lambda tmp: [str(ARCH), "--block-mass", "50"]),
    (lambda tmp: [str(ARCH), "--block-mass", "2 stone"]),
    (lambda tmp: [str(ARCH), "--block-mass", "0g"]),
    (lambda tmp: [str(ARCH), "--block-mass", "5g", "--cell-mass", "1g"]),
    (lambda tmp: [str(tmp / "missing.json")]),
    (lambda tmp: [_structure_file(tmp)]),
    (lambda tmp: [_failing_episode(tmp)]),
]


@pytest.mark.parametrize("make", BAD_SHEETS)
@pytest.mark.parametrize("suffix", ["pdf", "svg"])
def test_bad_sheet_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], make, suffix: str) -> None:
    out = tmp_path / "out" / f"build.{suffix}"
    code, stdout, err = _run(capsys, "sheet", *make(tmp_path), "-o", str(out))
    assert code == 2
    assert err.startswith("drystone sheet: ") and err.count("\n") == 1, err
    assert stdout == ""
    assert not out.parent.exists() or not any(out.parent.iterdir())


def test_bad_sheet_page_and_suffix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for args in (["-o", str(tmp_path / "p.png"), "--page", "7"], ["-o", str(tmp_path / "b.pdf"), "--page", "2"],
                 ["-o", str(tmp_path / "b.gif")]):
        code, _, err = _run(capsys, "sheet", str(ARCH), *args)
        assert code == 2 and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_help_states_the_kerf_convention_and_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    for command, words in (("templates", ["kerf/2", "OUTWARDS", "Exit status", ".dxf"]),
                           ("sheet", ["newtons", "density", "Exit status", "from O"])):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for w in words:
            assert w in text, (command, w)
