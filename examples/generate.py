"""Regenerate the example structure files of this folder: ``python examples/generate.py``.

Each example is built with the simulator's own placement operators, so the files stay consistent with
the lattice conventions; ``drystone check examples/*.json`` prints their verdicts.
"""

from __future__ import annotations

import json
from pathlib import Path

from drystone.sim import Physics, Structure, catalogue, structure_to_dict

HERE = Path(__file__).resolve().parent
HEXAGON, LINKH = catalogue("hexagon"), catalogue("linkh")


def two_triangles(gap: int, width: int = 15, height: int = 10) -> Structure:
    """Two single-triangle grounds ``gap`` side lengths apart."""
    s = Structure.empty(width, height, Physics())
    return s.add_ground([(5, 0, 1)]).add_ground([(5 + gap + 1, 0, 1)])


def dump(name: str, s: Structure) -> None:
    """Write ``s`` as examples/<name>.json, one ground or block per line."""
    d = structure_to_dict(s)
    lines = [
        '{"format": "drystone.structure/1",',
        f' "grid": {json.dumps(d["grid"])},',
        f' "physics": {json.dumps(d["physics"])},',
        ' "grounds": [',
        *[f"  {json.dumps(g)}" + ("," if i < len(d["grounds"]) - 1 else "") for i, g in enumerate(d["grounds"])],
        " ],",
        ' "blocks": [',
        *[f"  {json.dumps(b)}" + ("," if i < len(d["blocks"]) - 1 else "") for i, b in enumerate(d["blocks"])],
        " ]}",
    ]
    (HERE / f"{name}.json").write_text("\n".join(lines) + "\n", encoding="utf-8")


def main() -> None:
    # a stable 3-hexagon arch across gap 2: a pillar on each triangle, a keystone on top
    s = two_triangles(2)
    for offset in ((5, 0), (8, 0), (6, 1)):
        s = s.place(HEXAGON, offset).structure
    dump("arch-hexagons-gap2", s)
    # a stable arch across gap 3: linkh, hexagon, linkh (each against the previous one)
    s = two_triangles(3)
    for shape, offset in ((LINKH, (8, 0)), (HEXAGON, (7, 0)), (LINKH, (5, 0))):
        s = s.place(shape, offset).structure
    dump("arch-links-gap3", s)
    # the thesis's 3-hexagon arch across gap 3 (right triangle, k=5, k=1): stands only while held
    s = two_triangles(3)
    s = s.place_relative(1, 0, HEXAGON, 0, 0).structure
    s = s.place_relative(2, 0, HEXAGON, 0, 5).structure
    s = s.place_relative(3, 0, HEXAGON, 0, 1, held_by=0).structure
    dump("arch-hexagons-gap3-held", s)
    # a cantilever: a hexagon at the upper right of another; robot 0 holds it, then lets go
    s = Structure.empty(15, 10).add_ground([(6, 0, 1)])
    s = s.place_relative(0, 0, HEXAGON, 0, 0).structure
    cantilever = s.place_relative(1, 0, HEXAGON, 0, 4, held_by=0).structure
    dump("cantilever-held", cantilever)
    dump("cantilever-released", cantilever.release(0))
    # two hexagons overlapping: a collision is a verdict, not an error
    pair = {
        "format": "drystone.structure/1", "grid": [15, 10], "grounds": [{"cells": [[6, 0, 1]]}],
        "blocks": [
            {"shape": "hexagon", "cells": [[6, 0, 0], [6, 1, 1], [6, 1, 0], [5, 2, 1], [5, 1, 0], [5, 1, 1]]},
            {"shape": "hexagon", "cells": [[7, 0, 0], [7, 1, 1], [7, 1, 0], [6, 2, 1], [6, 1, 0], [6, 1, 1]]},
        ],
    }
    (HERE / "colliding-pair.json").write_text(json.dumps(pair, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
