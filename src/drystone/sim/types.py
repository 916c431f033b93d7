"""Shared type aliases of the simulator.

Cells are ``(x, y, r)`` integer triples (``r = 0`` up, ``r = 1`` down triangle); sides are
``(x, y, r, s)`` with ``s in {0, 1, 2}``; orientations are ``o = 3 r + s in 0..5``.
Arrays of cells have shape ``[n, 3]`` and dtype ``int64``; arrays of sides ``[n, 4]``;
cartesian points ``[n, 2]`` float64 in side lengths.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

Cell: TypeAlias = tuple[int, int, int]
Side: TypeAlias = tuple[int, int, int, int]
IntArray: TypeAlias = npt.NDArray[np.int64]
FloatArray: TypeAlias = npt.NDArray[np.float64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
Int32Array: TypeAlias = npt.NDArray[np.int32]
