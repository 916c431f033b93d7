"""Run records: CSV files (always) and TensorBoard scalars (when ``tensorboard`` is installed).

Files in the run directory:

==================  ============================================================================
``train.csv``       mean update metrics every ``log_every`` updates (per agent)
``episodes.csv``    one row per training episode (return, length, gap, success, event, per-gap EMA)
``eval.csv``        one row per evaluation, policy and gap (or gap bucket)
``tb/``             TensorBoard event files of the same numbers, x-axis = environment steps
==================  ============================================================================

The byte size of every CSV file is part of a checkpoint; resuming truncates the files back to it, so
the rows of a resumed run are exactly those of an uninterrupted one.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any


class RunRecorder:
    """Append rows to CSV files and scalars to TensorBoard.

    Args:
        out_dir: the run directory.
        tensorboard: write TensorBoard events if ``torch.utils.tensorboard`` can be used.
        purge_step: on resume, TensorBoard drops events logged after this step.
    """

    def __init__(self, out_dir: Path, tensorboard: bool = True, purge_step: int | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._files: dict[str, io.TextIOWrapper] = {}
        self._columns: dict[str, list[str]] = {}
        self.writer: Any = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:  # tensorboard is the optional `learn` extra
                self.writer = None
            else:
                self.writer = SummaryWriter(str(self.out_dir / "tb"), purge_step=purge_step)

    def _open(self, name: str) -> io.TextIOWrapper:
        f = self._files.get(name)
        if f is None:
            path = self.out_dir / name
            f = open(path, "a+", newline="", encoding="utf-8")  # noqa: SIM115 - kept open for the run
            f.seek(0)
            header = f.readline()
            if header:
                self._columns[name] = next(csv.reader([header]))
            f.seek(0, io.SEEK_END)
            self._files[name] = f
        return f

    def row(self, name: str, values: dict[str, Any]) -> None:
        """Append one row to ``name`` (the first row fixes the columns; later rows may omit some).

        Raises:
            ValueError: a row has a column the file does not have.
        """
        f = self._open(name)
        cols = self._columns.get(name)
        if cols is None:
            cols = list(values)
            self._columns[name] = cols
            csv.writer(f).writerow(cols)
        extra = [k for k in values if k not in cols]
        if extra:
            raise ValueError(f"{name}: column {extra[0]!r} is not in the file's header")
        csv.writer(f).writerow([_fmt(values.get(c, "")) for c in cols])
        f.flush()

    def scalars(self, prefix: str, values: dict[str, Any], step: int) -> None:
        """TensorBoard scalars ``prefix/key`` at ``step`` (numbers only)."""
        if self.writer is None:
            return
        for k, v in values.items():
            if isinstance(v, (int, float)) and math.isfinite(float(v)):  # bools are ints
                self.writer.add_scalar(f"{prefix}/{k}", float(v), step)

    def offsets(self) -> dict[str, int]:
        """Current byte size of every CSV file written so far."""
        out = {}
        for name, f in self._files.items():
            f.flush()
            out[name] = f.tell()
        for p in self.out_dir.glob("*.csv"):
            out.setdefault(p.name, p.stat().st_size)
        return out

    def truncate(self, offsets: dict[str, int]) -> None:
        """Cut every CSV file back to ``offsets`` (files absent from it are emptied)."""
        self.close_files()
        for p in self.out_dir.glob("*.csv"):
            with open(p, "r+b") as f:
                f.truncate(offsets.get(p.name, 0))
        self._columns.clear()

    def flush(self) -> None:
        """Flush files and TensorBoard."""
        for f in self._files.values():
            f.flush()
        if self.writer is not None:
            self.writer.flush()

    def close_files(self) -> None:
        """Close the CSV files (they reopen on the next row)."""
        for f in self._files.values():
            f.close()
        self._files.clear()

    def close(self) -> None:
        """Close everything."""
        self.close_files()
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)
    return v


def read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV file written by :class:`RunRecorder`."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


__all__ = ["RunRecorder", "read_csv"]
