"""The defaults of ``drystone.render`` and ``drystone render`` show the physics (issue 13, item 2):
a load scale that spreads the colours and says so in the colour bar, a cropped view, legible force
arrows, and one set of picture options shared by the commands."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib as mpl
import numpy as np
import pytest
from PIL import Image

from drystone.cli import build_parser, main
from drystone.commands.render_args import add_render_options, render_options_from
from drystone.game import replay
from drystone.render import (
    RenderOptions,
    Style,
    block_forces,
    episode_scenes,
    frame_picture,
    load_norm,
    scene_of,
    structure_picture,
)
from drystone.render.draw import arrow_shaft, view_box
from drystone.render.scene import content_box, grid_box
from drystone.sim import Structure, build, catalogue, lattice, load_episode, loads_structure

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ARCH_HELD = EXAMPLES / "arch-hexagons-gap3-held.json"
ARCH_EPISODE = EXAMPLES / "episodes" / "arch-gap3.json"
PLAIN = {"size": (640, 400), "robots": False, "forces": False, "caption": False}


def example(path: Path) -> Structure:
    s = build(loads_structure(path.read_text(encoding="utf-8"))).structure
    assert s is not None
    return s


def fill_at(pic, xy) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Median colour (0..255) of the 3×3 pixels around the point ``xy`` (side lengths)."""
    col, row = (round(v) for v in pic.pixel(xy))
    return np.median(pic.rgb()[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3).astype(float), axis=0)


def spread(fills: np.ndarray) -> float:
    """The largest difference of a channel between two of the colours ``fills`` ``[k, 3]``."""
    return float(np.abs(fills[:, None, :] - fills[None, :, :]).max())


def colorbar_label(pic) -> str:  # type: ignore[no-untyped-def]
    (cax,) = [ax for ax in pic.figure.axes if ax is not pic.axes]
    return str(cax.get_ylabel())


def colorbar_ticks(pic) -> list[str]:  # type: ignore[no-untyped-def]
    (cax,) = [ax for ax in pic.figure.axes if ax is not pic.axes]
    return [t.get_text() for t in cax.get_yticklabels()]


# --------------------------------------------------------------------------- the load scale


def test_auto_scale_spreads_the_colours_where_the_robot_scale_does_not() -> None:
    # three hexagons across gap 3, robot 0 holding the last: loads about 9.1, 6 and 8.9 weight units,
    # i.e. 0.009, 0.006, 0.009 of the robot limit 1000
    s = example(ARCH_HELD)
    auto = structure_picture(s, RenderOptions(**PLAIN))  # type: ignore[arg-type]
    robot = structure_picture(s, RenderOptions(load_scale="robot", **PLAIN))  # type: ignore[arg-type]
    forces = block_forces(auto.scene)
    assert forces.max() == pytest.approx(9.1, abs=0.05) and forces.min() == pytest.approx(6.0)
    centres = [s.block(b).centroid for b in range(s.n_blocks)]
    auto_fills = np.array([fill_at(auto, c) for c in centres])
    robot_fills = np.array([fill_at(robot, c) for c in centres])
    assert spread(auto_fills) > 60  # yellow against orange
    assert spread(robot_fills) < 8  # the same dark blue
    top = np.array(mpl.colormaps["plasma"](1.0)[:3]) * 255
    bottom = np.array(mpl.colormaps["plasma"](0.0)[:3]) * 255
    assert np.abs(auto_fills[int(np.argmax(forces))] - top).max() < 12  # the largest load: top colour
    assert np.abs(robot_fills - bottom).max() < 12


def test_a_number_sets_the_top_of_the_colour_map() -> None:
    s = example(ARCH_HELD)
    pic = structure_picture(s, RenderOptions(load_scale=18.2, **PLAIN))  # type: ignore[arg-type]
    b = int(np.argmax(block_forces(pic.scene)))  # 9.1 of 18.2: half-way up the map
    half = np.array(mpl.colormaps["plasma"](0.5)[:3]) * 255
    assert np.abs(fill_at(pic, s.block(b).centroid) - half).max() < 12


