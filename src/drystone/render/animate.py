"""Animations of a replayed episode: a GIF (Pillow) and a self-contained HTML page.

Every frame is drawn from the LP solution its :class:`~drystone.game.replay.Frame` carries (solved once
per frame during the replay; the thesis code solved it again for every block of every frame).  All
frames share one view, so the structure does not jump, and one load scale (with the default
``load_scale="auto"`` the largest load of any frame is the top of the colour map), so colours compare
across frames.  Frame ``k`` outlines the block of step
``k + 1`` in the colour of the robot about to place it (thesis Fig. 9), and a failed placement in the
colour of the robot that tried it.

The HTML page embeds every frame as a base64 PNG ``<img>`` and has play/pause, step and first/last
buttons, a frame slider and keyboard shortcuts (space, arrow keys, Home, End) in inline JavaScript; it
references nothing outside itself and works offline.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from drystone.game.replay import Replay
from drystone.render import _figure
from drystone.render.draw import Box, LoadNorm, RenderOptions, caption_lines, draw_scene, load_norm, view_box
from drystone.render.scene import Scene, scene_of_frame
from drystone.sim.atomic import write_atomic

ANIMATION_FORMATS = ("gif", "html")
"""File formats of an animation."""


def episode_scenes(rep: Replay, intents: bool = True) -> list[Scene]:
    """One scene per frame of ``rep``; with ``intents`` each outlines the next step's placement."""
    actions = rep.spec.actions
    n = len(rep.frames)
    return [scene_of_frame(f, actions[f.index] if intents and f.index + 1 < n else None) for f in rep.frames]


def frame_pixels(
    scenes: Sequence[Scene], options: RenderOptions, box: Box | None = None, norm: LoadNorm | None = None
) -> list[np.ndarray]:
    """Draw every scene with one shared view and one load scale (default :func:`view_box` and
    :func:`~drystone.render.draw.load_norm` of all of them); ``[height, width, 3]`` uint8 arrays."""
    box = box if box is not None else view_box(scenes, options)
    norm = norm if norm is not None else load_norm(scenes, options)
    rows = (
        max((len(caption_lines(sc.caption, options)) for sc in scenes), default=0) if options.caption else 0
    )
    out = []
    for sc in scenes:
        fig = _figure.new_figure(options.size, options.dpi, options.style.background)
        draw_scene(fig, sc, options, box, caption_rows=rows, norm=norm)
        out.append(_figure.rgba(fig)[..., :3].copy())
    return out


def check_fps(fps: float) -> None:
    """Raise ``ValueError`` unless ``fps`` is in 0.05..60 frames per second."""
    if not 0.05 <= fps <= 60:
        raise ValueError(f"fps must be in 0.05..60 frames per second, got {fps}")


def gif_bytes(frames: Sequence[np.ndarray], fps: float = 2.0, hold_last: float = 3.0) -> bytes:
    """An endlessly looping GIF of ``frames`` (``[h, w, 3]`` uint8) at ``fps``; the last frame shows
    ``hold_last`` times as long."""
    check_fps(fps)
    if not frames:
        raise ValueError("an animation needs at least one frame")
    images = [
        Image.fromarray(np.ascontiguousarray(f)).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        for f in frames
    ]
    ms = 1000.0 / fps
    durations = [round(ms)] * (len(images) - 1) + [round(ms * max(hold_last, 1.0))]
    buf = io.BytesIO()
    images[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=durations,
        loop=0,
        optimize=False,
        disposal=1,
    )
    return buf.getvalue()


