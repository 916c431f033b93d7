"""``drystone.render`` and ``drystone render``: sizes, colours read back from the pixels, failure
arrows, animations that work offline, plots, and the command line."""

from __future__ import annotations

import base64
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import matplotlib as mpl
import numpy as np
import pytest
from PIL import Image

from drystone.cli import main
from drystone.game import replay
from drystone.render import (
    ROBOT_COLOURS,
    RenderOptions,
    band,
    block_loads,
    episode_scenes,
    failure_markers,
    force_arrows,
    frame_picture,
    gif_bytes,
    html_page,
    plot_metric_curves,
    plot_success_by_gap,
    save_animation,
    scene_of,
    structure_picture,
    success_by_gap,
)
from drystone.render.draw import caption_lines
from drystone.sim import Physics, Structure, build, catalogue, lattice, load_episode, loads_structure
from drystone.sim.physics import StaticsSolver

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ARCH_EPISODE = EXAMPLES / "episodes" / "arch-gap3.json"
FAIL_EPISODE = EXAMPLES / "episodes" / "cantilever-fails.json"
HEX = catalogue("hexagon")
BIG = RenderOptions(size=(640, 400), crop=True, caption=False)


def example(name: str) -> Structure:
    s = build(loads_structure((EXAMPLES / name).read_text(encoding="utf-8"))).structure
    assert s is not None
    return s


def cantilever(physics: Physics | None = None, held: bool = True) -> Structure:
    """A hexagon on a ground triangle and a second one up and to the right of it (robot 0 holds it)."""
    s = Structure.empty(15, 10, physics).add_ground([(6, 0, 1)])
    s = s.place_relative(0, 0, HEX, 0, 0).structure
    return s.place_relative(1, 0, HEX, 0, 4, held_by=0 if held else None).structure


def rgb_at(pic, xy, r: int = 1) -> np.ndarray:
    """Median colour (0..255) of the (2r+1)² pixels around the point ``xy``."""
    col, row = pic.pixel(xy)
    img = pic.rgb().astype(float)
    c, w = round(col), round(row)
    return np.median(img[w - r : w + r + 1, c - r : c + r + 1].reshape(-1, 3), axis=0)


def cmap255(v: float) -> np.ndarray:
    return np.array(mpl.colormaps["plasma"](v)[:3]) * 255


def hex255(colour: str) -> np.ndarray:
    return np.array(mpl.colors.to_rgb(colour)) * 255


def is_red(img: np.ndarray) -> np.ndarray:
    img = img.astype(int)
    return (img[..., 0] > 180) & (img[..., 1] < 70) & (img[..., 2] < 70)


# --------------------------------------------------------------------------- size and content


@pytest.mark.parametrize(
    ("size", "dpi"), [((800, 450), 100.0), ((321, 173), 100.0), ((500, 500), 150.0), ((97, 61), 72.0)]
)
def test_png_has_exactly_the_requested_size(tmp_path: Path, size: tuple[int, int], dpi: float) -> None:
    opts = RenderOptions(size=size, dpi=dpi, forces=True, colorbar=True, grid=True)
    pic = structure_picture(example("arch-hexagons-gap3-held.json"), opts, caption="a caption")
    assert pic.rgb().shape == (size[1], size[0], 3)
    path = pic.save(tmp_path / "p.png")
    with Image.open(path) as im:
        assert im.size == size and im.format == "PNG"


def test_svg_declares_exactly_the_requested_size(tmp_path: Path) -> None:
    pic = structure_picture(example("arch-links-gap3.json"), RenderOptions(size=(333, 222), forces=True))
    text = pic.save(tmp_path / "p.svg").read_text(encoding="utf-8")
    head = re.search(r"<svg[^>]*>", text)
    assert head is not None
    assert 'width="333px"' in head.group(0) and 'height="222px"' in head.group(0)
    assert "<polygon" in text or "<path" in text


def test_pictures_are_not_blank() -> None:
    img = structure_picture(
        example("arch-links-gap3.json"), RenderOptions(size=(400, 240), forces=True)
    ).rgb()
    non_white = (img.astype(int).sum(axis=2) < 3 * 250).mean()
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    assert non_white > 0.02 and colours > 20


