"""Regenerate the README's picture and animation: ``python docs/figures/make_readme_figures.py``.

Both come from shipped files, drawn by ``drystone.render``:

* ``docs/figures/arch-held.png`` — ``examples/arch-hexagons-gap3-held.json``: the thesis's three-hexagon
  arch across gap 3, standing only because robot 0 holds the last hexagon (its dot), with the contact
  forces, weights and the robot's force, and the load colour bar;
* ``docs/figures/arch-gap3.gif`` — ``examples/episodes/arch-gap3.json``: two robots alternate to build
  the linkh–hexagon–linkh arch across gap 3, each outline showing where the next block goes.
"""

from __future__ import annotations

from pathlib import Path

from drystone.render import RenderOptions, save_animation, structure_picture
from drystone.sim import build, load_episode, loads_structure, replay

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ROOT / "docs" / "figures"
SIZE, DPI = (800, 440), 150.0  # shown side by side at half the README's width: large text, thick lines


def main() -> None:
    spec = loads_structure((ROOT / "examples" / "arch-hexagons-gap3-held.json").read_text(encoding="utf-8"))
    s = build(spec).structure
    assert s is not None
    picture = structure_picture(
        s,
        RenderOptions(size=SIZE, dpi=DPI, forces=True, colorbar=True, crop=True, arrow_length=1.2),
        caption="three hexagons across gap 3 stand while robot 0 holds the last one",
    )
    png = picture.save(FIGURES / "arch-held.png")
    rep = replay(load_episode(ROOT / "examples" / "episodes" / "arch-gap3.json"))
    gif = save_animation(
        rep, FIGURES / "arch-gap3.gif", RenderOptions(size=SIZE, dpi=DPI, forces=True, crop=True), fps=1.0
    )
    for path in (png, gif):
        print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
