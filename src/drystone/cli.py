"""The ``drystone`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any, TextIO

CHECK_HELP = """\
Check structure files: collision, bounds, static stability (the equilibrium LP) and connection.

File format (drystone.structure/1, JSON):

  {"format": "drystone.structure/1",
   "grid": [W, H],
   "physics": {"friction": 0.5, "kernel": 0.2, "density": 1.0, "robots": 2,
               "robot_max_force": 1000.0, "robot_max_torque": 0.0},   (every key optional)
   "grounds": [{"cells": [[x, y, r], ...]}, ...],                      (order = region id)
   "blocks":  [{"shape": "hexagon", "cells": [[x, y, r], ...], "held_by": 0}, ...]}

  A cell is [x, y, r]: r = 0 an up triangle, r = 1 a down triangle hanging below lattice line y;
  the grid holds 0 <= x < W, 0 <= y < H.  Blocks are listed in placement order.  "shape" is one of
  hexagon, linkr, linkl, linkh, triangle_up, triangle_down (the cells must be that shape, translated,
  in any order) or absent for a custom block (any edge-connected set of cells).  A ground is any
  non-empty set of cells.  "held_by" is a robot index below "robots"; each robot holds at most one
  block.  A block may carry its own "friction".  "robot_max_force" is one number (the bound on |Fx|
  and |Fy|) or a pair [Fx_max, Fy_max]; "robot_max_torque" bounds |M|.

Verdict (--json prints one object per file; several files give JSON Lines with a "file" key):

  {"collision": bool, "out_of_bounds": bool,
   "stable": bool | null,      (LP feasible with the holds in the file; null on collision/out of bounds)
   "connected": bool | null,   (all grounds joined through blocks; corner contact counts)
   "robots": [{"robot": n, "block": i, "force": [fx, fy], "torque": m}, ...],
   "failure_points": [{"block": i, "point": [x, y], "kind": "tension|friction|robot_force|robot_torque|unsupported",
                       "amount": a}, ...]}   (soft LP, only for an unstable structure)