def test_the_colour_bar_is_drawn_by_default_and_states_the_scale() -> None:
    s = example(ARCH_HELD)
    assert RenderOptions().colorbar and RenderOptions().load_scale == "auto"
    auto = structure_picture(s, RenderOptions(size=(800, 450)))
    assert colorbar_label(auto) == "load / 9.1 (largest in picture)"
    assert colorbar_ticks(auto) == ["0", "0.5", "1"]
    robot = structure_picture(s, RenderOptions(size=(800, 450), load_scale="robot"))
    assert colorbar_label(robot) == "load / robot limit 1000"
    assert colorbar_ticks(robot)[-1] == "≥ 1"
    fixed = structure_picture(s, RenderOptions(size=(800, 450), load_scale=50))
    assert colorbar_label(fixed) == "load / 50 (fixed scale)"
    small = structure_picture(s, RenderOptions(size=(240, 160)))  # too short for one line: two
    assert colorbar_label(small) == "load / 9.1\n(largest in picture)"
    none = structure_picture(s, RenderOptions(colorbar=False))
    assert len(none.figure.axes) == 1


def test_an_animation_shares_one_scale_over_every_frame() -> None:
    rep = replay(load_episode(ARCH_EPISODE))
    scenes = episode_scenes(rep)
    norm = load_norm(scenes, RenderOptions())
    assert norm.top == pytest.approx(9.0) and norm.label == "load / 9 (largest in any frame)"
    # frame 1 holds one linkh (load 6): alone it is the top colour, in the episode two thirds of it
    assert load_norm([scenes[1]], RenderOptions()).values(scenes[1]) == pytest.approx([1.0])
    assert norm.values(scenes[1]) == pytest.approx([2.0 / 3.0])
    assert norm.values(scenes[-1]).max() == pytest.approx(1.0)


def test_auto_on_an_unstable_structure_uses_the_robot_scale() -> None:
    # no forces without equilibrium: a picture of an unstable structure alone falls back to "robot"
    scene = scene_of(example(EXAMPLES / "cantilever-released.json"))
    assert not scene.stable
    norm = load_norm([scene], RenderOptions())
    assert norm.mode == "robot" and norm.label == "load / robot limit 1000"


@pytest.mark.parametrize("bad", ["abc", "-1", "0", "inf", "nan", ""])
def test_bad_load_scales_are_rejected_with_one_line(bad: str) -> None:
    p = argparse.ArgumentParser()
    add_render_options(p)
    with pytest.raises(ValueError, match=r"^--load-scale .*: expected auto, robot or a positive number") as e:
        render_options_from(p.parse_args([f"--load-scale={bad}"]))
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="load scale must be 'auto', 'robot' or a positive number"):
        RenderOptions(load_scale=-1.0)
    with pytest.raises(ValueError, match="load scale"):
        RenderOptions(load_scale="max")  # type: ignore[arg-type]


