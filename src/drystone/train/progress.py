"""A progress bar for the command line: ``tqdm`` when installed, else one rewritten stderr line."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO


class Progress:
    """Show progress out of ``total`` (episodes or steps) with a few numbers after it.

    Args:
        total: the budget.
        initial: already done (a resumed run).
        unit: what is counted (``"ep"`` or ``"step"``).
        stream: where to draw (stderr).
        use_tqdm: use ``tqdm`` if it can be imported.
    """

    def __init__(self, total: int, initial: int = 0, unit: str = "ep", stream: TextIO | None = None,
                 use_tqdm: bool = True) -> None:
        self.total = total
        self.unit = unit
        self.n = initial
        self.stream = stream or sys.stderr
        self._bar: Any = None
        self._last = 0.0
        self._t0 = time.perf_counter()
        self._n0 = initial
        if use_tqdm:
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:
                self._bar = tqdm(total=total, initial=initial, file=self.stream, unit=unit, dynamic_ncols=True)

    def update(self, n: int, info: dict[str, Any]) -> None:
        """Done so far and what to show beside the bar."""
        text = " ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in info.items())
        if self._bar is not None:
            self._bar.update(n - self.n)
            self._bar.set_postfix_str(text, refresh=False)
        else:
            now = time.perf_counter()
            if now - self._last >= 0.5 or n >= self.total:
                rate = (n - self._n0) / max(now - self._t0, 1e-9)
                self.stream.write(f"\r{n}/{self.total} {self.unit} ({rate:.1f}/s) {text}\x1b[K")
                self.stream.flush()
                self._last = now
        self.n = n

    def close(self) -> None:
        """Finish the bar."""
        if self._bar is not None:
            self._bar.close()
        else:
            self.stream.write("\n")
            self.stream.flush()


__all__ = ["Progress"]