def test_bad_options_are_rejected() -> None:
    with pytest.raises(ValueError, match="size"):
        RenderOptions(size=(5, 5))
    with pytest.raises(ValueError, match="dpi"):
        RenderOptions(dpi=1.0)
    with pytest.raises(ValueError, match=r"\.png or \.svg"):
        structure_picture(example("arch-links-gap3.json")).save("/tmp/x.jpg")


# --------------------------------------------------------------------------- colours read from the pixels


@pytest.mark.parametrize("scale", ["auto", "robot"])
def test_block_beyond_the_robot_limit_is_drawn_in_the_top_colour(scale: str) -> None:
    # the held cantilever needs Fy = 6 from its robot; a robot limit of 0.01 is far too weak
    s = cantilever(Physics(robot_max_force=(0.01, 0.01)))
    opts = RenderOptions(size=(640, 400), robots=False, load_scale=scale)  # type: ignore[arg-type]
    pic = structure_picture(s, opts)
    assert not pic.scene.stable
    assert any(fp.kind == "robot_force" for fp in pic.scene.failure_points)
    assert block_loads(pic.scene)[1] > 1
    assert np.abs(rgb_at(pic, s.block(1).centroid) - cmap255(1.0)).max() < 12


def test_unloaded_block_is_drawn_in_the_bottom_colour_on_the_robot_scale() -> None:
    s = cantilever(held=True)  # the robot limit is 1000: the loads are about 6 / 1000
    pic = structure_picture(s, RenderOptions(size=(640, 400), crop=True, robots=False, load_scale="robot"))
    assert pic.scene.stable
    loads = block_loads(pic.scene)
    assert np.all(loads < 0.02)
    for b in range(2):
        assert np.abs(rgb_at(pic, s.block(b).centroid) - cmap255(0.0)).max() < 12


def test_block_colour_follows_the_load_continuously() -> None:
    # the robot holds the cantilever with Fy = 6: with a limit of 12 the block is half-way up the map
    s = cantilever(Physics(robot_max_force=(12.0, 12.0)))
    pic = structure_picture(s, RenderOptions(size=(640, 400), crop=True, robots=False, load_scale="robot"))
    assert pic.scene.result.robot_force(0) == pytest.approx((0.0, 6.0))
    assert block_loads(pic.scene)[1] == pytest.approx(0.5)
    assert np.abs(rgb_at(pic, s.block(1).centroid) - cmap255(0.5)).max() < 12
    assert np.abs(rgb_at(pic, s.block(1).centroid) - cmap255(0.0)).max() > 60


def test_held_block_has_a_dot_in_its_robot_colour() -> None:
    s = cantilever()
    pic = structure_picture(s, BIG)
    assert np.abs(rgb_at(pic, s.block(1).centroid) - hex255(ROBOT_COLOURS[0])).max() < 12
    s1 = Structure.empty(15, 10).add_ground([(6, 0, 1)]).place_relative(0, 0, HEX, 0, 0, held_by=1).structure
    pic1 = structure_picture(s1, BIG)
    assert np.abs(rgb_at(pic1, s1.block(0).centroid) - hex255(ROBOT_COLOURS[1])).max() < 12
    assert np.abs(hex255(ROBOT_COLOURS[0]) - hex255(ROBOT_COLOURS[1])).max() > 60  # told apart


def test_unstable_picture_shows_red_near_the_failure_point() -> None:
    s = example("cantilever-released.json")
    pic = structure_picture(s, BIG)
    assert not pic.scene.stable and pic.scene.failure_points
    red = is_red(pic.rgb())
    for fp in pic.scene.failure_points:
        col, row = pic.pixel(fp.point)
        r0, c0 = int(row), int(col)
        assert red[max(r0 - 12, 0) : r0 + 13, max(c0 - 12, 0) : c0 + 13].sum() > 20, fp
    # and nowhere far from every failure point
    pts = np.array([pic.pixel(fp.point) for fp in pic.scene.failure_points])
    rows, cols = np.nonzero(red)
    far = np.min(np.hypot(cols[:, None] - pts[None, :, 0], rows[:, None] - pts[None, :, 1]), axis=1)
    span = BIG.style.failure_length * (pic.pixel((1, 0))[0] - pic.pixel((0, 0))[0])
    assert far.max() < span + 15


def test_stable_picture_has_no_red() -> None:
    pic = structure_picture(
        example("arch-links-gap3.json"), RenderOptions(size=(640, 400), crop=True, forces=True)
    )
    assert pic.scene.stable and is_red(pic.rgb()).sum() == 0


