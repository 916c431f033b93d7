"""The picture of a structure file, including one whose blocks do not fit.

A ``drystone.structure/1`` file is validated (:class:`~drystone.sim.fileio.StructureSpec`) before it
is built, so its blocks may still collide or leave the grid.  :func:`spec_picture` draws it either way:
a file that builds is drawn as a structure (its LP solved once); a file whose blocks do not fit is drawn
with the blocks placed before the first misfit, and that block and every later one outlined in red
(:func:`misfit_picture`).  This is what ``drystone render FILE.json -o OUT.png`` draws.

Example::

    >>> from drystone.sim.fileio import parse_structure
    >>> spec = parse_structure({"format": "drystone.structure/1", "grid": [10, 6],
    ...                         "grounds": [{"cells": [[2, 1, 0]]}],
    ...                         "blocks": [{"shape": "hexagon", "cells": [[2, 1, 0], [2, 2, 1], [2, 2, 0],
    ...                                                                  [1, 3, 1], [1, 2, 0], [1, 2, 1]]}]})
    >>> drawn = spec_picture(spec, RenderOptions(size=(200, 120)))
    >>> drawn.misfit, drawn.picture.size
    ('block 0 collides', (200, 120))
"""

from __future__ import annotations

from dataclasses import dataclass

from drystone.render.draw import RenderOptions
from drystone.render.picture import Picture, structure_picture
from drystone.render.scene import Intent
from drystone.sim.fileio import StructureSpec, build
from drystone.sim.structure import Element, PlacementError, Structure


@dataclass(frozen=True)
class SpecPicture:
    """The picture of a structure file and what it shows.

    Attributes:
        picture: the picture (save it with :meth:`~drystone.render.Picture.save`).
        misfit: ``""`` when every block fits, else the first block that does not, as
            ``"block I collides"`` or ``"block I lies outside the grid"`` (``I`` counts from 0 in file
            order).
        stable: the structure stands with the holds in the file (its LP is feasible); ``None`` for a misfit.
        connected: all grounds are joined through blocks; ``None`` for a misfit.
    """

    picture: Picture
    misfit: str
    stable: bool | None
    connected: bool | None


def misfit_picture(spec: StructureSpec, options: RenderOptions | None = None, title: str | None = None
                   ) -> tuple[Picture, str]:
    """The picture of a structure file whose blocks collide or leave the grid.

    The grounds and the blocks before the first misfit are placed in file order (holds are not applied)
    and drawn; the first block that does not fit and every later block are outlined in red.

    Args:
        spec: the validated file (:func:`drystone.sim.fileio.parse_structure`).
        options: picture options (default :class:`RenderOptions`).
        title: the caption; default ``"invalid placement: MISFIT (outlined in red, with any later block)"``.

    Returns:
        ``(picture, misfit)``: ``misfit`` as :attr:`SpecPicture.misfit` (``""`` when every block fits:
        then nothing is outlined).
    """
    s = Structure.empty(spec.width, spec.height, spec.physics)
    for cells, fr in zip(spec.grounds, spec.ground_friction):
        s = s.add_ground(list(cells), friction=fr)
    misfits: list[Intent] = []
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
    return structure_picture(s, options, intents=misfits, caption=caption), first


def spec_picture(spec: StructureSpec, options: RenderOptions | None = None, title: str | None = None
                 ) -> SpecPicture:
    """The picture of a structure file: the built structure, or (blocks that do not fit) its misfits.

    Args:
        spec: the validated file (:func:`drystone.sim.fileio.parse_structure`).
        options: picture options (default :class:`RenderOptions`).
        title: the caption (default none for a structure that builds, the misfit for one that does not).

    Raises:
        RuntimeError: the LP solver failed.
    """
    built = build(spec)
    if built.structure is None:
        picture, misfit = misfit_picture(spec, options, title)
        return SpecPicture(picture, misfit, None, None)
    picture = structure_picture(built.structure, options, caption=title or "")
    return SpecPicture(picture, "", bool(picture.scene.stable), bool(built.structure.connected))


__all__ = ["SpecPicture", "misfit_picture", "spec_picture"]
