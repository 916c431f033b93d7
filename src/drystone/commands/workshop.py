"""``drystone templates`` and ``drystone sheet``: from a plan to real blocks (docs/workshop.md).

``templates`` draws cutting templates of block shapes at a real side length (SVG, PDF, DXF);
``sheet`` turns an episode into a step-by-step assembly sheet (PDF, SVG, PNG).  The geometry is in
:mod:`drystone.render.workshop`, the files in :mod:`drystone.render.workshop_files`.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from drystone.commands.check import read_json
from drystone.commands.outputs import prepare_output

TEMPLATES_HELP = """\
Cutting templates for real blocks (thesis appendix A.1: laser-cut wooden blocks): every requested
shape at a real side length, its outline kerf-compensated, nested on sheets of the given size and
labelled with its name and copy number; plus a key: one block per shape at real size with its side
ids marked, for building by hand.

Shapes (--shapes): a comma-separated list of NAME or NAME:COUNT (COUNT copies; without one, --count
copies).  NAME is a catalogue block (hexagon, linkr, linkl, linkh, triangle_up, triangle_down,
ground_triangle), "all" (every catalogue block), or a name given with --custom NAME=CELLS, CELLS being
a JSON list of [x, y, r] triangles (edge-connected, as in a structure file).  linkr, linkl and linkh are
one piece turned or flipped, as are the two triangles; the templates still cut and label what you ask.

Lengths take a unit: mm, cm, m or in (--side 40mm, --kerf 0.15mm, --sheet 600x400mm or 60cmx40cm).

Kerf convention: the laser removes a strip --kerf wide centred on its path, so the cut path is the
nominal outline offset OUTWARDS by kerf/2 (mitred corners): the cut piece has the nominal size, every
side --side long (or a multiple).  --kerf 0 cuts on the nominal outline.

Nesting: each piece is turned by a multiple of 15 degrees to its smallest bounding box, pieces go in
rows, tallest first, on as many sheets as needed; cut paths stay --spacing apart (bounding boxes) and
--margin inside the sheet edge.  Pieces do not interlock (it is not a no-fit-polygon nester).

OUT's suffix chooses the format:

  .svg  one drawing at real size (width/height in mm): the sheets side by side, 20 mm apart, then the
        key.  Cut paths red (#ff0000) hairlines, labels blue (#0000ff, text as paths, to engrave),
        sheet borders grey dashed and the key green (neither to cut).
  .pdf  one page per sheet (the page is the sheet), then a page with the key.
  .dxf  (needs ezdxf: pip install 'drystone[workshop]') R2010, units mm, the same layout as SVG:
        closed polylines on layer CUT, labels as TEXT on ENGRAVE, sheet borders on SHEET, the key on KEY.

  drystone templates --shapes hexagon,linkr,linkl,linkh --side 40mm --kerf 0.15mm -o blocks.svg
  drystone templates --shapes hexagon:4,linkr:6 --side 40mm --sheet 300x200mm -o blocks.dxf

Exit status: 0 when the file was written; 2 with a one-line message for bad input (an unknown shape,
a bad or missing unit, a side or kerf out of range, a sheet too small for one block, an output that
cannot be written) -- and then no file is written.
"""

SHEET_HELP = """\
A step-by-step assembly sheet of an episode (e.g. a plan: drystone plan --gap 10 -o plan.json), for
building it by hand with real blocks (drystone templates cuts them).

The cover lists the bill of materials (blocks per shape, and the templates command that cuts them),
the conventions, the grounds' positions and the finished structure.  Then one panel per placement, in
real units: the structure so far (drawn to a stated scale, axes in mm), the block to place (filled in
its hand's colour, numbered B1, B2, ... in placement order) and where: its corner (its lowest vertex,
the leftmost of the lowest) and its centre (where a hand holds it) in mm from O, the top corner of
ground 0 facing ground 1 (the edge of the gap), x to the right, y up.  Which hand (hand A = robot 0,
hand B = robot 1, ...) holds which block, until which step, whether it could let go already (the
structure stands without it), and the force it applies to the block at its centre.

Forces: the simulator's unit of force is the weight of one triangle at density 1 (g = 1; a block of n
triangles weighs density x n units, docs/physics.md).  With --block-mass M (the mass of one block: all
blocks of the episode must then have the same number of triangles, as hexagons and links do) or
--cell-mass M (the mass of one triangle) a unit is M_triangle x 9.80665 / density newtons, and forces
are given in N (and as the weight of so many grams); without a mass, in W, the weight of the block
held.  They are the simulator's equilibrium with the least total force (contacts and hands together),
one of many: a hand often carries a block's whole weight where less would do.  Masses take a unit:
mg, g, kg.