def test_failures_can_be_turned_off() -> None:
    opts = RenderOptions(size=(640, 400), crop=True, failures=False)
    assert is_red(structure_picture(example("cantilever-released.json"), opts).rgb()).sum() == 0


def test_tension_failure_points_towards_the_support() -> None:
    scene = scene_of(example("cantilever-released.json"))
    markers = failure_markers(scene)
    tension = [m for m in markers if m.kind == "tension"]
    assert tension
    for m in tension:
        ((tail, d),) = m.arrows
        assert np.allclose(tail, m.point) and np.hypot(*d) == pytest.approx(1.0)
    ground = [m for m in tension if m.block == 0]
    assert ground and ground[0].arrows[0][1][1] < -0.99  # glue on the base pulls it down onto the ground


def test_force_arrows_robot_force_in_the_robot_colour() -> None:
    s = cantilever()
    pic = structure_picture(s, RenderOptions(size=(640, 400), crop=True, forces=True, caption=False))
    arrows = force_arrows(pic.scene)
    assert arrows is not None and arrows.robot.tolist() == [0]
    assert arrows.robot_force[0] == pytest.approx([0.0, 6.0])
    assert arrows.largest() == pytest.approx(6.0)
    # the robot's force points up from the dot: its shaft lies above the dot, in the robot's colour
    shaft = s.block(1).centroid + np.array([0.0, 0.6])
    assert np.abs(rgb_at(pic, shaft, r=0) - hex255(ROBOT_COLOURS[0])).max() < 25
    # (on the robot scale the block is dark blue; on the auto scale it is as yellow as robot 0)
    without = structure_picture(s, RenderOptions(size=(640, 400), caption=False, load_scale="robot"))
    assert np.abs(rgb_at(without, shaft, r=0) - hex255(ROBOT_COLOURS[0])).max() > 60


def test_interface_resultants_balance_each_block() -> None:
    scene = scene_of(example("arch-links-gap3.json"))
    a = force_arrows(scene)
    assert a is not None
    s = scene.structure
    for b in range(s.n_blocks):
        total = a.weight[b].copy()
        for t, n, f, owner, sup in zip(
            a.contact_tail,
            a.contact_normal,
            a.contact_friction,
            a.contact_block,
            scene.result.model.iface_support,
        ):
            if owner == b:
                total += n + f
            if sup == s.n_grounds + b:
                total -= n + f
        assert np.allclose(total, 0.0, atol=1e-6)


# --------------------------------------------------------------------------- episodes and animations


def test_intended_placement_is_outlined_in_the_acting_robot_colour() -> None:
    rep = replay(load_episode(ARCH_EPISODE))
    nxt = rep.spec.actions[1]  # robot 1 places the hexagon
    pic = frame_picture(rep.frames[1], BIG, next_action=nxt)
    assert nxt.placement is not None
    mids = lattice.side_endpoints(nxt.placement.element.sides).mean(axis=1)
    free = [m for m in mids if rep.frames[1].structure.element_of_cell(*_cell_near(m)) < 0]
    hits = [np.abs(rgb_at(pic, m, r=0) - hex255(ROBOT_COLOURS[1])).max() < 30 for m in mids]
    assert free and sum(hits) >= len(mids) // 2


def _cell_near(p: np.ndarray) -> tuple[int, int, int]:
    y = int(np.floor(p[1] / lattice.SQRT3_2))
    return int(np.floor(p[0] - y / 2)), y, 0


def test_rendering_an_episode_solves_no_lp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    rep = replay(load_episode(FAIL_EPISODE), strict=False)

    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("rendering solved an LP")

    monkeypatch.setattr(StaticsSolver, "solve", forbidden)
    monkeypatch.setattr(StaticsSolver, "failure_points", forbidden)
    save_animation(rep, tmp_path / "a.gif", RenderOptions(size=(200, 120), forces=True))
    frame_picture(rep.final, RenderOptions(size=(200, 120), forces=True)).rgb()


