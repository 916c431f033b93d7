"""Benchmark of the rendering issue: one 30-block frame with forces, and a 30-frame GIF.

A 30-block structure is grown on the exp-5.3 grid (30 × 20, hexagons and the three links, μ 0.7, wide
ground + triangle, gap 6): every block is the lowest fitting placement after which the structure stands
on its own, and the robots alternate, each holding the block it placed (so an episode of these 30
actions replays without a failure).  Reported, in milliseconds unless stated:

  frame      — draw the 30-block structure with forces, colour bar and grid and rasterise it
               (800 × 450 px), from its scene (the LP is solved beforehand, once); median of --repeat;
  frame+png  — the same, written to a PNG file;
  lp         — the frame's LP with forces (solved once per frame, not part of "frame");
  gif        — the 30-frame GIF of the episode with forces (800 × 450 px), seconds, replay excluded;
  replay     — replaying the 30 actions (every frame's LP once), seconds.

Usage: python benchmarks/bench_render.py [--repeat 7] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

import matplotlib
import numpy as np

from drystone.render import RenderOptions, frame_picture, save_animation, scene_of
from drystone.render.picture import Picture
from drystone.sim import (
    EpisodeRecorder,
    Physics,
    StaticsSolver,
    Structure,
    catalogue,
    feasible_placements,
)
from drystone.game import replay

SHAPES = [catalogue(n) for n in ("hexagon", "linkr", "linkl", "linkh")]
WIDTH, HEIGHT, GAP, BLOCKS = 30, 20, 6, 30


def layout() -> Structure:
    s = Structure.empty(WIDTH, HEIGHT, Physics(friction=0.7))
    s = s.add_ground([(i, 0, 1) for i in range(WIDTH - GAP - 1)])
    return s.add_ground([(WIDTH - 1, 0, 1)])


def grow(rng: np.random.Generator) -> EpisodeRecorder:
    """30 placements, robots alternating, each the lowest (random tie-break) that stands unheld."""
    rec = EpisodeRecorder(layout())
    for n in range(BLOCKS):
        s = rec.structure.release_all()
        fp = feasible_placements(s, SHAPES)
        order = np.lexsort((rng.random(len(fp)), fp.offset[:, 1]))
        for q in order.tolist():
            shape, off = SHAPES[int(fp.shape[q])], (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
            if s.place(shape, off).structure.is_stable():
                rec.place(n % 2, shape, off)
                break
        else:
            raise RuntimeError(f"no standing placement for block {n}")
    return rec


def ms(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", help="also write the numbers to this file")
    ap.add_argument("--keep", help="also write the 30-block frame to this .png or .svg file")
    args = ap.parse_args()

    rec = grow(np.random.default_rng(0))
    spec = rec.spec(title="bench_render: 30 blocks")
    options = RenderOptions(size=(800, 450), forces=True, colorbar=True, grid=True)
    t = time.perf_counter()
    rep = replay(spec)
    replay_s = time.perf_counter() - t
    assert len(rep.frames) == BLOCKS + 1 and rep.final.structure.n_blocks == BLOCKS and rep.final.stable
    structure = rep.final.structure
    lp = ms(lambda: scene_of(structure, StaticsSolver()), args.repeat)  # a cold solve, as a fresh frame
    scene = scene_of(structure)
    Picture(scene, options).rgba()  # warm up fonts and caches
    frame = ms(lambda: Picture(scene, options).rgba(), args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        png = Path(tmp) / "f.png"
        frame_png = ms(lambda: Picture(scene, options).save(png), args.repeat)
        frame_picture(rep.final, options).save(png)
        if args.keep:
            frame_picture(rep.final, options).save(args.keep)
        gif = Path(tmp) / "e.gif"
        t = time.perf_counter()
        save_animation(rep, gif, options, fps=4)
        gif_s = time.perf_counter() - t
        gif_kb = gif.stat().st_size / 1024
    out = {
        "machine": f"{platform.machine()}, Python {platform.python_version()}, matplotlib {matplotlib.__version__}",
        "blocks": structure.n_blocks,
        "frame_ms": round(frame, 1),
        "frame_png_ms": round(frame_png, 1),
        "lp_ms": round(lp, 2),
        "gif_frames": len(rep.frames),
        "gif_s": round(gif_s, 2),
        "gif_kib": round(gif_kb),
        "replay_s": round(replay_s, 3),
    }
    print(f"machine: {out['machine']}")
    print(
        f"30-block frame with forces (800x450, median of {args.repeat}): {frame:.1f} ms draw + rasterise, "
        f"{frame_png:.1f} ms to a PNG file; its LP (solved once, beforehand): {lp:.2f} ms"
    )
    print(
        f"{len(rep.frames)}-frame GIF with forces (800x450): {gif_s:.2f} s ({gif_kb:.0f} KiB); "
        f"replay of the 30 actions: {replay_s:.3f} s"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
