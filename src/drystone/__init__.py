"""drystone: robots that learn, and plan, how to build mortar-free block structures.

The package is layered (see ``docs/architecture.md`` and DESIGN.md): :mod:`drystone.sim` is the pure
simulator (lattice, shapes, statics LP, structure rules); the command line lives in :mod:`drystone.cli`.

Gymnasium ids: ``import gymnasium as gym; import drystone; gym.make("drystone/Exp53-v0")`` works, as
does ``gym.make("drystone:drystone/Exp53-v0")`` with no drystone import at all: when Gymnasium is
already loaded, importing this package registers the ids (:func:`drystone.envs.register_envs`).
Gymnasium itself is never imported from here, so ``import drystone.sim`` stays free of it; importing
:mod:`drystone.envs` registers the ids in any order.
"""

import sys as _sys

__version__ = "0.1.0"

if "gymnasium" in _sys.modules:  # the ids where Gymnasium users expect them, at no cost to anyone else
    from drystone.envs.registration import register_envs as _register_envs

    _register_envs()
