"""Colours and sizes of the pictures, taken from the thesis code (facts §9).

* grounds ``darkslategrey``; blocks filled with the ``plasma`` colour map by their load relative to the
  smallest robot force limit (dark blue = no force, yellow = at or beyond what a robot can hold);
* robots: the four ``Wistia`` samples at ``linspace(0.2, 1, 4)`` of the thesis code, robots 0 and 1
  getting the two ends (yellow, orange) so they can be told apart, for the dot on a held block, the
  outline of an intended placement, the robot's force arrows and its arm;
* force arrows on block ``i`` (contact resultants and weight): five ``summer`` shades reordered
  ``[0, 2, 4, 1, 3]``, colour ``i mod 5`` (thesis Fig. 12), so that the force on the upper and on the
  lower block of an interface can be told apart (sampled on ``[0, 0.8]``: the thesis's ``[0, 1]`` ends in
  the yellow of robot 0); robot forces are drawn wider, with a heavier edge; every arrow has a thin dark
  edge inside a white halo, so it reads on dark-blue (little load) and yellow (much load) blocks alike;
* failure points: thick red arrows (thesis Fig. 13).

A :class:`Style` holds all of it; pass another one to the drawing functions to change the look.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib as mpl
import numpy as np
from matplotlib.colors import Colormap, to_hex


def _samples(name: str, values: list[float]) -> tuple[str, ...]:
    cmap = mpl.colormaps[name]
    return tuple(to_hex(cmap(v)) for v in values)


ROBOT_COLOURS: tuple[str, ...] = _samples("Wistia", [0.2, 1.0, 0.2 + 0.8 / 3, 0.2 + 1.6 / 3])
"""Robot colours: the thesis code's four ``Wistia`` samples (0.2, 0.47, 0.73, 1.0), ordered so that
the first two robots get the two most different ones (yellow and orange)."""

FORCE_COLOURS: tuple[str, ...] = _samples("summer", list(np.linspace(0.0, 0.8, 5)[[0, 2, 4, 1, 3]]))
"""Arrow colours per block (thesis Fig. 12): block ``i`` uses ``FORCE_COLOURS[i % 5]``.  The thesis code
sampled ``summer`` on ``[0, 1]``; its yellow end is left out here because it cannot be told apart from
robot 0's yellow."""


@dataclass(frozen=True)
class Style:
    """Colours (matplotlib colour strings) and sizes (side lengths unless stated) of a picture.

    Attributes:
        ground: fill of ground cells.
        obstacle, obstacle_edge: fill and hatch colour of obstacle cells (no block may occupy them).
        load_cmap: colour map name of the block fill (0 = no force, 1 = the robot limit).
        outline: colour of block and ground outer sides; ``outline_width`` in points.
        grid: colour of the isometric grid lines.
        robots: robot colours, robot ``n`` uses ``robots[n % len(robots)]``.
        forces: arrow colours per block, block ``i`` uses ``forces[i % len(forces)]``.
        failure: colour of the failure arrows.
        edge: thin dark edge drawn around dots, outlines and arrows so light colours read on white.
        halo: light ring drawn around the edge of force arrows so they read on dark fills;
            ``halo_width`` in points (0: none).
        dot_radius: radius of the dot on a held block.
        intent_width: line width (points) of an intended placement's outline.
        arrow_width: least shaft width of a force arrow; ``arrow_points`` the least in points (a
            structure drawn small gets wider shafts, up to a quarter side length); ``failure_width``
            the shaft width of a failure arrow.
        failure_length: length of a failure arrow (failure amounts are not drawn to scale).
        arm_width: line width (points) of a robot arm.
    """

    ground: str = "darkslategrey"
    obstacle: str = "#e8d8d0"
    obstacle_edge: str = "#8b3a3a"
    load_cmap: str = "plasma"
    outline: str = "#a9a9a9"
    outline_width: float = 1.0
    grid: str = "#d9d9d9"
    robots: tuple[str, ...] = ROBOT_COLOURS
    forces: tuple[str, ...] = FORCE_COLOURS
    failure: str = "#e00000"
    edge: str = "#202020"
    halo: str = "white"
    halo_width: float = 1.0
    dot_radius: float = 0.3
    intent_width: float = 3.0
    arrow_width: float = 0.07
    arrow_points: float = 2.0
    failure_width: float = 0.14
    failure_length: float = 0.9
    arm_width: float = 10.0
    background: str = "white"
    text: str = "#202020"

    def robot(self, n: int) -> str:
        """Colour of robot ``n``."""
        return self.robots[n % len(self.robots)]

    def force(self, block: int) -> str:
        """Arrow colour of the forces acting on block ``block``."""
        return self.forces[block % len(self.forces)]

    def cmap(self) -> Colormap:
        """The load colour map."""
        return mpl.colormaps[self.load_cmap]

    def load_colours(self, loads: np.ndarray) -> np.ndarray:
        """RGBA ``[n, 4]`` fill of blocks with relative loads ``loads`` ``[n]`` (clipped to ``[0, 1]``)."""
        return np.asarray(self.cmap()(np.clip(np.nan_to_num(loads, nan=0.0, posinf=1.0), 0.0, 1.0)))


DEFAULT_STYLE = Style()
"""The thesis look."""
