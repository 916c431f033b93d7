"""``drystone render``: draw a structure file, or replay and animate an episode file."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from drystone.commands.check import read_json
from drystone.commands.outputs import prepare_output
from drystone.commands.render_args import add_render_options, render_options_from

RENDER_HELP = """\
Draw a structure file, or replay and animate an episode file (the thesis's pictures, §2.1 and §2.2.9).

FILE is a drystone.structure/1 or a drystone.episode/1 JSON file (told apart by its "format").
OUT's suffix chooses the output:

  .png, .svg   a picture: of the structure, or of one frame of the episode (--frame, default the last)
  .gif, .html  an animation of the episode, one frame per state (setup, then after every action); the
               HTML page embeds every frame and plays offline (play/pause, step, slider, arrow keys)

What is drawn: grounds dark grey; each block filled by the force acting on it (plasma colour map: dark
blue = no force, yellow = the top of the load scale), with a colour bar that states the scale; a dot in
the robot's colour on each held block; the next placement of an episode outlined in the acting robot's
colour; failure points of an unstable structure as thick red arrows (soft LP).  The view is cropped to
the structure and the grounds near it (--no-crop: the whole grid).  --forces adds the contact forces
(resultant per interface), the weights and the robots' forces, the largest one drawn one side length
long, each with a dark edge and a white halo.  Each frame's LP is solved once.

The load scale (--load-scale): auto (default) puts the largest load in the picture -- in any frame of
an animation, so that colours compare across frames -- at the top of the colour map; robot is the
thesis's scale, the smallest robot force limit (yellow = at or beyond what a robot can hold; with the
default limit of 1000 every block of a bridge is the same dark blue); a NUMBER is that many weight
units.  An unstable structure has no forces (its blocks count at their weight): auto takes the largest
load of the standing frames, and a picture of an unstable structure alone uses the robot scale; a held
block whose robot cannot hold it is always yellow.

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


def cmd_render(args: argparse.Namespace) -> int:
    """``drystone render FILE -o OUT``: draw or animate a file; the exit status (see :data:`RENDER_HELP`)."""
    from drystone.game.replay import replay
    from drystone.sim.episode import EPISODE_FORMAT, EpisodeFileError
    from drystone.sim.episode_file import parse_episode
    from drystone.sim.fileio import FORMAT, StructureFileError, parse_structure

    def fail(msg: str) -> int:
        print(f"drystone render: {msg}", file=sys.stderr)
        return 2

    name, out = args.file, args.output
    suffix = out.rsplit(".", 1)[-1].lower() if "." in out else ""
    if suffix not in ("png", "svg", "gif", "html"):
        return fail(f"{out}: the output file must end in .png, .svg, .gif or .html")
    try:
        data = read_json(name)
    except ValueError as exc:
        return fail(str(exc))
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

    from drystone.render import frame_picture, save_animation, spec_picture

    try:
        options = render_options_from(args)
    except ValueError as exc:
        return fail(str(exc))
    problem = prepare_output(out)
    if problem:
        return fail(f"-o {out}: {problem}")
    try:
        if fmt == FORMAT:
            if suffix in ("gif", "html"):
                return fail(
                    f"{name} is a structure file: write a .png or .svg picture (animations need an episode)"
                )
            if args.frame is not None:
                return fail("--frame applies to episode files only")
            drawn = spec_picture(spec, options, args.title)
            if drawn.misfit:
                verdict_text = f"invalid placement: {drawn.misfit}"
            else:
                state = "stable" if drawn.stable else "UNSTABLE"
                verdict_text = f"{state}, {'connected' if drawn.connected else 'not connected'}"
            path = drawn.picture.save(out)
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


def add_commands(subparsers: Any) -> None:
    """Register ``render`` on the ``drystone`` parser's subcommands (an ``argparse`` subparsers object)."""
    render = subparsers.add_parser(
        "render", help="draw a structure, or animate an episode (PNG, SVG, GIF, HTML)",
        description=RENDER_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    render.add_argument("file", metavar="FILE", help="a drystone.structure/1 or drystone.episode/1 JSON file")
    render.add_argument("-o", "--output", metavar="OUT", required=True,
                        help="output file: .png or .svg (a picture), .gif or .html (an episode's animation)")
    add_render_options(render)
    render.add_argument("--title", help="caption of a structure picture / title of an episode's HTML page")
    render.add_argument("--frame", type=int, metavar="N",
                        help="episode to .png/.svg: draw frame N (0 = setup, k = after step k; "
                             "negative counts from the end; default the last)")
    render.set_defaults(func=cmd_render)


__all__ = ["RENDER_HELP", "add_commands", "cmd_render"]