def test_html_contains_every_frame_and_no_web_address(tmp_path: Path) -> None:
    rep = replay(load_episode(FAIL_EPISODE), strict=False)
    path = save_animation(rep, tmp_path / "a.html", RenderOptions(size=(320, 200), forces=True), fps=4)
    text = path.read_text(encoding="utf-8")
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert len(images) == len(rep.frames) == 5
    for data in images:
        with Image.open(io.BytesIO(base64.b64decode(data))) as im:
            assert im.size == (320, 200)
    assert not re.search(r"https?://", text)
    assert "<script src" not in text and "<link" not in text and "@import" not in text
    for control in ('id="play"', 'id="prev"', 'id="next"', 'id="slider"', 'type="range"'):
        assert control in text
    assert "var interval = 250;" in text
    captions = json.loads(re.search(r"var captions = (\[.*?\]);", text, flags=re.DOTALL).group(1))  # type: ignore[union-attr]
    assert len(captions) == 5 and captions[-1].startswith("step 4: robot 1") and "failure" in captions[-1]


def test_html_escapes_captions_that_could_break_the_page() -> None:
    frame = np.full((20, 30, 3), 255, dtype=np.uint8)
    text = html_page([frame], ["</script><b>x</b>"], title="<t>")
    assert "</script><b>" not in text and "&lt;t&gt;" in text


def test_gif_has_every_frame_at_the_requested_size(tmp_path: Path) -> None:
    rep = replay(load_episode(ARCH_EPISODE))
    path = save_animation(
        rep, tmp_path / "a.gif", RenderOptions(size=(300, 180), forces=True, crop=True), fps=5
    )
    with Image.open(path) as im:
        assert im.size == (300, 180) and im.n_frames == len(rep.frames) == 4
        assert im.info["duration"] == 200 and im.info["loop"] == 0


def test_gif_and_animation_arguments_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="at least one frame"):
        gif_bytes([])
    with pytest.raises(ValueError, match="fps"):
        gif_bytes([np.zeros((4, 4, 3), dtype=np.uint8)], fps=0)
    rep = replay(load_episode(ARCH_EPISODE))
    with pytest.raises(ValueError, match=r"\.gif or \.html"):
        save_animation(rep, tmp_path / "a.mp4")


def test_animation_frames_share_one_view_and_outline_the_next_block() -> None:
    rep = replay(load_episode(ARCH_EPISODE))
    scenes = episode_scenes(rep)
    assert [len(sc.intents) for sc in scenes] == [1, 1, 1, 0]
    assert [sc.intents[0].robot for sc in scenes[:3]] == [0, 1, 0]
    fail = episode_scenes(replay(load_episode(FAIL_EPISODE), strict=False))
    assert len(fail[-1].intents) == 1 and fail[-1].intents[0].robot == 1  # the attempt that failed


def test_long_captions_wrap() -> None:
    lines = caption_lines("word " * 80, RenderOptions(size=(300, 200)))
    assert 1 < len(lines) <= 3


# --------------------------------------------------------------------------- plots


def test_success_by_gap_splits_each_bucket_into_its_gaps() -> None:
    r = success_by_gap({1: (10, 10), 3: (0, 10), 5: (3, 4), 6: (1, 4), 9: (0, 0)})
    easy, hard, extreme, far = r
    assert easy.gaps == (1, 3) and easy.rate == pytest.approx(0.5) and easy.parts.tolist() == [0.5, 0.0]
    assert hard.rate == pytest.approx(0.5) and hard.parts.tolist() == pytest.approx([0.375, 0.125])
    assert extreme.episodes == 0 and np.isnan(extreme.rate) and far.episodes == 0
    with pytest.raises(ValueError, match="gap 2"):
        success_by_gap({2: (3, 2)})


def test_band_is_mean_min_max_on_a_common_grid() -> None:
    x, mean, lo, hi = band(
        [([0, 10], [0.0, 1.0]), ([0, 5, 10], [1.0, 1.0, 1.0]), ([0, 10], [0.5, 0.5])], points=3
    )
    assert x.tolist() == [0.0, 5.0, 10.0]
    assert mean == pytest.approx([0.5, 2.0 / 3.0, 2.5 / 3.0]) and lo.tolist() == [0.0, 0.5, 0.5]
    assert hi.tolist() == [1.0, 1.0, 1.0]
    with pytest.raises(ValueError, match="overlap"):
        band([([0, 1], [0, 0]), ([2, 3], [0, 0])])


