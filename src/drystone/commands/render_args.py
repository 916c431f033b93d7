"""The picture options shared by every command that draws (``drystone render``, ``drystone plan``).

:func:`add_render_options` adds them to a parser, with the command's own defaults;
:func:`render_options_from` turns the parsed arguments into a :class:`~drystone.render.RenderOptions`.
Nothing here imports matplotlib (the parser is built on every ``drystone`` call).

Example::

    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_render_options(p, size=(960, 540), forces=True)
    >>> o = render_options_from(p.parse_args(["--load-scale", "robot", "--no-crop"]))
    >>> o.size, o.forces, o.load_scale, o.crop, o.colorbar
    ((960, 540), True, 'robot', False, True)
    >>> render_options_from(p.parse_args(["--load-scale", "-1"]))
    Traceback (most recent call last):
    ...
    ValueError: --load-scale -1: expected auto, robot or a positive number of weight units
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from drystone.render import LoadScale, RenderOptions

LOAD_SCALE_HELP = (
    "the load at the top of the block colour map: auto = the largest load in the picture (in any frame "
    "of an animation, so colours compare across frames); robot = the smallest robot force limit (the "
    "thesis: with the default limit 1000 every block is dark blue); NUMBER = that many weight units "
    "(a triangle weighs the density, 1 by default). The colour bar states it. Default: %(default)s"
)


def parse_size(text: str) -> tuple[int, int]:
    """``"800x450"`` → ``(800, 450)``.

    Raises:
        ValueError: not ``WIDTHxHEIGHT`` in whole pixels.
    """
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ValueError(f"--size {text}: expected WIDTHxHEIGHT in pixels, such as 800x450")
    return int(parts[0]), int(parts[1])


def parse_load_scale(text: str) -> LoadScale:
    """``"auto"``, ``"robot"`` or a positive finite number (weight units).

    Raises:
        ValueError: anything else.
    """
    word = text.strip().lower()
    if word in ("auto", "robot"):
        return "auto" if word == "auto" else "robot"
    try:
        value = float(word)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"--load-scale {text}: expected auto, robot or a positive number of weight units")
    return value


def add_render_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    *,
    size: tuple[int, int] = (800, 450),
    dpi: float = 100.0,
    forces: bool = False,
    colorbar: bool = True,
    crop: bool = True,
    load_scale: str | float = "auto",
    fps: float = 2.0,
) -> None:
    """Add the picture options to ``parser`` (a parser or an argument group), with these defaults.

    Options: ``--size WxH``, ``--dpi``, ``--forces/--no-forces``, ``--grid``,
    ``--colorbar/--no-colorbar``, ``--crop/--no-crop`` (``--full-grid`` = ``--no-crop``),
    ``--load-scale auto|robot|NUMBER``, ``--arms``, ``--no-robots``, ``--no-failures``,
    ``--no-caption``, ``--fps``.  The options that switch on what is on by default (``--colorbar``,
    ``--crop``, ``--forces`` where forces are the default) are accepted and change nothing, so older
    command lines keep working.  Values are checked by :func:`render_options_from`.
    """
    w, h = size
    parser.add_argument("--size", default=f"{w}x{h}", metavar="WxH",
                        help="picture size in pixels, respected exactly (default %(default)s)")
    parser.add_argument("--dpi", type=float, default=dpi,
                        help="dots per inch: the size of text and lines relative to the pixels "
                             "(default %(default)g)")
    parser.add_argument("--forces", dest="forces", action="store_true", default=forces,
                        help="draw the force arrows: contact resultants, weights, robot forces"
                             + (" (the default)" if forces else ""))
    parser.add_argument("--no-forces", dest="forces", action="store_false",
                        help="leave out the force arrows" + ("" if forces else " (the default)"))
    parser.add_argument("--grid", action="store_true", help="draw the isometric grid")
    parser.add_argument("--colorbar", dest="colorbar", action="store_true", default=colorbar,
                        help="draw the colour bar of the block load, labelled with the load scale"
                             + (" (the default)" if colorbar else ""))
    parser.add_argument("--no-colorbar", dest="colorbar", action="store_false",
                        help="leave out the colour bar" + ("" if colorbar else " (the default)"))
    parser.add_argument("--crop", dest="crop", action="store_true", default=crop,
                        help="show the structure and the grounds near it (a long ground is cut off a few "
                             "side lengths from the structure)" + (" (the default)" if crop else ""))
    parser.add_argument("--no-crop", "--full-grid", dest="crop", action="store_false",
                        help="show the whole grid, as the thesis does" + ("" if crop else " (the default)"))
    parser.add_argument("--load-scale", default=load_scale, metavar="auto|robot|NUMBER", help=LOAD_SCALE_HELP)
    parser.add_argument("--arms", action="store_true", help="draw the robot arms")
    parser.add_argument("--no-robots", action="store_true",
                        help="leave out the held-block dots and the outlines of intended placements")
    parser.add_argument("--no-failures", action="store_true",
                        help="leave out the failure points of an unstable structure")
    parser.add_argument("--no-caption", action="store_true", help="leave out the caption line")
    parser.add_argument("--fps", type=float, default=fps,
                        help="animation speed in frames per second (default %(default)g)")


def render_options_from(args: argparse.Namespace) -> RenderOptions:
    """The :class:`~drystone.render.RenderOptions` of arguments parsed with :func:`add_render_options`
    (``args.fps`` is checked here too, though it is the animation's, not a picture option).

    Raises:
        ValueError: a bad value, with a one-line message naming the option.
    """
    from drystone.render import RenderOptions, check_fps

    size = args.size if isinstance(args.size, tuple) else parse_size(str(args.size))
    scale = args.load_scale if not isinstance(args.load_scale, str) else parse_load_scale(args.load_scale)
    check_fps(args.fps)
    return RenderOptions(
        size=size,
        dpi=args.dpi,
        grid=args.grid,
        colorbar=args.colorbar,
        load_scale=scale,
        forces=args.forces,
        robots=not args.no_robots,
        arms=args.arms,
        failures=not args.no_failures,
        caption=not args.no_caption,
        crop=args.crop,
    )


__all__ = ["LOAD_SCALE_HELP", "add_render_options", "parse_load_scale", "parse_size", "render_options_from"]
