"""drystone: robots that learn, and plan, how to build mortar-free block structures.

The package is layered (see ``docs/`` and DESIGN.md): :mod:`drystone.sim` is the pure simulator
(lattice, shapes, statics LP, structure rules); the command line lives in :mod:`drystone.cli`.
"""

__version__ = "0.1.0"
