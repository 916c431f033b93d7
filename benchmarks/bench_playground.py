"""Benchmark of the playground (issue 16): a placement's verdict and forces through the HTTP API at 30 blocks.

The server is ``drystone playground --port 0`` in its own process (as a user runs it); the client sends
what the page sends.  A 30-block structure is grown on the exp-5.3 grid as in ``bench_render.py``
(30 × 20, hexagons and the three links, μ 0.7, gap 6; each block the lowest fitting placement after
which the structure stands on its own, robots alternating, each holding the block it placed), one
``POST /api/act`` per block.  Reported, in milliseconds (median and 90th percentile):

  grow       — each of the 30 placements (the page's clicks), the state as the server sent it;
  place@30   — the 30th placement again and again from the 29-block state: rules, LP with forces,
               verdict (``drystone check``'s), scene (loads, colours, arrows), JSON both ways;
  cold@30    — the same with a state the server has not seen (cells listed in another order, as a
               file opened elsewhere would be): the structure is rebuilt from the file first;
  unstable@30— a block let go of in the air at 30 blocks: the failure, the soft LP's failure points;
  mask@30    — ``POST /api/mask`` of the 30-block state (every legal action decoded);
  response   — the size of the place@30 response (KiB), and the page's weight (its files, KiB);
  screen@30  — with --browser: the page in headless Chromium (Debian's chromium, Playwright) opens the
               29-block state and the 30th block is placed by a click on its cell, then undone, again
               and again: from the click to the next frame drawn with the verdict, forces and colours.

The issue's aim: the verdict and forces on screen ≤ 150 ms after the click at 30 blocks.

Usage: python benchmarks/bench_playground.py [--repeat 30] [--browser] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np

from drystone.sim import Physics, Structure, catalogue, feasible_placements

SHAPES = [catalogue(n) for n in ("hexagon", "linkr", "linkl", "linkh")]
WIDTH, HEIGHT, GAP, BLOCKS = 30, 20, 6, 30


def layout() -> Structure:
    s = Structure.empty(WIDTH, HEIGHT, Physics(friction=0.7))
    s = s.add_ground([(i, 0, 1) for i in range(WIDTH - GAP - 1)])
    return s.add_ground([(WIDTH - 1, 0, 1)])


def placements(rng: np.random.Generator) -> list[dict[str, Any]]:
    """The 30 actions of ``bench_render.py``'s structure, as the page sends them."""
    s = layout()
    out = []
    for n in range(BLOCKS):
        fp = feasible_placements(s, SHAPES)
        order = np.lexsort((rng.random(len(fp)), fp.offset[:, 1]))
        for q in order.tolist():
            shape, off = SHAPES[int(fp.shape[q])], (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
            placed = s.place(shape, off).structure
            if placed.is_stable():
                cells = placed.blocks[-1].cells.tolist()
                out.append({"robot": n % 2, "place": {"shape": shape.name, "cells": cells}, "hold": True})
                s = placed
                break
        else:
            raise RuntimeError(f"no standing placement for block {n}")
    return out


class Client:
    def __init__(self, url: str) -> None:
        self.url = url.rstrip("/")

    def post(self, path: str, body: Any) -> tuple[float, Any, int]:
        data = json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method="POST",
                                     headers={"Content-Type": "application/json"})
        t = time.perf_counter()
        with urllib.request.urlopen(req, timeout=120) as r:
            raw = r.read()
        dt = time.perf_counter() - t
        return 1e3 * dt, json.loads(raw), len(raw)

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(self.url + path, timeout=120) as r:
            return json.loads(r.read())


