"""Still pictures of structures and of replayed frames, as PNG or SVG of an exact pixel size."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from drystone.game.replay import Frame
from drystone.render import _figure
from drystone.render.draw import Box, RenderOptions, draw_scene
from drystone.render.scene import Intent, Scene, scene_of, scene_of_frame
from drystone.sim.episode import Action
from drystone.sim.physics import StaticsSolver
from drystone.sim.structure import Structure


class Picture:
    """A drawn scene: a figure of exactly ``options.size`` pixels and its main axes.

    Attributes:
        figure: the matplotlib figure (Agg canvas; no display is involved).
        axes: the axes the structure is drawn in (data coordinates = side lengths).
        scene: what was drawn.
        options: how.
    """

    def __init__(self, scene: Scene, options: RenderOptions | None = None, box: Box | None = None) -> None:
        self.scene = scene
        self.options = options or RenderOptions()
        self.figure: Figure = _figure.new_figure(
            self.options.size, self.options.dpi, self.options.style.background
        )
        self.axes: Axes = draw_scene(self.figure, scene, self.options, box)
        self._rgba: np.ndarray | None = None

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return self.options.size

    def rgba(self) -> np.ndarray:
        """The pixels, ``[height, width, 4]`` uint8."""
        if self._rgba is None:
            self._rgba = _figure.rgba(self.figure)
        return self._rgba

    def rgb(self) -> np.ndarray:
        """The pixels, ``[height, width, 3]`` uint8."""
        return self.rgba()[..., :3]

    def pixel(self, xy: Sequence[float] | np.ndarray) -> tuple[float, float]:
        """``(column, row)`` of the point ``xy`` (side lengths) in :meth:`rgb` (row 0 at the top)."""
        self.rgba()  # the transform is final once the figure is drawn
        px, py = self.axes.transData.transform(np.asarray(xy, dtype=np.float64).reshape(1, 2))[0]
        return float(px), float(self.size[1] - py)

    def png(self) -> bytes:
        """PNG bytes (``size`` pixels)."""
        return _figure.png_bytes(self.figure)

    def svg(self) -> str:
        """SVG text (``width``/``height`` = ``size`` in pixels)."""
        return _figure.svg_text(self.figure)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the picture to ``path`` (``.png`` or ``.svg``), atomically.

        Raises:
            ValueError: another suffix.
            OSError: the file cannot be written.
        """
        return _figure.save(self.figure, path)


def structure_picture(
    structure: Structure,
    options: RenderOptions | None = None,
    intents: Sequence[Intent] = (),
    caption: str = "",
    solver: StaticsSolver | None = None,
) -> Picture:
    """The picture of ``structure`` (its LP is solved once, the soft LP too when it does not stand).

    Example::

        >>> from drystone.sim import Structure, catalogue
        >>> s = Structure.empty(15, 10).add_ground([(6, 0, 1)])
        >>> s = s.place(catalogue("hexagon"), (6, 0), held_by=0).structure
        >>> pic = structure_picture(s, RenderOptions(size=(320, 200), forces=True))
        >>> pic.rgb().shape
        (200, 320, 3)
    """
    return Picture(scene_of(structure, solver, intents, caption), options)


def frame_picture(
    frame: Frame,
    options: RenderOptions | None = None,
    next_action: Action | None = None,
    box: Box | None = None,
) -> Picture:
    """The picture of a replayed frame (nothing is solved: the frame carries its LP)."""
    return Picture(scene_of_frame(frame, next_action), options, box)


def save_structure(
    structure: Structure,
    path: str | os.PathLike[str],
    options: RenderOptions | None = None,
    caption: str = "",
) -> Path:
    """Draw ``structure`` and write it to ``path`` (``.png`` or ``.svg``)."""
    return structure_picture(structure, options, caption=caption).save(path)