@pytest.mark.parametrize("suffix", ["png", "svg"])
def test_plots_are_written_at_the_requested_size(tmp_path: Path, suffix: str) -> None:
    results = {
        "OI CNN": {g: (max(0, 10 - 2 * g), 10) for g in range(1, 11)},
        "GNN": {g: (max(0, 8 - 2 * g), 10) for g in range(1, 8)},
    }
    bars = plot_success_by_gap(results, tmp_path / f"bars.{suffix}", size=(700, 360), title="success per gap")
    steps = np.linspace(0, 1e5, 30)
    seeds = [(steps, np.tanh(steps / (3e4 * k))) for k in (1, 2, 3)]
    curves = plot_metric_curves(
        {"easy": {"SAC": seeds, "A2C": seeds[:2]}, "hard": {"SAC": seeds}},
        tmp_path / f"curves.{suffix}",
        size=(800, 300),
        ylabel="success rate",
    )
    for path, size in ((bars, (700, 360)), (curves, (800, 300))):
        if suffix == "png":
            with Image.open(path) as im:
                assert im.size == size
                assert len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)) > 10
        else:
            head = re.search(r"<svg[^>]*>", path.read_text(encoding="utf-8"))
            assert head is not None and f'width="{size[0]}px"' in head.group(0)


# --------------------------------------------------------------------------- the command line


RENDER_OPTIONS = [
    "-o",
    "--output",
    "--size",
    "--dpi",
    "--forces",
    "--grid",
    "--colorbar",
    "--crop",
    "--arms",
    "--no-robots",
    "--no-failures",
    "--no-caption",
    "--title",
    "--frame",
    "--fps",
]


def test_render_help_documents_the_options() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "drystone", "render", "--help"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    ).stdout
    for opt in RENDER_OPTIONS:
        assert re.search(rf"(^|\s|,){re.escape(opt)}\b", out), opt
    for word in (".png", ".svg", ".gif", ".html", "drystone.episode/1", "plasma", "Exit status"):
        assert word in out


