"""Regenerate the README's picture and animation: ``python docs/figures/make_readme_figures.py``.

All are drawn by ``drystone.render`` with its defaults — cropped to the structure and the grounds near it;
blocks coloured by load on the "auto" scale (the largest load in the picture, or in any frame of an
animation, is the top of the colour map) with the colour bar that states it — and with the force arrows
(dark edge, white halo):

* ``docs/figures/arch-held.png`` — ``examples/arch-hexagons-gap3-held.json``: the thesis's three-hexagon
  arch across gap 3, standing only because robot 0 holds the last hexagon (its dot), with the contact
  forces, weights and the robot's force, and the load colour bar;
* ``docs/figures/arch-gap3.gif`` — ``examples/episodes/arch-gap3.json``: two robots alternate to build
  the linkh–hexagon–linkh arch across gap 3, each outline showing where the next block goes;
* ``docs/figures/bridge-gap10.gif`` — the planner's bridge across gap 10 on the exp 5.3 setup
  (``drystone plan --gap 10 --setup exp5.3``, seed 0), built block by block by the two robots;
* ``docs/figures/bridge-gap19.png`` — the longest bridge: the planner's plan for gap 19 (docs/results.md).
"""

from __future__ import annotations

from pathlib import Path

from drystone.envs import make_config
from drystone.game import replay
from drystone.plan import plan, plan_episode
from drystone.render import RenderOptions, frame_picture, save_animation, structure_picture
from drystone.sim import build, load_episode, loads_structure

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ROOT / "docs" / "figures"
SIZE, DPI = (800, 440), 150.0  # shown side by side at half the README's width: large text, thick lines


def main() -> None:
    spec = loads_structure((ROOT / "examples" / "arch-hexagons-gap3-held.json").read_text(encoding="utf-8"))
    s = build(spec).structure
    assert s is not None
    picture = structure_picture(
        s,
        RenderOptions(size=SIZE, dpi=DPI, forces=True, arrow_length=1.2),
        caption="three hexagons across gap 3 stand while robot 0 holds the last one",
    )
    png = picture.save(FIGURES / "arch-held.png")
    rep = replay(load_episode(ROOT / "examples" / "episodes" / "arch-gap3.json"))
    gif = save_animation(
        rep, FIGURES / "arch-gap3.gif", RenderOptions(size=SIZE, dpi=DPI, forces=True), fps=1.0
    )
    cfg = make_config("exp5.3")
    outputs = [png, gif]
    for gap in (10, 19):
        task = cfg.layout.make(gap)
        found = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=60, seed=0).plan
        assert found is not None, f"no plan for gap {gap}"
        rep = replay(plan_episode(task.structure, found, cfg.block_shapes, title=f"gap {gap}, planned"))
        wide = RenderOptions(size=(960, 440), dpi=110.0, forces=True)
        if gap == 10:
            outputs.append(save_animation(rep, FIGURES / "bridge-gap10.gif", wide, fps=1.5))
        else:
            outputs.append(frame_picture(rep.frames[-1], wide).save(FIGURES / "bridge-gap19.png"))
    for path in outputs:
        print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