def test_the_cli_rejects_a_bad_load_scale_with_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "x.png"
    assert main(["render", str(ARCH_HELD), "-o", str(out), "--load-scale", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        "drystone render: --load-scale -1: expected auto, robot or a positive number of weight units"
    )
    assert not out.exists()


# --------------------------------------------------------------------------- the shared options


def test_render_options_take_the_commands_defaults() -> None:
    p = argparse.ArgumentParser()
    add_render_options(p, size=(960, 540), forces=True)
    o = render_options_from(p.parse_args([]))
    assert o.size == (960, 540) and o.forces and o.colorbar and o.crop and o.load_scale == "auto"
    assert p.parse_args([]).fps == 2.0
    o = render_options_from(
        p.parse_args(["--no-forces", "--no-colorbar", "--full-grid", "--load-scale", "robot", "--size",
                      "300x200", "--grid", "--arms", "--no-robots", "--no-failures", "--no-caption",
                      "--dpi", "72"])
    )
    assert (o.forces, o.colorbar, o.crop, o.load_scale, o.size) == (False, False, False, "robot", (300, 200))
    assert o.grid and o.arms and not o.robots and not o.failures and not o.caption and o.dpi == 72
    assert render_options_from(p.parse_args(["--load-scale", "12.5"])).load_scale == 12.5
    assert not render_options_from(p.parse_args(["--no-crop"])).crop
    # the old switches still parse and change nothing
    old_switches = render_options_from(p.parse_args(["--colorbar", "--crop", "--forces"]))
    assert old_switches == RenderOptions(size=(960, 540), forces=True)
    with pytest.raises(ValueError, match=r"--size 12: expected WIDTHxHEIGHT"):
        render_options_from(p.parse_args(["--size", "12"]))
    with pytest.raises(ValueError, match="fps must be in"):
        render_options_from(p.parse_args(["--fps", "0"]))


def test_drystone_render_defaults_are_the_library_defaults_and_crop(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    args = build_parser().parse_args(["render", str(ARCH_HELD), "-o", "x.png"])
    options = render_options_from(args)
    assert options == RenderOptions()
    assert options.crop and options.colorbar and options.load_scale == "auto" and not options.forces
    s = example(ARCH_HELD)
    pic = structure_picture(s, options)
    x0, x1 = pic.axes.get_xlim()
    g0, g1, _, _ = grid_box(s)
    assert x1 - x0 < 0.8 * (g1 - g0)  # the 15x10 grid is not all shown
    full = structure_picture(s, RenderOptions(crop=False))
    assert full.axes.get_xlim()[1] - full.axes.get_xlim()[0] >= g1 - g0 - 1e-9
    out = tmp_path / "cli.png"
    assert main(["render", str(ARCH_HELD), "-o", str(out)]) == 0
    capsys.readouterr()
    with Image.open(out) as im:
        assert np.array_equal(np.asarray(im.convert("RGB")), pic.rgb())


# --------------------------------------------------------------------------- cropping


def long_ground() -> Structure:
    """A 20-cell ground on the left, one triangle 6 side lengths right of it, a hexagon on the left
    ground's right end."""
    s = Structure.empty(40, 10).add_ground([(x, 0, 1) for x in range(1, 21)]).add_ground([(27, 0, 1)])
    return s.place(catalogue("hexagon"), (19, 0)).structure


def test_a_cropped_view_cuts_a_long_ground_and_keeps_the_ground_across_the_gap() -> None:
    s = long_ground()
    scene = scene_of(s)
    x0, x1, _, _ = content_box([scene])
    assert x1 > 27.5 + 1  # the triangle across the gap is in view, with the margin
    assert x0 > 10  # most of the 20-cell ground (from x = 1) is not
    hx0 = float(lattice.cell_vertices(s.block(0).cells).reshape(-1, 2)[:, 0].min())
    assert hx0 - 4.5 < x0 < hx0 - 2  # but a few side lengths of it left of the hexagon are
    whole = content_box([scene], ground_context=np.inf)
    assert whole[0] < 1.0
    # a ground alone (nothing else drawn) is shown whole
    alone = Structure.empty(30, 10).add_ground([(x, 0, 1) for x in range(1, 21)])
    assert content_box([scene_of(alone)])[0] < 1.0
    box = view_box([scene], RenderOptions())
    assert box[1] - box[0] < 0.7 * (grid_box(s)[1] - grid_box(s)[0])


# --------------------------------------------------------------------------- legible arrows


def test_force_arrows_are_thick_and_ringed_in_white() -> None:
    opts = RenderOptions(size=(960, 540), dpi=110.0)
    for px in (10.0, 30.0, 80.0):
        w = arrow_shaft(opts, px)
        assert w * px >= min(opts.style.arrow_points * opts.dpi / 72.0, 0.25 * px) - 1e-9
        assert w >= opts.style.arrow_width
    # the weight arrow of a dark-blue block (robot scale) has white pixels beside its shaft
    s = Structure.empty(15, 10).add_ground([(6, 0, 1)]).place(catalogue("hexagon"), (6, 0)).structure

    def white_near_shaft(style: Style) -> int:
        pic = structure_picture(
            s, RenderOptions(size=(640, 400), forces=True, robots=False, caption=False, colorbar=False,
                             load_scale="robot", style=style, crop=True)
        )
        c = s.block(0).centroid
        col, row = (round(v) for v in pic.pixel(c + np.array([0.0, -0.35])))
        half = round(0.4 * (pic.pixel((1, 0))[0] - pic.pixel((0, 0))[0]))  # inside the hexagon
        strip = pic.rgb()[row - 1 : row + 2, col - half : col + half + 1].astype(int)
        return int((strip.min(axis=2) > 200).sum())

    assert white_near_shaft(Style()) >= 4
    assert white_near_shaft(Style(halo_width=0.0)) == 0


def test_frame_picture_of_an_episode_uses_the_new_defaults() -> None:
    rep = replay(load_episode(ARCH_EPISODE))
    pic = frame_picture(rep.frames[-1], RenderOptions(size=(400, 240)))
    assert colorbar_label(pic).startswith("load / 9")
