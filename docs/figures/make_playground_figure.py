"""Regenerate the playground's screenshot: ``python docs/figures/make_playground_figure.py``.

``docs/figures/playground.png`` is the page of ``drystone playground`` in headless Chromium (Debian's
``chromium``, driven by Playwright), 1400×860 CSS pixels: the exp 5.3 setup at gap 8, where "finish this
bridge" asked the planner to complete the empty state (budget 30 s, seed 0) and the history was then
stepped back to the state before the last block — both robots hold a block, so the robots' forces (the
wide arrows in their colours), the contact forces and weights, and the loads (the colour bar) show;
the view is zoomed to the structure and the mouse rests on the top side of the last block, outlining
where a hexagon would go.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from drystone.commands.playground_server import serve

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "figures" / "playground.png"


def _wait(page: Any, expression: str, timeout: float = 120) -> None:
    end = time.monotonic() + timeout
    while not page.evaluate(expression):
        if time.monotonic() > end:
            raise TimeoutError(expression)
        time.sleep(0.1)


def main() -> None:
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    with tempfile.TemporaryDirectory() as folder:
        srv = serve("127.0.0.1", 0, folder)
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
                page = browser.new_page(viewport={"width": 1400, "height": 860})
                page.goto(srv.url)
                _wait(page, "document.body.dataset.ready === '1'")
                page.select_option("#setup", "exp5.3")
                page.fill("#gap", "8")
                page.click("#new")
                _wait(page, "window.drystonePlayground.frame().caption.startsWith('setup') && "
                            "document.getElementById('status').dataset.busy === '0'")
                page.fill("#budget", "30")
                page.click("#finish")
                _wait(page, "document.getElementById('plan-status').dataset.status !== undefined")
                _wait(page, "window.drystonePlayground.cursor() === window.drystonePlayground.history() - 1")
                page.click("#undo")
                page.check("#crop")
                page.click("#palette button[data-shape='hexagon']")
                frame = page.evaluate("window.drystonePlayground.frame()")
                last = frame["scene"]["elements"][-1]
                top = max(range(len(last["sides"])), key=lambda n: (last["sides"][n][4] == 3, last["ends"][4 * n + 1]))
                ax, ay, bx, by = last["ends"][4 * top: 4 * top + 4]
                x, y = page.evaluate(f"window.drystonePlayground.clientPoint({(ax + bx) / 2}, {(ay + by) / 2 + 0.1})")
                page.mouse.move(x, y)
                page.screenshot(path=str(OUT))
                browser.close()
        finally:
            srv.shutdown()
            srv.server_close()
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