def stats(ms: list[float]) -> tuple[float, float]:
    return statistics.median(ms), float(np.percentile(ms, 90))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=30, help="repeats of each 30-block measurement (default 30)")
    ap.add_argument("--browser", action="store_true", help="also time click to screen in headless Chromium")
    ap.add_argument("--json", help="also write the numbers to this file")
    args = ap.parse_args()
    screen: list[float] = []

    actions = placements(np.random.default_rng(0))
    with tempfile.TemporaryDirectory() as folder:
        proc = subprocess.Popen([sys.executable, "-m", "drystone", "playground", "--port", "0", "--dir", folder],
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        try:
            assert proc.stdout is not None
            url = proc.stdout.readline().split()[2]
            c = Client(url)
            frame = c.post("/api/open", {"text": json.dumps(start_doc()), "name": "bench.json"})[1]["frames"][0]
            grow, states = [], [frame]
            for n, action in enumerate(actions, start=1):
                ms, got, _ = c.post("/api/act", {"structure": states[-1]["structure"], "action": action, "step": n})
                assert got["frame"]["outcome"] == "ok", got["frame"]["message"]
                grow.append(ms)
                states.append(got["frame"])
            s29, last = states[-2], actions[-1]
            body = {"structure": s29["structure"], "action": last, "step": BLOCKS}
            place = [c.post("/api/act", body)[0] for _ in range(args.repeat)]
            size = c.post("/api/act", body)[2]
            cold = []
            for k in range(args.repeat):
                doc = json.loads(json.dumps(s29["structure"]))
                for b in doc["blocks"]:  # a state the server has not seen: the same blocks, cells reordered
                    b["cells"] = b["cells"][::-1] if k % 2 == 0 else b["cells"][1:] + b["cells"][:1]
                doc["physics"]["kernel"] = 0.2 + 1e-12 * (k + 1)  # and never the same twice
                cold.append(c.post("/api/act", {**body, "structure": doc})[0])
            s30 = states[-1]
            air = (np.array(catalogue("hexagon").cells) + [3, 15, 0]).tolist()
            falls = {"structure": s30["structure"], "step": BLOCKS + 1,
                     "action": {"robot": 0, "place": {"shape": "hexagon", "cells": air}, "hold": False}}
            unstable = []
            for _ in range(args.repeat):
                ms, got, _ = c.post("/api/act", falls)
                assert got["frame"]["event"] == "falls_unheld" and got["frame"]["verdict"]["failure_points"]
                unstable.append(ms)
            ctx = {"setup": None, "gap": None, "blocks": [s.name for s in SHAPES], "mode": "last"}
            mask_body = {"structure": s30["structure"], "context": ctx}
            mask = [c.post("/api/mask", mask_body)[0] for _ in range(max(5, args.repeat // 3))]
            legal = c.post("/api/mask", mask_body)[1]["legal"]
            if args.browser:
                c.post("/api/save", {"path": "s29.json", "kind": "structure", "document": s29["structure"],
                                     "overwrite": True})
                screen = click_to_screen(url, last, args.repeat)
        finally:
            proc.terminate()
            proc.wait(30)
    static = Path(__file__).resolve().parents[1] / "src" / "drystone" / "playground_static"
    page_kib = sum(p.stat().st_size for p in static.iterdir() if p.is_file()) / 1024
    out = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "blocks": BLOCKS,
        "grow_ms": [round(v, 1) for v in stats(grow)],
        "place30_ms": [round(v, 1) for v in stats(place)],
        "cold30_ms": [round(v, 1) for v in stats(cold)],
        "unstable30_ms": [round(v, 1) for v in stats(unstable)],
        "mask30_ms": [round(v, 1) for v in stats(mask)],
        "mask30_legal": legal,
        "response_kib": round(size / 1024, 1),
        "page_kib": round(page_kib, 1),
        "repeat": args.repeat,
    }
    if screen:
        out["screen30_ms"] = [round(v, 1) for v in stats(screen)]
    print(f"machine: {out['machine']}")
    print(f"{'':12s} {'median':>8s} {'p90':>8s}   (ms, through HTTP on 127.0.0.1, server in its own process)")
    for name, key in (("grow 1..30", "grow_ms"), ("place@30", "place30_ms"), ("cold@30", "cold30_ms"),
                      ("unstable@30", "unstable30_ms"), ("mask@30", "mask30_ms")):
        med, p90 = out[key]
        print(f"{name:12s} {med:8.1f} {p90:8.1f}")
    if screen:
        med, p90 = out["screen30_ms"]
        print(f"{'screen@30':12s} {med:8.1f} {p90:8.1f}   (click to the frame drawn, headless Chromium)")
    print(f"place@30 response {out['response_kib']} KiB; mask@30: {legal} legal actions; "
          f"page weight {out['page_kib']} KiB (aim: verdict on screen <= 150 ms, page <= 1 MB)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")


def click_to_screen(url: str, action: dict[str, Any], repeat: int) -> list[float]:
    """Milliseconds from a click on the page to the next frame drawn, placing ``action`` in the 29-block
    state of ``s29.json`` (then undone), ``repeat`` times."""
    import shutil

    from playwright.sync_api import sync_playwright

    chromium = os.environ.get("DRYSTONE_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    anchor = action["place"]["cells"][0]
    out = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 900})

        def wait(expression: str) -> None:
            end = time.monotonic() + 60
            while not page.evaluate(expression):
                if time.monotonic() > end:
                    raise TimeoutError(expression)
                time.sleep(0.01)

        page.goto(url)
        wait("document.body.dataset.ready === '1'")
        page.fill("#path", "s29.json")
        page.click("#open")
        wait(f"window.drystonePlayground.frame().structure.blocks.length === {BLOCKS - 1}")
        page.click(f"#palette button[data-shape='{action['place']['shape']}']")
        page.click(f"#robots label[data-robot='{action['robot']}']")
        centre = (anchor[0] + anchor[1] / 2 + 0.5, anchor[1] * 0.8660254 + (0.2886751 if anchor[2] == 0 else -0.2886751))
        x, y = page.evaluate(f"window.drystonePlayground.clientPoint({centre[0]}, {centre[1]})")
        page.mouse.move(x, y)
        got = page.evaluate("window.drystonePlayground.candidate()")
        assert got and sorted(got["cells"]) == sorted(action["place"]["cells"]), got
        for _ in range(repeat):
            page.evaluate("document.getElementById('status').removeAttribute('data-latency')")
            page.mouse.click(x, y)
            wait("document.getElementById('status').dataset.latency !== undefined")
            out.append(float(page.get_attribute("#status", "data-latency") or "nan"))
            assert page.evaluate("window.drystonePlayground.frame().structure.blocks.length") == BLOCKS
            page.keyboard.press("Control+z")
            wait("window.drystonePlayground.cursor() === 0")
        browser.close()
    return out


def start_doc() -> dict[str, Any]:
    """The benchmark's setup as a ``drystone.structure/1`` object (no blocks)."""
    from drystone.sim import structure_to_dict

    return structure_to_dict(layout())


if __name__ == "__main__":
    main()