OUT's suffix chooses the format: .pdf (A4 pages: the cover, then 2 panels a page), .svg (the same as
one long A4-wide page, text kept as text), .png (one page of the PDF, --page, at --dpi: a preview).

  drystone plan --gap 10 -o plan.json
  drystone sheet plan.json --side 40mm --block-mass 50g -o build.pdf

Exit status: 0 when the sheet was written (an incomplete episode is drawn, with a note); 2 with a
one-line message for bad input (not an episode, an episode that fails, a bad side, mass or unit, an
output that cannot be written) -- and then no file is written; 1 when the LP solver fails.
"""


def _fail(command: str, msg: str) -> int:
    print(f"drystone {command}: {msg}", file=sys.stderr)
    return 2


def _requests(args: argparse.Namespace) -> list[tuple[Any, int]]:
    """``(Shape, count)`` pairs of ``--shapes``/``--custom``/``--count``; ``ValueError`` names the problem."""
    from drystone.sim.shapes import BLOCK_NAMES, ShapeError, catalogue, make_shape

    if args.count < 1:
        raise ValueError(f"--count {args.count}: must be >= 1")
    custom: dict[str, Any] = {}
    for spec in args.custom or []:
        name, eq, cells = spec.partition("=")
        name = name.strip()
        if not eq or not name or ":" in name or "," in name:
            raise ValueError(f"--custom {spec!r}: write NAME=[[x, y, r], ...]")
        try:
            custom[name] = make_shape(json.loads(cells), name=name)
        except json.JSONDecodeError as exc:
            raise ValueError(f"--custom {name}: the cells are not valid JSON ({exc.msg})") from None
        except ShapeError as exc:
            raise ValueError(f"--custom {name}: {exc}") from None
    counts: dict[str, int] = {}
    shapes: dict[str, Any] = {}
    for entry in [e.strip() for e in args.shapes.split(",")]:
        if not entry:
            raise ValueError(f"--shapes {args.shapes!r}: an empty name (write NAME or NAME:COUNT, comma-separated)")
        name, colon, count_text = entry.partition(":")
        count = args.count
        if colon:
            try:
                count = int(count_text)
            except ValueError:
                raise ValueError(f"--shapes: {entry!r}: the count must be a whole number") from None
            if count < 1:
                raise ValueError(f"--shapes: {entry!r}: the count must be >= 1")
        names = list(BLOCK_NAMES) if name == "all" else [name]
        for n in names:
            if n not in shapes:
                if n in custom:
                    shapes[n] = custom[n]
                else:
                    try:
                        shapes[n] = catalogue(n)
                    except ShapeError as exc:
                        raise ValueError(f"--shapes: {exc} (or define it with --custom {n}=CELLS)") from None
            counts[n] = counts.get(n, 0) + count
    return [(shapes[n], counts[n]) for n in shapes]


def cmd_templates(args: argparse.Namespace) -> int:
    """``drystone templates``: write cutting templates; the exit status (see :data:`TEMPLATES_HELP`)."""
    from drystone.render.workshop import fmt_mm, nest, outline, parse_length, parse_sheet
    from drystone.render.workshop_files import TEMPLATE_FORMATS, MissingDependency, format_of, save_templates
    from drystone.sim.shapes import ShapeError

    def fail(msg: str) -> int:
        return _fail("templates", msg)

    out = args.output
    try:
        fmt = format_of(out, TEMPLATE_FORMATS)
        side = parse_length(args.side, "--side")
        kerf = parse_length(args.kerf, "--kerf", allow_zero=True)
        sheet = parse_sheet(args.sheet, "--sheet")
        margin = parse_length(args.margin, "--margin", allow_zero=True)
        spacing = parse_length(args.spacing, "--spacing", allow_zero=True)
        requests = _requests(args)
    except ValueError as exc:
        return fail(str(exc))
    if fmt == "dxf":
        try:
            import ezdxf  # noqa: F401
        except ImportError:
            return fail("writing DXF needs ezdxf: pip install 'drystone[workshop]' (or write .svg or .pdf)")
    try:
        outlines = [(outline(shape, side, kerf), count) for shape, count in requests]
        nesting = nest(outlines, sheet, margin=margin, spacing=spacing)
    except ShapeError as exc:
        return fail(f"--shapes: {exc}")
    except ValueError as exc:
        return fail(f"--kerf {args.kerf}: {exc}" if "kerf" in str(exc) else str(exc))
    problem = prepare_output(out)
    if problem:
        return fail(f"-o {out}: {problem}")
    try:
        path = save_templates(out, nesting, key=not args.no_key)
    except MissingDependency as exc:
        return fail(str(exc))
    except OSError as exc:
        return fail(f"{out}: {exc.strerror or exc}")
    counts = ", ".join(f"{name} x{n}" for name, n in nesting.counts().items())
    sheets = f"{nesting.n_sheets} sheet{'s' if nesting.n_sheets > 1 else ''}"
    key = "" if args.no_key else f"; key: {len(nesting.outlines)} shapes with side ids"
    print(
        f"wrote {path}: {len(nesting.pieces)} pieces ({counts}) on {sheets} of "
        f"{fmt_mm(sheet[0])}x{fmt_mm(sheet[1])} mm; side {fmt_mm(side)} mm, kerf {fmt_mm(kerf)} mm "
        + (f"(cut path {fmt_mm(kerf / 2)} mm outside the outline)" if kerf else "(cut on the outline)")
        + key
    )
    return 0


def cmd_sheet(args: argparse.Namespace) -> int:
    """``drystone sheet EPISODE -o OUT``: write an assembly sheet; the exit status (see :data:`SHEET_HELP`)."""
    from drystone.game.replay import replay
    from drystone.render.workshop import assembly_plan, fmt_mm, parse_length, parse_mass
    from drystone.render.workshop_files import SHEET_FORMATS, format_of, save_sheet, sheet_page_count
    from drystone.sim.episode import EPISODE_FORMAT, EpisodeFileError
    from drystone.sim.episode_file import parse_episode

    def fail(msg: str) -> int:
        return _fail("sheet", msg)

    name, out = args.episode, args.output
    try:
        fmt = format_of(out, SHEET_FORMATS)
        side = parse_length(args.side, "--side")
        block_mass = parse_mass(args.block_mass, "--block-mass") if args.block_mass is not None else None
        cell_mass = parse_mass(args.cell_mass, "--cell-mass") if args.cell_mass is not None else None
    except ValueError as exc:
        return fail(str(exc))
    if block_mass is not None and cell_mass is not None:
        return fail("give --block-mass or --cell-mass, not both")
    if fmt != "png" and (args.page is not None or args.dpi is not None):
        return fail("--page and --dpi go with a .png output (one page as a picture)")
    try:
        data = read_json(name)
    except ValueError as exc:
        return fail(str(exc))
    fmt_key = data.get("format") if isinstance(data, dict) else None
    if fmt_key != EPISODE_FORMAT:
        return fail(f"{name}: 'format' must be {EPISODE_FORMAT!r} (an episode, e.g. from drystone plan), "
                    f"got {json.dumps(fmt_key)}")
    try:
        episode = parse_episode(data)
    except EpisodeFileError as exc:
        return fail(f"{name}: {exc}")
    if args.title:
        episode = episode.with_meta(title=args.title)
    try:
        rep = replay(episode, strict=False)
        if rep.outcome.value == "failure":
            return fail(f"{name}: {rep.message}: only an episode that does not fail can be built")
        plan = assembly_plan(rep, side, block_mass=block_mass, cell_mass=cell_mass)
    except ValueError as exc:
        return fail(f"{name}: {exc}")
    except RuntimeError as exc:  # the LP solver failed: not the file's fault
        print(f"drystone sheet: {name}: {exc}", file=sys.stderr)
        return 1
    if not plan.steps:
        return fail(f"{name}: the episode places no block")
    page, dpi = args.page if args.page is not None else 1, args.dpi if args.dpi is not None else 100.0
    pages = sheet_page_count(plan)
    if fmt == "png" and not 1 <= page <= pages:
        return fail(f"--page {page}: the sheet has pages 1..{pages}")
    if fmt == "png" and not 20 <= dpi <= 600:
        return fail(f"--dpi {dpi:g}: must be in 20..600")
    problem = prepare_output(out)
    if problem:
        return fail(f"-o {out}: {problem}")
    try:
        path = save_sheet(out, plan, page=page, dpi=dpi)
    except OSError as exc:
        return fail(f"{out}: {exc.strerror or exc}")
    bill = ", ".join(f"{n} x{k}" for n, k in plan.bill.items())
    where = {"pdf": f"{pages} A4 pages", "svg": "one long page", "png": f"page {page} of {pages}"}[fmt]
    mass = ""
    if block_mass is not None:
        mass = f", {block_mass * 1000:g} g per block"
    elif cell_mass is not None:
        mass = f", {cell_mass * 1000:g} g per triangle"
    print(f"wrote {path}: {len(plan.steps)} steps ({where}), {plan.outcome}; blocks: {bill}; "
          f"side {fmt_mm(side)} mm{mass}")
    return 0


def add_commands(subparsers: Any) -> None:
    """Register ``templates`` and ``sheet`` on the ``drystone`` parser's subcommands."""
    t = subparsers.add_parser(
        "templates", help="cutting templates of blocks at a real size (SVG, PDF, DXF)",
        description=TEMPLATES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    t.add_argument("--shapes", default="hexagon,linkr,linkl,linkh", metavar="LIST",
                   help="NAME or NAME:COUNT, comma-separated; 'all' = every catalogue block "
                        "(default: hexagon,linkr,linkl,linkh)")
    t.add_argument("--custom", action="append", metavar="NAME=CELLS",
                   help="a custom shape: NAME=[[x, y, r], ...] (repeatable); use NAME in --shapes")
    t.add_argument("--side", required=True, metavar="LENGTH", help="side length of a triangle, e.g. 40mm")
    t.add_argument("--kerf", default="0mm", metavar="LENGTH",
                   help="width of the laser's cut; the cut path is kerf/2 outside the outline (default 0mm)")
    t.add_argument("--count", type=int, default=1, metavar="N", help="copies of each shape without :COUNT (default 1)")
    t.add_argument("--sheet", default="600x400mm", metavar="WxH", help="sheet size (default 600x400mm)")
    t.add_argument("--margin", default="5mm", metavar="LENGTH", help="room left at the sheet's edges (default 5mm)")
    t.add_argument("--spacing", default="2mm", metavar="LENGTH", help="room between two pieces (default 2mm)")
    t.add_argument("--no-key", action="store_true", help="leave out the key (one block per shape with side ids)")
    t.add_argument("-o", "--output", required=True, metavar="OUT", help="output file: .svg, .pdf or .dxf")
    t.set_defaults(func=cmd_templates)

    s = subparsers.add_parser(
        "sheet", help="a step-by-step assembly sheet of an episode in real units (PDF, SVG, PNG)",
        description=SHEET_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("episode", metavar="EPISODE", help="a drystone.episode/1 file (e.g. from drystone plan)")
    s.add_argument("-o", "--output", required=True, metavar="OUT", help="output file: .pdf, .svg or .png (one page)")
    s.add_argument("--side", default="40mm", metavar="LENGTH", help="side length of a triangle (default 40mm)")
    s.add_argument("--block-mass", metavar="MASS", help="mass of one block, e.g. 50g (forces in newtons)")
    s.add_argument("--cell-mass", metavar="MASS", help="mass of one triangle, e.g. 8g (blocks of mixed sizes)")
    s.add_argument("--title", help="the sheet's title (default: the episode's)")
    s.add_argument("--page", type=int, metavar="N", help=".png only: the page to draw (default 1, the cover)")
    s.add_argument("--dpi", type=float, metavar="DPI", help=".png only: resolution (default 100)")
    s.set_defaults(func=cmd_sheet)


__all__ = ["SHEET_HELP", "TEMPLATES_HELP", "add_commands", "cmd_sheet", "cmd_templates"]
