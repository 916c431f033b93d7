"""Pictures, animations and result plots (matplotlib, Agg canvas: no display is ever needed).

The thesis's way of drawing (thesis §2.1, §2.2.9; facts §9):

* grounds dark grey; every block filled with the ``plasma`` colour map by the force acting on it (a
  held block: its robot's ``max(|Fx|, |Fy|)``; any other block: the largest of its weight and its
  interfaces' summed normal forces) — dark blue = no force, yellow = the top of the load scale; the
  colour bar states the scale.  By default (``load_scale="auto"``) the top is the largest load in the
  picture, or in any frame of an animation, so the colours spread; ``load_scale="robot"`` is the
  thesis's scale, the smallest robot force limit (yellow = at or beyond what a robot can hold), under
  which the default limit of 1000 leaves every block the same dark blue;
* by default the view is cropped to the structure and the grounds near it (``crop=False``: the whole
  grid, as the thesis draws it);
* a dot in the robot's colour on each held block; an intended placement outlined in the acting robot's
  colour; optional robot arms;
* optional force arrows: per interface the resultant normal force and friction at the amplitude-weighted
  point, the weight at the centroid (in the colour of the block they act on, thesis Fig. 12), the
  robots' forces in their colours, all scaled by the largest force, each with a dark edge and a white
  halo so that it reads on any fill;
* failure points of the soft LP as thick red arrows (thesis Fig. 13).

Nothing here solves an LP more than once per picture or frame: a :class:`Scene` carries the solution,
and a replayed :class:`~drystone.game.replay.Frame` already holds it.  This package is the only one
that imports matplotlib (``drystone.sim`` stays pure).

Example::

    >>> from drystone.sim import Structure, catalogue
    >>> from drystone.render import RenderOptions, structure_picture
    >>> s = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    >>> for name, offset in (("linkh", (8, 0)), ("hexagon", (7, 0)), ("linkh", (5, 0))):
    ...     s = s.place(catalogue(name), offset).structure
    >>> pic = structure_picture(s, RenderOptions(size=(400, 240), forces=True, crop=True))
    >>> pic.rgb().shape, pic.scene.stable
    ((240, 400, 3), True)
"""

from drystone.render.animate import (
    ANIMATION_FORMATS,
    check_fps,
    episode_scenes,
    frame_pixels,
    gif_bytes,
    html_page,
    save_animation,
)
from drystone.render.draw import LoadNorm, LoadScale, RenderOptions, draw_scene, load_norm, view_box
from drystone.render.misfit import SpecPicture, misfit_picture, spec_picture
from drystone.render.picture import Picture, frame_picture, save_structure, structure_picture
from drystone.render.plots import (
    GAP_BUCKETS,
    BucketRates,
    band,
    plot_metric_curves,
    plot_success_by_gap,
    success_by_gap,
)
from drystone.render.scene import (
    FailureMarker,
    ForceArrows,
    Intent,
    Scene,
    block_forces,
    block_loads,
    failure_markers,
    force_arrows,
    overloaded_blocks,
    scene_of,
    scene_of_frame,
)
from drystone.render.style import DEFAULT_STYLE, FORCE_COLOURS, ROBOT_COLOURS, Style

__all__ = [
    "ANIMATION_FORMATS",
    "DEFAULT_STYLE",
    "FORCE_COLOURS",
    "GAP_BUCKETS",
    "ROBOT_COLOURS",
    "BucketRates",
    "FailureMarker",
    "ForceArrows",
    "Intent",
    "LoadNorm",
    "LoadScale",
    "Picture",
    "RenderOptions",
    "Scene",
    "SpecPicture",
    "Style",
    "band",
    "block_forces",
    "block_loads",
    "check_fps",
    "draw_scene",
    "episode_scenes",
    "failure_markers",
    "force_arrows",
    "frame_picture",
    "frame_pixels",
    "gif_bytes",
    "html_page",
    "load_norm",
    "misfit_picture",
    "overloaded_blocks",
    "plot_metric_curves",
    "plot_success_by_gap",
    "save_animation",
    "save_structure",
    "scene_of",
    "scene_of_frame",
    "spec_picture",
    "structure_picture",
    "success_by_gap",
    "view_box",
]