def _png(frame: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(frame)).save(buf, format="PNG", compress_level=6)
    return buf.getvalue()


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 1em; color: #202020; background: #fafafa; }}
h1 {{ font-size: 1.1em; margin: 0 0 0.4em 0; }}
#stage {{ position: relative; width: {w}px; max-width: 100%; }}
#stage img {{ display: none; width: 100%; height: auto; border: 1px solid #ccc; background: white; }}
#stage img.current {{ display: block; }}
#controls {{ margin: 0.5em 0; display: flex; align-items: center; gap: 0.4em; flex-wrap: wrap; }}
#controls button {{ min-width: 3em; }}
#slider {{ width: {slider}px; max-width: 60vw; }}
#caption {{ margin: 0.3em 0; min-height: 1.3em; }}
.note {{ color: #666; font-size: 0.85em; }}
</style>
</head>
<body>
<h1>{title}</h1>
<div id="stage">
{images}
</div>
<div id="controls">
<button id="first" title="first frame (Home)">&#x23EE;</button>
<button id="prev" title="previous frame (left arrow)">&#x25C0;</button>
<button id="play" title="play / pause (space)">play</button>
<button id="next" title="next frame (right arrow)">&#x25B6;</button>
<button id="last" title="last frame (End)">&#x23ED;</button>
<input id="slider" type="range" min="0" max="{last}" value="0" step="1" aria-label="frame">
<span id="counter"></span>
</div>
<p id="caption"></p>
<p class="note">{note}</p>
<script>
(function () {{
  "use strict";
  var captions = {captions};
  var interval = {interval};
  var frames = document.querySelectorAll("#stage img");
  var slider = document.getElementById("slider");
  var play = document.getElementById("play");
  var counter = document.getElementById("counter");
  var caption = document.getElementById("caption");
  var current = 0, timer = null;
  function show(i) {{
    i = Math.max(0, Math.min(frames.length - 1, i));
    frames[current].classList.remove("current");
    current = i;
    frames[current].classList.add("current");
    slider.value = current;
    counter.textContent = "frame " + current + " / " + (frames.length - 1);
    caption.textContent = captions[current];
  }}
  function stop() {{ if (timer !== null) {{ clearInterval(timer); timer = null; }} play.textContent = "play"; }}
  function start() {{
    if (current === frames.length - 1) {{ show(0); }}
    timer = setInterval(function () {{
      if (current >= frames.length - 1) {{ stop(); return; }}
      show(current + 1);
    }}, interval);
    play.textContent = "pause";
  }}
  play.addEventListener("click", function () {{ if (timer === null) {{ start(); }} else {{ stop(); }} }});
  document.getElementById("first").addEventListener("click", function () {{ stop(); show(0); }});
  document.getElementById("last").addEventListener("click", function () {{ stop(); show(frames.length - 1); }});
  document.getElementById("prev").addEventListener("click", function () {{ stop(); show(current - 1); }});
  document.getElementById("next").addEventListener("click", function () {{ stop(); show(current + 1); }});
  slider.addEventListener("input", function () {{ stop(); show(parseInt(slider.value, 10)); }});
  document.addEventListener("keydown", function (e) {{
    if (e.key === " ") {{ e.preventDefault(); play.click(); }}
    else if (e.key === "ArrowLeft") {{ stop(); show(current - 1); }}
    else if (e.key === "ArrowRight") {{ stop(); show(current + 1); }}
    else if (e.key === "Home") {{ stop(); show(0); }}
    else if (e.key === "End") {{ stop(); show(frames.length - 1); }}
  }});
  show(0);
}})();
</script>
</body>
</html>
"""


def html_page(
    frames: Sequence[np.ndarray],
    captions: Sequence[str],
    fps: float = 2.0,
    title: str = "drystone episode",
    note: str = "",
) -> str:
    """A self-contained HTML player of ``frames`` (``[h, w, 3]`` uint8) with one caption per frame."""
    check_fps(fps)
    if not frames:
        raise ValueError("an animation needs at least one frame")
    if len(captions) != len(frames):
        raise ValueError(f"{len(frames)} frames but {len(captions)} captions")
    h, w = frames[0].shape[:2]
    imgs = []
    for i, f in enumerate(frames):
        data = base64.b64encode(_png(f)).decode("ascii")
        cls = ' class="current"' if i == 0 else ""
        imgs.append(
            f'<img{cls} data-frame="{i}" width="{w}" height="{h}" alt="frame {i}: {html.escape(captions[i])}" '
            f'src="data:image/png;base64,{data}">'
        )
    # json.dumps escapes nothing that could close the script element; "</" is broken up explicitly.
    caps = json.dumps(list(captions)).replace("</", "<\\/")
    return _PAGE.format(
        title=html.escape(title),
        w=w,
        slider=max(200, min(w - 260, 600)),
        images="\n".join(imgs),
        last=len(frames) - 1,
        captions=caps,
        interval=round(1000.0 / fps),
        note=html.escape(note),
    )


def _title(rep: Replay) -> str:
    t = rep.spec.meta.get("title")
    return str(t) if t else "drystone episode"


def _note(rep: Replay) -> str:
    n = len(rep.spec.actions)
    text = f"{len(rep.frames)} frames, {n} actions; outcome: {rep.outcome.value}"
    if rep.message:
        text += f" ({rep.message})"
    return text


def save_animation(
    rep: Replay,
    path: str | os.PathLike[str],
    options: RenderOptions | None = None,
    fps: float = 2.0,
    intents: bool = True,
) -> Path:
    """Animate ``rep`` to ``path``: ``.gif`` or ``.html`` (see the module docstring), atomically.

    Raises:
        ValueError: another suffix, or a bad ``fps``.
        OSError: the file cannot be written.
    """
    fmt = _figure.format_of(path, ANIMATION_FORMATS)
    check_fps(fps)
    options = options or RenderOptions()
    scenes = episode_scenes(rep, intents=intents and options.robots)
    pixels = frame_pixels(scenes, options)
    if fmt == "gif":
        return write_atomic(path, gif_bytes(pixels, fps))
    page = html_page(pixels, [sc.caption for sc in scenes], fps, _title(rep), _note(rep))
    return write_atomic(path, page)
