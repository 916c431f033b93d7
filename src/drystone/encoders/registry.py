"""The registry of grid encoders: one dict from a name to a factory, the one place a name is looked up.

The environments (``EnvConfig(encoder=NAME)``), the training configuration (``--set encoder=NAME``)
and :func:`drystone.encoders.grid.grid_encoder` all accept exactly the names of :data:`ENCODERS`;
``"od"`` and ``"oi"`` (thesis §4.1) are registered by :mod:`drystone.encoders.grid`.  A new encoder is
one class and one :func:`register_encoder` call (docs/algorithms.md, "Add your own encoder"):

* the factory is called as ``factory(max_blocks, n_robots, n_regions, obstacles)`` — the step limit
  (blocks; blocks × robots in the decentralized game), the robots, the ground regions and whether the
  layout has obstacle cells — and returns a :class:`GridEncoderLike`;
* the encoder maps a state (anything with a ``structure``, e.g. ``drystone.envs.core.BuildState``) to a
  ``float32 [C, W+1, H+1]`` array with values in ``[-1, 1]`` (the observation space's bounds).

Replay buffers store a registered encoder's grids as float32 unless the codec knows its channel scales
(:func:`drystone.agents.codecs.grid_channel_scale`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

RESERVED = ("none", "graph")
"""Names that are not grid encoders: ``"none"`` (no grid, ``EnvConfig``) and ``"graph"`` (the GNN's
heterogeneous graph, ``TrainConfig``)."""


class GridEncoderLike(Protocol):
    """What the environments need of a grid encoder."""

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        """``(C, W+1, H+1)`` of a grid of ``width × height`` cells."""
        ...

    def __call__(self, state: Any) -> np.ndarray:
        """``float32 [C, W+1, H+1]`` encoding of ``state`` (values in ``[-1, 1]``)."""
        ...


EncoderFactory = Callable[[int, int, int, bool], GridEncoderLike]
"""``factory(max_blocks, n_robots, n_regions, obstacles)`` → a grid encoder."""

ENCODERS: dict[str, EncoderFactory] = {}
"""Grid encoder name → factory (``"od"``, ``"oi"`` and whatever :func:`register_encoder` added)."""


def register_encoder(name: str, factory: EncoderFactory, *, replace: bool = False) -> None:
    """Make ``name`` a grid encoder that environments and training runs can select.

    Args:
        name: the encoder's name (letters, digits, ``_`` and ``-``); not ``"none"`` or ``"graph"``.
        factory: ``factory(max_blocks, n_robots, n_regions, obstacles)`` → an encoder (module docstring).
        replace: allow replacing an encoder registered under ``name`` before.

    Raises:
        ValueError: a malformed or reserved name, or ``name`` is taken and ``replace`` is false.
        TypeError: ``factory`` is not callable.
    """
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(f"encoder name {name!r}: use letters, digits, _ and - only")
    if name in RESERVED:
        raise ValueError(f"encoder name {name!r} is reserved ({', '.join(RESERVED)}); choose another name")
    if name in ENCODERS and not replace:
        raise ValueError(f"an encoder named {name!r} is registered already; pass replace=True or choose another name")
    if not callable(factory):
        raise TypeError(f"the factory of encoder {name!r} is not callable; pass a function or a class")
    ENCODERS[name] = factory


def unregister_encoder(name: str) -> None:
    """Forget encoder ``name`` (e.g. at the end of a test); unknown names are ignored."""
    ENCODERS.pop(name, None)


def encoder_names() -> tuple[str, ...]:
    """The registered grid encoder names, in registration order (``("od", "oi", …)``)."""
    return tuple(ENCODERS)


def build_encoder(name: str, max_blocks: int, n_robots: int, n_regions: int,
                  obstacles: bool = False) -> GridEncoderLike:
    """The grid encoder ``name`` for a game with these sizes (see :func:`register_encoder`).

    Raises:
        ValueError: ``name`` is not registered (the message lists the registered names).
    """
    factory = ENCODERS.get(name)
    if factory is None:
        raise ValueError(f"unknown grid encoder {name!r}; registered: {', '.join(ENCODERS)} "
                         "(drystone.encoders.register_encoder adds one)")
    return factory(max_blocks, n_robots, n_regions, obstacles)


__all__ = ["ENCODERS", "RESERVED", "EncoderFactory", "GridEncoderLike", "build_encoder", "encoder_names",
           "register_encoder", "unregister_encoder"]