Exit status: 0 when every file is well-formed (an unstable or colliding structure is a verdict,
not an error); 2 when a file is malformed (bad JSON, unknown shape, cells that do not match the
shape, a robot index out of range, two blocks held by one robot, ...), with a one-line message; with
several files a malformed one gets {"file": ..., "error": "..."} and the others are still checked;
1 when the LP solver fails.
"""


def _human(name: str, v: dict[str, Any], out: TextIO) -> None:
    if v["collision"] or v["out_of_bounds"]:
        what = " and ".join(
            w for w, flag in (("collision", v["collision"]), ("out of bounds", v["out_of_bounds"])) if flag
        )
        out.write(f"{name}: invalid placement ({what}); stability not checked\n")
        return
    if v.get("error"):
        out.write(f"{name}: {v['error']}\n")
        return
    state = "stable" if v["stable"] else "UNSTABLE"
    conn = "connected" if v["connected"] else "not connected"
    out.write(f"{name}: {state}, {conn}\n")
    for r in v["robots"]:
        if r["force"] is None:
            out.write(f"  robot {r['robot']} holds block {r['block']}\n")
        else:
            fx, fy = r["force"]
            out.write(
                f"  robot {r['robot']} holds block {r['block']}: force ({fx:.3f}, {fy:.3f}), "
                f"torque {r['torque']:.3f}\n"
            )
    for f in v["failure_points"]:
        x, y = f["point"]
        out.write(f"  failure: block {f['block']} {f['kind']} at ({x:.3f}, {y:.3f}), {f['amount']:.3f}\n")


def _cmd_check(args: argparse.Namespace) -> int:
    from drystone.sim.fileio import StructureFileError, loads_structure, verdict

    several = len(args.files) > 1
    status = 0
    for name in args.files:
        try:
            with open(name, encoding="utf-8") as fh:
                text = fh.read()
            spec = loads_structure(text)
        except (OSError, UnicodeDecodeError, StructureFileError) as exc:
            msg = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            status = 2
            if args.json and several:
                print(json.dumps({"file": name, "error": msg}))
            else:
                print(f"drystone check: {name}: {msg}", file=sys.stderr)
            continue
        v = verdict(spec)
        if "error" in v:
            status = max(status, 1)
        if args.json:
            if several:
                v = {"file": name, **v}
            print(json.dumps(v))
        else:
            _human(name, v, sys.stdout)
    return status


RENDER_HELP = """\
Draw a structure file, or replay and animate an episode file (the thesis's pictures, §2.1 and §2.2.9).

FILE is a drystone.structure/1 or a drystone.episode/1 JSON file (told apart by its "format").
OUT's suffix chooses the output:

  .png, .svg   a picture: of the structure, or of one frame of the episode (--frame, default the last)
  .gif, .html  an animation of the episode, one frame per state (setup, then after every action); the
               HTML page embeds every frame and plays offline (play/pause, step, slider, arrow keys)

What is drawn: grounds dark grey; each block filled by the force acting on it relative to the
smallest robot force limit (plasma colour map: dark blue = no force, yellow = at or beyond what a robot
can hold); a dot in the robot's colour on each held block; the next placement of an episode outlined in
the acting robot's colour; failure points of an unstable structure as thick red arrows (soft LP).
--forces adds the contact forces (resultant per interface), the weights and the robots' forces, the
largest one drawn one side length long.  Each frame's LP is solved once.

Episode file format (drystone.episode/1, JSON):

  {"format": "drystone.episode/1",
   "setup": {"grid": [W, H], "physics": {...as in a structure file...},
             "grounds": [{"cells": [[x, y, r], ...]}, ...]},
   "actions": [{"robot": 0, "place": {"shape": "hexagon", "cells": [[x, y, r], ...]}, "hold": true},
               {"robot": 1, "stay": true},
               {"robot": 0, "release": true}],
   "meta": {"title": "...", "source": "...", "gap": 3, "outcome": "success"}}   (optional)

  "place": the robot lets go of its block (the structure must stand), places the new block (no
  collision, inside the grid) and holds it unless "hold" is false.  After every action, when the
  grounds are connected, all robots try to let go: if the structure stands the episode is a success and
  ends.  Steps are counted from 1; a failing step is drawn and ends the animation.

Exit status: 0 when the output was written (an unstable structure or a failing episode is drawn, not
an error); 2 with a one-line message for malformed input or options, or an output that cannot be
written; 1 when the LP solver fails.
"""


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels, such as 800x450, got {text!r}")
    return int(parts[0]), int(parts[1])


def _cmd_render(args: argparse.Namespace) -> int:
    from drystone.sim.episode import EPISODE_FORMAT, EpisodeFileError, parse_episode, replay
    from drystone.sim.fileio import FORMAT, StructureFileError, build, parse_structure

    def fail(msg: str) -> int:
        print(f"drystone render: {msg}", file=sys.stderr)
        return 2

    name, out = args.file, args.output
    suffix = out.rsplit(".", 1)[-1].lower() if "." in out else ""
    if suffix not in ("png", "svg", "gif", "html"):
        return fail(f"{out}: the output file must end in .png, .svg, .gif or .html")
    try:
        with open(name, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, UnicodeDecodeError) as exc:
        msg = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return fail(f"{name}: {msg}")
    except json.JSONDecodeError as exc:
        return fail(f"{name}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}")
    except RecursionError:
        return fail(f"{name}: not valid input: the JSON is nested too deeply")
    fmt = data.get("format") if isinstance(data, dict) else None
    try:
        if fmt == FORMAT:
            spec = parse_structure(data)
        elif fmt == EPISODE_FORMAT:
            episode = parse_episode(data)
        else:
            return fail(f"{name}: 'format' must be {FORMAT!r} or {EPISODE_FORMAT!r}, got {json.dumps(fmt)}")
    except (StructureFileError, EpisodeFileError) as exc:
        return fail(f"{name}: {exc}")

    from drystone.render import RenderOptions, frame_picture, save_animation, structure_picture

    try:
        options = RenderOptions(
            size=args.size, dpi=args.dpi, grid=args.grid, colorbar=args.colorbar, forces=args.forces,
            robots=not args.no_robots, arms=args.arms, failures=not args.no_failures,
            caption=not args.no_caption, crop=args.crop,
        )
    except ValueError as exc:
        return fail(str(exc))
    try:
        if fmt == FORMAT:
            if suffix in ("gif", "html"):
                return fail(
                    f"{name} is a structure file: write a .png or .svg picture (animations need an episode)"
                )
            if args.frame is not None:
                return fail("--frame applies to episode files only")
            built = build(spec)
            if built.structure is not None:
                pic = structure_picture(built.structure, options, caption=args.title or "")
                s = built.structure
                state = "stable" if pic.scene.stable else "UNSTABLE"
                verdict_text = f"{state}, {'connected' if s.connected else 'not connected'}"
            else:
                pic, verdict_text = _misfit_picture(spec, options, args.title)
            path = pic.save(out)
            print(f"wrote {path} ({options.size[0]}x{options.size[1]} px): {verdict_text}")
            return 0
        if args.title:
            episode = episode.with_meta(title=args.title)
        rep = replay(episode, strict=False)
        summary = f"{len(rep.frames)} frames, {rep.outcome.value}"
        if rep.message:
            summary += f" ({rep.message})"
        if suffix in ("gif", "html"):
            path = save_animation(rep, out, options, fps=args.fps)
            print(f"wrote {path} ({options.size[0]}x{options.size[1]} px, {args.fps:g} fps): {summary}")
            return 0
        n = len(rep.frames)
        k = n - 1 if args.frame is None else args.frame
        if k < 0:
            k += n
        if not 0 <= k < n:
            return fail(
                f"--frame {args.frame}: the replay has frames 0..{n - 1} (negative counts from the end)"
            )
        nxt = episode.actions[k] if k + 1 < n else None
        path = frame_picture(rep.frames[k], options, next_action=nxt if options.robots else None).save(out)
        print(f"wrote {path} ({options.size[0]}x{options.size[1]} px): frame {k} of {summary}")
        return 0
    except ValueError as exc:
        return fail(str(exc))
    except OSError as exc:
        return fail(f"{out}: {exc.strerror or exc}")
    except RuntimeError as exc:  # the LP solver failed: not the file's fault
        print(f"drystone render: {name}: {exc}", file=sys.stderr)
        return 1


def _misfit_picture(spec: Any, options: Any, title: str | None) -> tuple[Any, str]:
    """A structure file whose blocks collide or leave the grid: the blocks before the first misfit,
    and every later block outlined in red."""
    from drystone.render import Intent, structure_picture
    from drystone.sim.structure import Element, PlacementError, Structure

    s = Structure.empty(spec.width, spec.height, spec.physics)
    for cells, fr in zip(spec.grounds, spec.ground_friction):
        s = s.add_ground(list(cells), friction=fr)
    misfits: list[Any] = []
    first = ""
    for i, b in enumerate(spec.blocks):
        if not misfits:
            try:
                s = s.place(b.shape, b.offset, friction=b.friction).structure
                continue
            except PlacementError as exc:
                why = "lies outside the grid" if exc.status.value == "out_of_bounds" else "collides"
                first = f"block {i} {why}"
        misfits.append(Intent(-1, Element.at(b.shape, b.offset)))
    caption = title or f"invalid placement: {first} (outlined in red, with any later block)"
    return structure_picture(s, options, intents=misfits, caption=caption), f"invalid placement: {first}"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``drystone`` command."""
    parser = argparse.ArgumentParser(
        prog="drystone", description="Robots that learn and plan mortar-free block structures."
    )
    from drystone import __version__

    parser.add_argument("--version", action="version", version=f"drystone {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser(
        "check", help="check structure files (stability, collision, connection)",
        description=CHECK_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    check.add_argument("files", nargs="+", metavar="FILE", help="drystone.structure/1 JSON files")
    check.add_argument("--json", action="store_true", help="print the verdict as JSON (JSON Lines for several files)")
    check.set_defaults(func=_cmd_check)
    render = sub.add_parser(
        "render", help="draw a structure, or animate an episode (PNG, SVG, GIF, HTML)",
        description=RENDER_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    render.add_argument("file", metavar="FILE", help="a drystone.structure/1 or drystone.episode/1 JSON file")
    render.add_argument("-o", "--output", metavar="OUT", required=True,
                        help="output file: .png or .svg (a picture), .gif or .html (an episode's animation)")
    render.add_argument("--size", type=_size, default=(800, 450), metavar="WxH",
                        help="picture size in pixels, respected exactly (default 800x450)")
    render.add_argument("--dpi", type=float, default=100.0,
                        help="dots per inch: the size of text and lines relative to the pixels (default 100)")
    render.add_argument("--forces", action="store_true",
                        help="draw the force arrows: contact resultants, weights, robot forces")
    render.add_argument("--grid", action="store_true", help="draw the isometric grid")
    render.add_argument("--colorbar", action="store_true",
                        help="draw the colour bar of the block load (force / robot limit)")
    render.add_argument("--crop", action="store_true",
                        help="show the structure's surroundings instead of the whole grid")
    render.add_argument("--arms", action="store_true", help="draw the robot arms")
    render.add_argument("--no-robots", action="store_true",
                        help="leave out the held-block dots and the outlines of intended placements")
    render.add_argument("--no-failures", action="store_true",
                        help="leave out the failure points of an unstable structure")
    render.add_argument("--no-caption", action="store_true", help="leave out the caption line")
    render.add_argument("--title", help="caption of a structure picture / title of an episode's HTML page")
    render.add_argument("--frame", type=int, metavar="N",
                        help="episode to .png/.svg: draw frame N (0 = setup, k = after step k; "
                             "negative counts from the end; default the last)")
    render.add_argument("--fps", type=float, default=2.0,
                        help="animation speed in frames per second (default 2)")
    render.set_defaults(func=_cmd_render)
    from drystone.plan.cli import add_commands as add_plan_commands

    add_plan_commands(sub)
    try:  # the learners need torch (extra "graph"/"learn"); without it the other commands still work
        from drystone.train.cli import add_commands as add_train_commands
    except ImportError:  # pragma: no cover - torch missing
        pass
    else:
        add_train_commands(sub)
    from drystone.scale.cli import add_commands as add_scale_commands

    add_scale_commands(sub)  # Ray is imported only when the command runs
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("drystone: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