def render(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["render", *argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_render_structure_to_png_and_svg(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "s.png"
    code, stdout, err = render(
        capsys,
        str(EXAMPLES / "arch-hexagons-gap3-held.json"),
        "-o",
        str(out),
        "--size",
        "300x200",
        "--forces",
        "--colorbar",
        "--grid",
        "--arms",
    )
    assert code == 0 and err == "" and f"wrote {out}" in stdout and "stable, connected" in stdout
    with Image.open(out) as im:
        assert im.size == (300, 200)
    code, stdout, _ = render(
        capsys, str(EXAMPLES / "cantilever-released.json"), "-o", str(tmp_path / "s.svg")
    )
    assert code == 0 and "UNSTABLE" in stdout


def test_render_episode_to_every_format(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    for suffix in ("gif", "html", "png", "svg"):
        out = tmp_path / f"e.{suffix}"
        code, stdout, err = render(
            capsys, str(ARCH_EPISODE), "-o", str(out), "--size", "240x160", "--forces", "--fps", "3"
        )
        assert code == 0 and err == "" and out.exists() and "success" in stdout, (suffix, err)
    code, stdout, _ = render(capsys, str(FAIL_EPISODE), "-o", str(tmp_path / "f.png"), "--frame", "0")
    assert code == 0 and "frame 0 of 5 frames, failure" in stdout


def test_render_draws_a_colliding_structure_with_the_misfit_outlined(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, stdout, _ = render(
        capsys, str(EXAMPLES / "colliding-pair.json"), "-o", str(tmp_path / "c.png"), "--crop"
    )
    assert code == 0 and "invalid placement: block 1 collides" in stdout
    with Image.open(tmp_path / "c.png") as im:
        assert is_red(np.asarray(im.convert("RGB"))).sum() > 100


@pytest.mark.parametrize(
    ("content", "args", "message"),
    [
        ("{", ["-o", "x.png"], r"not valid JSON"),
        (
            '{"format": "other"}',
            ["-o", "x.png"],
            r"'format' must be 'drystone.structure/1' or 'drystone.episode/1'",
        ),
        ("EPISODE_BAD_STEP", ["-o", "x.gif"], r"step 2: robot 9 does not exist"),
        ("STRUCTURE", ["-o", "x.gif"], r"is a structure file: write a \.png or \.svg"),
        ("STRUCTURE", ["-o", "x.jpg"], r"must end in \.png, \.svg, \.gif or \.html"),
        ("STRUCTURE", ["-o", "x.png", "--frame", "1"], r"--frame applies to episode files only"),
        ("EPISODE", ["-o", "x.png", "--frame", "9"], r"--frame 9: the replay has frames 0\.\.3"),
        ("EPISODE", ["-o", "x.gif", "--fps", "0"], r"fps must be in"),
        (
            '{"format": "drystone.structure/1", "grid": [5, 5], "grounds": []}',
            ["-o", "x.png"],
            r"'grounds' must be",
        ),
    ],
)
def test_render_rejects_malformed_input_with_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, content: str, args: list[str], message: str
) -> None:
    if content == "STRUCTURE":
        content = (EXAMPLES / "arch-links-gap3.json").read_text(encoding="utf-8")
    elif content.startswith("EPISODE"):
        data = json.loads(ARCH_EPISODE.read_text(encoding="utf-8"))
        if content == "EPISODE_BAD_STEP":
            data["actions"][1]["robot"] = 9
        content = json.dumps(data)
    src = tmp_path / "in.json"
    src.write_text(content, encoding="utf-8")
    args = [str(tmp_path / a) if a.startswith("x.") else a for a in args]
    code, stdout, err = render(capsys, str(src), *args)
    assert code == 2 and stdout == ""
    assert err.startswith("drystone render: ") and len(err.strip().splitlines()) == 1
    assert re.search(message, err), err
    assert not any(p.name.startswith("x.") for p in tmp_path.iterdir())


def test_render_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = render(capsys, str(tmp_path / "none.json"), "-o", str(tmp_path / "x.png"))
    assert code == 2 and "No such file" in err


def test_obstacles_are_drawn():
    import numpy as np

    from drystone.render import RenderOptions, structure_picture
    from drystone.sim import Structure

    s = Structure.empty(12, 8).add_ground([(2, 0, 1)]).add_ground([(9, 0, 1)])
    plain = structure_picture(s, RenderOptions(size=(360, 240))).rgb()
    with_obstacles = s.add_obstacle([(5, 3, 0), (5, 3, 1), (6, 3, 0)])
    pic = structure_picture(with_obstacles, RenderOptions(size=(360, 240)))
    rgb = pic.rgb()
    assert (rgb != plain).any(axis=2).sum() > 200  # a visible patch where the obstacles are
    from drystone.sim import lattice

    x, y = pic.pixel(lattice.cell_centroids(np.array([[5, 3, 0]]))[0])
    assert tuple(rgb[int(y), int(x)]) != (255, 255, 255)


def test_success_bars_keep_their_labels_apart_and_inside() -> None:
    """Seven methods with long names per bucket: every method name lies inside the picture, no two
    neighbours' names overlap, and no bucket name touches a method name or the title."""
    from drystone.render.plots import success_by_gap_figure

    names = [f"exp5.{k} exit+gaps1-12-local-lift{k}" for k in range(7)]
    results = {m: {g: (g % 3, 3) for g in range(1, 20)} for m in names}
    fig = success_by_gap_figure(results, size=(1000, 420), title="final greedy policy")
    renderer = fig.canvas.get_renderer()
    fig.canvas.draw()
    ax, top = fig.axes[0], fig.axes[0].child_axes[0]
    ticks = [t.get_window_extent(renderer) for t in ax.get_xticklabels() if t.get_text()]
    buckets = [t.get_window_extent(renderer) for t in top.get_xticklabels() if t.get_text()]
    title = ax.title.get_window_extent(renderer)
    assert len(ticks) == 7 * 4 and len(buckets) == 4
    assert all(b.x0 >= 0 and b.y0 >= 0 and b.x1 <= 1000 for b in ticks)
    # neighbours: parallel slanted lines of text, their baselines a line height (1.2 em) apart
    labels = [t for t in ax.get_xticklabels() if t.get_text()]
    angle = np.radians(labels[0].get_rotation())
    em = labels[0].get_fontsize() * fig.dpi / 72
    xs = sorted(ax.transData.transform((x, 0))[0] for x in ax.get_xticks())
    spacing = float(np.diff(xs).min())
    assert spacing * np.sin(angle) >= 1.2 * em
    for bb in buckets:
        assert not any(bb.overlaps(t) for t in ticks) and not bb.overlaps(title)
